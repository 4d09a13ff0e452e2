"""The one Python tree search: rollout-only, POMCP and POMCP-DPW are shapes of this loop (``SearchShape``).

One simulation draws a state at the root, descends the tree choosing actions with the criterion, steps the
problem's generative model and follows the observation it produces. It adds the first new history node it reaches,
values it with the leaf estimator and backs the discounted return up the path. Observation widening (POMCP-DPW)
bounds the children of an action node visited N times by ``k_observation * N ** alpha_observation``: at the bound
the simulation revisits an existing child chosen in proportion to its arrivals and continues from one of its
states, with the reward ``problem.reward(s, a, s')`` when the problem has an explicit reward (otherwise the reward
of a fresh ``step(s, a)``, exact when the reward does not depend on s'). Action widening does the same for the
actions of a history node. Rollout-only planning adds no node below the root. POMCPOW (``weighted``) keeps at each
observation node the states of every step through it, weighted by the density of the node's observation given
them, and goes on from a state drawn by weight, with the reward of the step that produced it.

After a real step, ``observe`` keeps the subtree under the real action and observation; the next search from
that same belief continues it, drawing its root states from the belief (``root_states="belief"``) or from the
kept node's particles, topped up from the belief (``"particles"``, as the original POMCP).
"""

from __future__ import annotations

import math
import time
from bisect import bisect_right
from collections.abc import Callable
from typing import Any

import numpy as np

from pomdpkit import POMDP

from .estimators import ConstantValue, SpaceSampler, has_terminal_states
from .export import TreeView
from .params import SearchParams, SearchShape
from .planner import OnlinePlanner, state_sampler
from .tree import SearchTree, observation_key, same_action

_UNIFORM_BLOCK = 1024


def widening_allows(children: int, visits: int, k: float, alpha: float) -> bool:
    """Whether a node with ``children`` children, being visited for the ``visits``-th time, may get one more:
    ``children < k * visits ** alpha``. A node visited N times thus never has more than ceil(k N^alpha)."""
    return children < k * visits**alpha


def _push_and_draw(particles: list, rewards: list, cumulative: list, state: Any, reward: float, weight: float,
                   rng: np.random.Generator, bisect: Callable) -> tuple[Any, float]:
    """Record the reward and observation weight of ``state``, just appended to ``particles`` of a weighted node,
    then draw one (state, reward) of the node in proportion to the weights; uniformly while every weight is 0
    (an observation that no particle explains)."""
    rewards.append(reward)
    cumulative.append((cumulative[-1] if cumulative else 0.0) + weight)
    total = cumulative[-1]
    if total > 0.0:
        i = min(bisect(cumulative, rng.random() * total), len(cumulative) - 1)
    else:
        i = int(rng.random() * len(cumulative))
    return particles[i], rewards[i]


def uniform_sampler(states: list, rng: np.random.Generator) -> Callable[[], Any]:
    """A function returning one of ``states`` uniformly at random per call."""
    n = len(states)
    return lambda: states[int(rng.random() * n)]


class TreeSearchPlanner(OnlinePlanner):
    """The Python backend of every tree search (``info["backend"] == "python"``).

    ``info`` adds ``reused_tree`` (whether the search continued a kept subtree), ``tree_size`` (history nodes)
    and, with ``tree_in_info``, ``tree`` (a :class:`TreeView`).
    """

    def __init__(self, solver: SearchParams, problem: POMDP, checked: bool = False):
        super().__init__(solver, problem, checked)
        self.shape: SearchShape = solver.shape()
        shape = self.shape
        if shape.next_action is not None:
            self.next_action = shape.next_action
        elif self.actions is None:
            if not math.isfinite(shape.k_action):
                raise TypeError(
                    f"{type(solver).__name__} compares a finite set of actions but {type(problem).__name__}.actions() "
                    "is a space: use DPWSolver, whose action progressive widening samples it")
            self.next_action = SpaceSampler(problem.actions()).action
        else:
            self.next_action = None  # finite actions, all tried
        self.explicit_reward = type(problem).reward is not POMDP.reward
        self._tree: SearchTree | None = None

    @property
    def tree(self) -> TreeView | None:
        """The current tree (the last search's, or the subtree kept for the next), or None."""
        return None if self._tree is None else TreeView(self._tree)

    def reset(self) -> None:
        super().reset()
        self._tree = None

    def observe(self, action: Any, observation: Any, belief: Any) -> None:
        """Keep the subtree under (``action``, ``observation``) for the next search from ``belief``; with
        ``root_states="particles"`` top up its particles from ``belief``."""
        tree, self._tree, self._kept_for = self._tree, None, None
        if tree is None or not self.shape.reuse_tree:
            return
        try:
            child = tree.child(0, action, observation)
        except TypeError:  # an unhashable observation the tree cannot have keyed
            return
        if child is None:
            return
        kept = tree.subtree(child)
        particles = kept.h_particles[0]
        missing = self.shape.min_particles - len(particles)
        if missing > 0 and self.shape.root_states == "particles":
            draw = state_sampler(belief, self.rng)
            particles.extend(draw() for _ in range(missing))
        self._tree, self._kept_for = kept, belief

    def _search(self, belief: Any, queries: int, deadline: float | None):
        reused = self.reuses_tree(belief)
        tree = self._tree if reused else SearchTree()
        self._tree, self._kept_for = tree, None
        if reused and self.shape.root_states == "particles":
            draw_root = uniform_sampler(tree.h_particles[0], self.rng)
        else:
            draw_root = state_sampler(belief, self.rng)
        if self.next_action is None:
            self._expand(tree, 0)
        done, max_depth = self._simulate(tree, draw_root, queries, deadline)
        root_actions = [(tree.a_action[a], tree.a_visits[a], tree.a_value[a]) for a in tree.h_actions[0]]
        extra = {"reused_tree": reused, "tree_size": tree.n_histories}
        if self.shape.tree_in_info:
            extra["tree"] = TreeView(tree)
        return root_actions, done, max_depth, extra

    def _expand(self, tree: SearchTree, history: int) -> None:
        if not tree.h_actions[history]:
            tree.add_actions(history, self.actions, self.shape.init_n, self.shape.init_q)

    def _widen_actions(self, tree: SearchTree, history: int, state: Any) -> None:
        """Maybe add one action from ``next_action(state, rng)`` to ``history`` (never a duplicate)."""
        shape = self.shape
        actions = tree.h_actions[history]
        if widening_allows(len(actions), tree.h_visits[history] + 1, shape.k_action, shape.alpha_action):
            new = self.next_action(state, self.rng)
            if not any(same_action(tree.a_action[a], new) for a in actions):
                tree.add_action(history, new, shape.init_n, shape.init_q)

    def _simulate(self, tree: SearchTree, draw_root: Callable[[], Any], queries: int,
                  deadline: float | None) -> tuple[int, int]:
        """Run up to ``queries`` simulations (stopping at ``deadline``); returns (simulations run, deepest depth)."""
        # Everything the loop touches is a local: attribute lookups dominate a Python inner loop.
        h_visits, h_arrivals, h_particles, h_actions = tree.h_visits, tree.h_arrivals, tree.h_particles, tree.h_actions
        h_low, h_high, h_depth, h_observation = tree.h_low, tree.h_high, tree.h_depth, tree.h_observation
        a_visits, a_value, a_action = tree.a_visits, tree.a_value, tree.a_action
        a_children, a_outcomes = tree.a_children, tree.a_outcomes
        actions, init_n, init_q = self.actions, self.shape.init_n, self.shape.init_q
        # a new history node's actions, as tree.add_actions adds them (inlined: a call per simulation saved)
        k_actions = len(actions) if actions is not None else 0
        init_visits, init_values = [init_n] * k_actions, [init_q] * k_actions
        inf = math.inf
        widen_actions = self._widen_actions if self.next_action is not None else None
        shape, problem, rng, leaf = self.shape, self.problem, self.rng, self.estimate_leaf
        constant = leaf.value if type(leaf) is ConstantValue else None  # a number, not a call per simulation
        select = shape.criterion.selector(tree)
        step, reward_of = problem.step, (problem.reward if self.explicit_reward else None)
        is_terminal = problem.is_terminal if has_terminal_states(problem) else None
        gamma, depth = float(problem.discount), self.solver.depth
        k_o, alpha_o, grow = float(shape.k_observation), float(shape.alpha_observation), shape.expand
        widening = math.isfinite(k_o)
        weighted = shape.weighted
        if weighted:
            h_rewards, h_cumulative, h_observation = tree.h_rewards, tree.h_cumulative, tree.h_observation
            density, bisect = problem.observation, bisect_right
        track_spread = getattr(shape.criterion, "reads_spread", True)  # h_low, h_high: what NormalizedUCB reads
        # a node's states are read by widening, by root_states="particles" (the kept root) and by a tree shown in
        # info; otherwise storing one per step only costs time (as in the compiled engine)
        keep_particles = widening or weighted or shape.root_states == "particles" or shape.tree_in_info
        clock = time.perf_counter
        uniforms, position = [], _UNIFORM_BLOCK  # revisit draws: one numpy call for many, drawn on first use
        max_depth = 0
        done = 0
        while done < queries:
            state = draw_root()
            h, d, value = 0, 0, 0.0
            path: list[tuple[int, int, float]] = []  # (history node, action node, reward) of every step taken
            while d < depth and (is_terminal is None or not is_terminal(state)):
                if widen_actions is not None:
                    widen_actions(tree, h, state)
                elif not h_actions[h]:
                    first = len(a_visits)
                    a_visits.extend(init_visits)
                    a_value.extend(init_values)
                    a_action.extend(actions)
                    a_children.extend([{} for _ in actions])
                    h_actions[h] = list(range(first, first + k_actions))
                chosen = select(h)
                action = a_action[chosen]
                d += 1
                if not widening or len(a_children[chosen]) < k_o * (a_visits[chosen] + 1) ** alpha_o:
                    next_state, observation, reward = step(state, action, rng)
                    path.append((h, chosen, reward))
                    if not grow:  # rollout-only: straight to the leaf
                        if d < depth and (is_terminal is None or not is_terminal(next_state)):
                            value = leaf(next_state, depth - d, rng) if constant is None else constant
                        break
                    branches = a_children[chosen]
                    try:
                        child = branches.get(observation)
                    except TypeError:  # unhashable (a numpy array): key it by its bytes
                        child = branches.get(observation_key(observation))
                    if child is None:
                        # tree.add_observation, inlined: the new history node, arrived at once with next_state
                        child = len(h_visits)
                        h_visits.append(0)
                        h_arrivals.append(1)
                        h_particles.append([next_state] if keep_particles else [])
                        h_depth.append(d)
                        h_observation.append(observation)
                        h_actions.append([])
                        h_low.append(inf)
                        h_high.append(-inf)
                        try:
                            branches[observation] = child
                        except TypeError:
                            branches[observation_key(observation)] = child
                        if widening:
                            a_outcomes[chosen].append(child)
                        if weighted:
                            h_rewards[child].append(reward)
                            h_cumulative[child].append(float(density(action, next_state).pdf(observation)))
                        if d < depth and (is_terminal is None or not is_terminal(next_state)):
                            value = leaf(next_state, depth - d, rng) if constant is None else constant
                        break
                    if keep_particles:
                        h_particles[child].append(next_state)
                    if widening:
                        a_outcomes[chosen].append(child)
                    if weighted:
                        # this state produced the node's own observation, so it is already a draw from the node's
                        # posterior: weight 1 (the states added at the widening limit are prior draws, weighted
                        # by the observation's likelihood; both sums estimate the same posterior)
                        next_state, reward = _push_and_draw(h_particles[child], h_rewards[child], h_cumulative[child],
                                                            next_state, reward, 1.0, rng, bisect)
                        path[-1] = (h, chosen, reward)
                elif weighted:
                    # POMCPOW at the widening limit: a child in proportion to its arrivals; a fresh step's state
                    # joins it, weighted by the child's observation, and the simulation goes on from a state of the
                    # child drawn by weight
                    if position + 1 > _UNIFORM_BLOCK:
                        uniforms, position = rng.random(_UNIFORM_BLOCK).tolist(), 0
                    outcomes = a_outcomes[chosen]
                    child = outcomes[int(uniforms[position] * len(outcomes))]
                    position += 1
                    fresh, _, reward = step(state, action, rng)
                    weight = float(density(action, fresh).pdf(h_observation[child]))
                    h_particles[child].append(fresh)
                    next_state, reward = _push_and_draw(h_particles[child], h_rewards[child], h_cumulative[child],
                                                        fresh, reward, weight, rng, bisect)
                    path.append((h, chosen, reward))
                    outcomes.append(child)
                else:
                    # at the widening limit: revisit a child in proportion to its arrivals, from one of its states
                    if position + 2 > _UNIFORM_BLOCK:
                        uniforms, position = rng.random(_UNIFORM_BLOCK).tolist(), 0
                    outcomes = a_outcomes[chosen]
                    child = outcomes[int(uniforms[position] * len(outcomes))]
                    particles = h_particles[child]
                    next_state = particles[int(uniforms[position + 1] * len(particles))]
                    position += 2
                    if reward_of is not None:
                        reward = reward_of(state, action, next_state)
                    else:
                        reward = step(state, action, rng)[2]
                    path.append((h, chosen, reward))
                    outcomes.append(child)
                h_arrivals[child] += 1
                state, h = next_state, child
            for hh, a, reward in reversed(path):  # backup: the same as the compiled engine's
                value = reward + gamma * value
                n = a_visits[a] + 1
                a_visits[a] = n
                q = a_value[a]
                a_value[a] = q + (value - q) / n
                h_visits[hh] += 1
                if track_spread:
                    if value < h_low[hh]:
                        h_low[hh] = value
                    if value > h_high[hh]:
                        h_high[hh] = value
            if d > max_depth:
                max_depth = d
            done += 1
            if deadline is not None and clock() > deadline:
                break
        return done, max_depth
