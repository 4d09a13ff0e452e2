"""AR-DESPOT's scenarios: the model the tree (:mod:`despot_tree`) steps its particles with, in either backend.

A scenario is a start state drawn from the belief plus the randomness of its future steps. Expanding a node steps
each of its particles through every action once and keeps the outcome, so every scenario follows one fixed path
through the tree (what makes the sampled tree a DESPOT). The outcomes are drawn from the planner's Generator at
expansion time rather than from a per-scenario stream of numbers fixed in advance: the same distribution, and the
same tree for the same seed, but the outcomes of sibling actions are independent draws, not common random numbers.

The tree calls ``step(state, action_index, rng, data, out) -> (reward, observation_key)``,
``is_terminal(state, data)``, ``estimate(state, steps, rng, leaf_data)`` (the default policy's return) and
``index_of(state, index_data)`` (the state's index in the explicit model, for alpha-vector bounds) on state
vectors: a :class:`~pomdpkit.compiled.CompiledModel`'s kernels (:func:`compiled_scenarios`), or
:class:`PythonScenarios`, whose vectors are ``[position in its list of Python states, explicit index]``, over the
problem's own ``step``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pomdpkit import POMDP

from .backend import leaf_parts
from .despot_tree import LEAF_CONSTANT, LEAF_ESTIMATE, LEAF_RANDOM
from .estimators import LeafEstimator, has_terminal_states
from .planner import state_sampler
from .tree import observation_key


class PythonScenarios:
    """The tree's model over the problem's own ``step``; ``estimate`` (a leaf estimator) is the default policy and
    ``state_index`` (optional) maps a state to its explicit index."""

    leaf_kind = LEAF_ESTIMATE

    def __init__(self, problem: POMDP, actions: tuple, estimate: LeafEstimator, state_index: dict | None = None):
        self.problem, self.actions, self.leaf, self.state_index = problem, actions, estimate, state_index
        self._terminal = problem.is_terminal if has_terminal_states(problem) else None
        self.states: list = []
        self._keys: dict = {}

    def roots(self, belief: Any, count: int, rng: np.random.Generator) -> np.ndarray:
        """Forget the last search's states; ``count`` start states drawn from ``belief``, as vectors (count, 2)."""
        draw = state_sampler(belief, rng)
        self.states, self._keys = [draw() for _ in range(count)], {}
        vectors = np.zeros((count, 2))
        vectors[:, 0] = np.arange(count)
        if self.state_index is not None:
            vectors[:, 1] = [self.state_index[s] for s in self.states]
        return vectors

    def step(self, state: np.ndarray, action: int, rng: np.random.Generator, data: Any, out: np.ndarray):
        """``CompiledModel.step``'s contract: the next state's vector into ``out``; (reward, observation key)."""
        next_state, observation, reward = self.problem.step(self.states[int(state[0])], self.actions[action], rng)
        out[0] = len(self.states)
        self.states.append(next_state)
        if self.state_index is not None:
            out[1] = self.state_index[next_state]
        return reward, self._keys.setdefault(observation_key(observation), len(self._keys))

    def is_terminal(self, state: np.ndarray, data: Any) -> bool:
        """Whether the vector's state is terminal."""
        return self._terminal is not None and self._terminal(self.states[int(state[0])])

    def estimate(self, state: np.ndarray, steps: int, rng: np.random.Generator, data: Any) -> float:
        """The default policy's discounted return from the vector's state over at most ``steps`` steps."""
        return self.leaf(self.states[int(state[0])], steps, rng)

    def index_of(self, state: np.ndarray, data: Any) -> int:
        """The vector's state's index in the explicit model."""
        return int(state[1])

    def arguments(self) -> tuple:
        """``step, rollout_step, is_terminal, data, estimate, leaf_data, index_of, index_data`` for the tree."""
        return self.step, self.step, self.is_terminal, (), self.estimate, (), self.index_of, None


class CompiledScenarios:
    """The tree's model over a compiled model's kernels: ``leaf`` is ``(kind, value, compiled estimate or None,
    leaf data)`` of the default policy; ``index`` (optional) maps a tabular model's state index to the explicit
    model's."""


    def __init__(self, model: Any, leaf: tuple, index: np.ndarray | None):
        from .compiled import despot, engine

        self.model = model
        self.leaf_kind, self.leaf_value, estimate, self._leaf_data = leaf
        self._estimate = estimate if estimate is not None else engine.no_estimate
        self._index = index if index is not None else np.zeros(1, np.int64)
        self._table_index = despot.table_index

    def roots(self, belief: Any, count: int, rng: np.random.Generator) -> np.ndarray:
        """``count`` start states drawn from ``belief`` by the model's ``sample_states``, shape (count, L)."""
        from .compiled.planner import draw_roots

        vectors = draw_roots(self.model, belief, count, rng)
        return vectors

    def arguments(self) -> tuple:
        """``step, rollout_step, is_terminal, data, estimate, leaf_data, index_of, index_data`` for the tree."""
        m = self.model
        return (m.step, m.rollout_step if m.rollout_step is not None else m.step, m.is_terminal, m.data,
                self._estimate, self._leaf_data, self._table_index, self._index)


LEAF_CODES = {"estimate": LEAF_ESTIMATE, "constant": LEAF_CONSTANT, "random": LEAF_RANDOM}


def default_leaf(rollout: Any) -> tuple | str:
    """``(kind, value, compiled estimate, data)`` of the compiled default policy for the ``rollout`` parameter
    (:func:`~pomdpkit.solvers.backend.leaf_parts`, with the tree's leaf codes), or why it cannot run compiled."""
    parts = leaf_parts(rollout)
    if isinstance(parts, str):
        return parts
    kind, value, leaf = parts
    return LEAF_CODES[kind], value, (leaf.estimate if leaf else None), (leaf.data if leaf else ())
