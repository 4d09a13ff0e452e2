"""POMCP-DPW: POMCP with double progressive widening, for continuous observation (and action) spaces.

Plain POMCP on continuous observations never sees the same observation twice, so every simulation adds a new
child at depth 1 and the tree never grows deeper. Progressive widening limits the children of an action node
(h, a) visited N times to ``k_observation * N ** alpha_observation``: while below the limit a simulation steps
the model and may add a child; at the limit it revisits an existing child chosen in proportion to its arrivals and
continues from one of that child's states, with the reward ``problem.reward(s, a, s')`` when the problem has an
explicit reward (otherwise the reward of a fresh ``step(s, a)``, exact when the reward does not depend on s').
Action widening does the same for the actions of a history node (``k_action``, ``alpha_action``).
See Sunberg & Kochenderfer (2018), "Online algorithms for POMDPs with continuous state, action and observation
spaces", for the algorithm (their "POMCP-DPW").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import attrs

from pomdpkit import POMDP

from .estimators import SpaceSampler, has_terminal_states
from .params import WideningParams, backend_name
from .pomcp import POMCPPlanner
from .tree import SearchTree, observation_key, same_action

_UNIFORM_BLOCK = 1024


@attrs.frozen(init=False, eq=False)
class DPWSolver(WideningParams):
    """POMCP-DPW. Defaults as :class:`POMCPSolver` plus k_observation 10, alpha_observation 0.5 (and the same for
    actions); see :class:`WideningParams`.

    ``backend``: "python" simulates with the problem's ``step``; "numba" searches in one compiled call per
    decision with the problem's ``compiled_model()`` and the rollout's ``compiled_leaf`` (same algorithm, see
    :mod:`pomdpkit.solvers.compiled_dpw`); "auto" (default) uses numba when it applies, else python.
    """

    description = "POMCP-DPW: POMCP with double progressive widening for continuous observations and actions"

    backend: str = attrs.field(default="auto", validator=backend_name)

    def solve(self, problem: POMDP) -> DPWPlanner:
        """A planner for ``problem`` (needs ``step``; actions finite, or a space when widening actions)."""
        if self.backend != "python":
            from .compiled_dpw import CompiledDPWPlanner, compiled_search_parts

            parts = compiled_search_parts(self, problem)
            if not isinstance(parts, str):
                return CompiledDPWPlanner(self, problem, *parts)
            if self.backend == "numba":
                raise ValueError(f"backend='numba' does not apply to {type(problem).__name__}: {parts}")
        return DPWPlanner(self, problem)


def widening_allows(children: int, visits: int, k: float, alpha: float) -> bool:
    """Whether a node with ``children`` children, being visited for the ``visits``-th time, may get one more:
    ``children < k * visits ** alpha``. A node visited N times thus never has more than ceil(k N^alpha)."""
    return children < k * visits**alpha


class DPWPlanner(POMCPPlanner):
    """The POMCP-DPW policy; ``action_info`` and ``observe`` as :class:`~pomdpkit.solvers.pomcp.POMCPPlanner`."""

    def __init__(self, solver: WideningParams, problem: POMDP):
        super().__init__(solver, problem)
        if solver.next_action is not None:
            self.next_action = solver.next_action
        elif self.actions is None:
            self.next_action = SpaceSampler(problem.actions()).action
        else:
            self.next_action = None  # finite actions, all tried: widening on observations only
        self.explicit_reward = type(problem).reward is not POMDP.reward

    def _check_actions(self) -> None:
        """Any action set works: a space is sampled by action widening."""

    def _expand(self, tree: SearchTree, history: int) -> None:
        if self.next_action is None:
            super()._expand(tree, history)

    def _widen_actions(self, tree: SearchTree, history: int, state: Any) -> None:
        """Maybe add one action from ``next_action(state, rng)`` to ``history`` (never a duplicate)."""
        solver = self.solver
        actions = tree.h_actions[history]
        if widening_allows(len(actions), tree.h_visits[history] + 1, solver.k_action, solver.alpha_action):
            new = self.next_action(state, self.rng)
            if not any(same_action(tree.a_action[a], new) for a in actions):
                tree.add_action(history, new, solver.init_n, solver.init_q)

    def _simulate(self, tree: SearchTree, draw_root: Callable[[], Any], queries: int,
                  deadline: float | None) -> tuple[int, int]:
        h_visits, h_arrivals, h_particles, h_actions = tree.h_visits, tree.h_arrivals, tree.h_particles, tree.h_actions
        a_visits, a_value, a_action = tree.a_visits, tree.a_value, tree.a_action
        a_children, a_child_list, a_outcomes = tree.a_children, tree.a_child_list, tree.a_outcomes
        add_observation, expand = tree.add_observation, self._expand
        widen_actions = self._widen_actions if self.next_action is not None else None
        problem, solver, rng, leaf = self.problem, self.solver, self.rng, self.estimate_leaf
        step, reward_of = problem.step, (problem.reward if self.explicit_reward else None)
        is_terminal = problem.is_terminal if has_terminal_states(problem) else None
        gamma, depth, c = float(problem.discount), solver.depth, float(solver.exploration_constant)
        k_o, alpha_o = float(solver.k_observation), float(solver.alpha_observation)
        log, sqrt, clock = math.log, math.sqrt, time.perf_counter
        uniforms, position = rng.random(_UNIFORM_BLOCK).tolist(), 0  # one numpy call for many revisit draws
        max_depth = 0
        done = 0
        while done < queries:
            state = draw_root()
            h, d, value = 0, 0, 0.0
            path_h: list[int] = []
            path_a: list[int] = []
            rewards: list[float] = []
            while d < depth and (is_terminal is None or not is_terminal(state)):
                if widen_actions is not None:
                    widen_actions(tree, h, state)
                elif not h_actions[h]:
                    expand(tree, h)
                n_h = h_visits[h]
                log_n = log(n_h) if n_h > 1 else 0.0
                chosen, best = -1, -math.inf
                for a in h_actions[h]:
                    n = a_visits[a]
                    if n == 0:
                        chosen = a
                        break
                    score = a_value[a] + c * sqrt(log_n / n)
                    if score > best:
                        chosen, best = a, score
                action = a_action[chosen]
                path_h.append(h)
                path_a.append(chosen)
                d += 1
                outcomes = a_outcomes[chosen]
                if len(a_child_list[chosen]) < k_o * (a_visits[chosen] + 1) ** alpha_o:  # widening_allows, inlined
                    next_state, observation, reward = step(state, action, rng)
                    branches = a_children[chosen]
                    try:
                        child = branches.get(observation)
                        key = observation
                    except TypeError:  # unhashable (a numpy array): key it by its bytes
                        key = observation_key(observation)
                        child = branches.get(key)
                    rewards.append(reward)
                    if child is None:
                        child = add_observation(chosen, key, observation, d)
                        outcomes.append(child)
                        h_arrivals[child] = 1
                        h_particles[child].append(next_state)
                        if d < depth and (is_terminal is None or not is_terminal(next_state)):
                            value = leaf(next_state, depth - d, rng)
                        break
                    h_particles[child].append(next_state)
                else:
                    # at the widening limit: revisit a child in proportion to its arrivals, from one of its states
                    if position + 2 > _UNIFORM_BLOCK:
                        uniforms, position = rng.random(_UNIFORM_BLOCK).tolist(), 0
                    child = outcomes[int(uniforms[position] * len(outcomes))]
                    particles = h_particles[child]
                    next_state = particles[int(uniforms[position + 1] * len(particles))]
                    position += 2
                    if reward_of is not None:
                        rewards.append(reward_of(state, action, next_state))
                    else:
                        rewards.append(step(state, action, rng)[2])
                outcomes.append(child)
                h_arrivals[child] += 1
                state, h = next_state, child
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
