"""POMCP (Silver & Veness 2010): UCB1 over action-observation histories, particles at history nodes, tree reuse.

One simulation draws a state at the root, descends the tree choosing actions by UCB1 and following the
observations the problem's ``step`` produces, adds the first new history node it reaches, values it with the leaf
estimator (a rollout by default) and backs the discounted return up the path. After a real step, ``observe`` keeps
the subtree under the real action and observation with all its statistics. The next search draws its root states
from the updater's belief (``root_states="belief"``, the default) or, as in the original POMCP, from the kept node's
particles, topped up from the updater's belief when it holds fewer than ``min_particles``
(``root_states="particles"``: particle reinvigoration).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import attrs
import numpy as np

from pomdpkit import POMDP

from .estimators import has_terminal_states
from .export import TreeView
from .params import TreeSearchParams, backend_name
from .planner import OnlinePlanner, require_planning_model, state_sampler
from .tree import SearchTree, observation_key


@attrs.frozen(init=False, eq=False)
class POMCPSolver(TreeSearchParams):
    """POMCP. Defaults: depth 20, c 1.0, 1000 queries, random rollouts; see :class:`TreeSearchParams`.

    ``backend``: "python" simulates with the problem's ``step``; "numba" compiles a finite problem (``states()`` and
    explicit parts) and searches it in a compiled kernel (same algorithm, tens of times faster); "auto" (default)
    uses numba when it applies (see :mod:`pomdpkit.solvers.tabular_pomcp`), else python.
    """

    description = "POMCP: UCB1 Monte Carlo tree search over histories with particle beliefs (Silver & Veness 2010)"

    backend: str = attrs.field(default="auto", validator=backend_name)

    def solve(self, problem: POMDP) -> OnlinePlanner:
        """A planner for ``problem`` (needs finite actions and ``step``)."""
        if self.backend != "python":
            from .tabular_pomcp import TabularPOMCPPlanner, compiled_backend_problem

            require_planning_model(problem, type(self).__name__)
            model = compiled_backend_problem(self, problem)
            if not isinstance(model, str):
                return TabularPOMCPPlanner(self, problem, model)
            if self.backend == "numba":
                raise ValueError(f"backend='numba' does not apply to {type(problem).__name__}: {model}")
        return POMCPPlanner(self, problem)


def uniform_sampler(states: list, rng: np.random.Generator) -> Callable[[], Any]:
    """A function returning one of ``states`` uniformly at random per call."""
    n = len(states)
    return lambda: states[int(rng.random() * n)]


class POMCPPlanner(OnlinePlanner):
    """The POMCP policy (python backend): ``action_info(belief)`` searches; ``observe`` keeps the subtree for the
    next step.

    ``info`` adds ``reused_tree`` (whether the search started from a kept subtree), ``tree_size`` (history nodes)
    and, with ``tree_in_info``, ``tree`` (a :class:`TreeView`).
    """

    def __init__(self, solver: TreeSearchParams, problem: POMDP):
        super().__init__(solver, problem)
        self._check_actions()
        self._tree: SearchTree | None = None
        self._kept = False  # True between observe() keeping a subtree and the next search

    def _check_actions(self) -> None:
        if self.actions is None:
            raise TypeError(
                f"POMCP needs a finite action set but {type(self.problem).__name__}.actions() is a space: use "
                "DPWSolver, whose action progressive widening samples it"
            )

    @property
    def tree(self) -> TreeView | None:
        """The current tree (the last search's, or the subtree kept for the next), or None."""
        return None if self._tree is None else TreeView(self._tree)

    def reset(self) -> None:
        self._tree, self._kept = None, False

    def observe(self, action: Any, observation: Any, belief: Any) -> None:
        """Keep the subtree under (``action``, ``observation``); with ``root_states="particles"`` top up its
        particles from ``belief``."""
        tree, self._tree, self._kept = self._tree, None, False
        if tree is None or not self.solver.reuse_tree:
            return
        child = tree.child(0, action, observation)
        if child is None:
            return
        kept = tree.subtree(child)
        particles = kept.h_particles[0]
        missing = self.solver.min_particles - len(particles)
        if missing > 0 and self.solver.root_states == "particles":
            draw = state_sampler(belief, self.rng)
            particles.extend(draw() for _ in range(missing))
        self._tree, self._kept = kept, True

    def _search(self, belief: Any, queries: int, deadline: float | None):
        reused = self._kept
        tree = self._tree if reused else SearchTree()
        self._tree, self._kept = tree, False
        if reused and self.solver.root_states == "particles":
            draw_root = uniform_sampler(tree.h_particles[0], self.rng)
        else:
            draw_root = state_sampler(belief, self.rng)
        self._expand(tree, 0)
        done, max_depth = self._simulate(tree, draw_root, queries, deadline)
        root_actions = [(tree.a_action[a], tree.a_visits[a], tree.a_value[a]) for a in tree.h_actions[0]]
        extra = {"reused_tree": reused, "tree_size": tree.n_histories}
        if self.solver.tree_in_info:
            extra["tree"] = TreeView(tree)
        return root_actions, done, max_depth, extra

    def _expand(self, tree: SearchTree, history: int) -> None:
        if not tree.h_actions[history]:
            init_n, init_q = self.solver.init_n, self.solver.init_q
            for action in self.actions:
                tree.add_action(history, action, init_n, init_q)

    def _simulate(self, tree: SearchTree, draw_root: Callable[[], Any], queries: int,
                  deadline: float | None) -> tuple[int, int]:
        """Run up to ``queries`` simulations (stopping at ``deadline``); returns (simulations run, deepest depth)."""
        # Everything the loop touches is a local: attribute lookups dominate a Python inner loop.
        h_visits, h_arrivals, h_particles, h_actions = tree.h_visits, tree.h_arrivals, tree.h_particles, tree.h_actions
        a_visits, a_value, a_action, a_children = tree.a_visits, tree.a_value, tree.a_action, tree.a_children
        add_observation, expand = tree.add_observation, self._expand
        problem, solver, rng, leaf = self.problem, self.solver, self.rng, self.estimate_leaf
        step = problem.step
        is_terminal = problem.is_terminal if has_terminal_states(problem) else None
        gamma, depth, c = float(problem.discount), solver.depth, float(solver.exploration_constant)
        log, sqrt, clock = math.log, math.sqrt, time.perf_counter
        max_depth = 0
        done = 0
        while done < queries:
            state = draw_root()
            h, d, value = 0, 0, 0.0
            path_h: list[int] = []
            path_a: list[int] = []
            rewards: list[float] = []
            while d < depth and (is_terminal is None or not is_terminal(state)):
                children = h_actions[h]
                if not children:
                    expand(tree, h)
                # UCB1: an untried action first, else the highest Q + c sqrt(ln N(h) / N(h, a))
                n_h = h_visits[h]
                log_n = log(n_h) if n_h > 1 else 0.0
                chosen, best = -1, -math.inf
                for a in children:
                    n = a_visits[a]
                    if n == 0:
                        chosen = a
                        break
                    score = a_value[a] + c * sqrt(log_n / n)
                    if score > best:
                        chosen, best = a, score
                state, observation, reward = step(state, a_action[chosen], rng)
                path_h.append(h)
                path_a.append(chosen)
                rewards.append(reward)
                d += 1
                branches = a_children[chosen]
                try:
                    child = branches.get(observation)
                    key = observation
                except TypeError:  # unhashable (a numpy array): key it by its bytes
                    key = observation_key(observation)
                    child = branches.get(key)
                if child is None:
                    child = add_observation(chosen, key, observation, d)
                    h_arrivals[child] = 1
                    h_particles[child].append(state)
                    if d < depth and (is_terminal is None or not is_terminal(state)):
                        value = leaf(state, depth - d, rng)
                    break
                h_arrivals[child] += 1
                h_particles[child].append(state)
                h = child
            for i in range(len(path_a) - 1, -1, -1):
                value = rewards[i] + gamma * value
                a = path_a[i]
                n = a_visits[a] + 1
                a_visits[a] = n
                a_value[a] += (value - a_value[a]) / n
                h_visits[path_h[i]] += 1
            if d > max_depth:
                max_depth = d
            done += 1
            if deadline is not None and clock() > deadline:
                break
        return done, max_depth
