"""The particle belief MDP of a compiled model, itself a compiled model: PFT-DPW searched by the one engine.

A belief vector holds m weights, then the m particles' state vectors (L each): shape (m (L + 1),). Its step
steps every particle with the model's ``step``, draws an observation from one particle (``observe``), reweights
every particle by ``observation_log_likelihood`` and earns the particles' weighted mean reward; its key is
continuous. The kernels close over the model's own kernels, so they are compiled once per (model, m) and cached
in memory only (functions of functions cannot be cached on disk: see the engine).
"""

from __future__ import annotations

import math
from typing import Any

import attrs
import numba
import numpy as np

from pomdpkit.compiled import CONTINUOUS, CompiledLeaf, CompiledModel
from pomdpkit.compiled_random import integers, uniform

_BUILT: dict = {}


def belief_model(model: CompiledModel, particles: int, state_size: int, leaf: CompiledLeaf | None,
                 discount: float) -> tuple[CompiledModel, CompiledLeaf]:
    """The belief MDP of ``model`` over ``particles`` weighted particles of ``state_size`` floats, and its leaf: the
    model's ``leaf`` (or a uniformly random rollout over the model's ``rollout_step``, discounted by ``discount``)
    from one particle drawn by weight."""
    key = (model.step, model.is_terminal, model.observe, model.observation_log_likelihood, model.rollout_step,
           None if leaf is None else leaf.estimate, particles, state_size, len(model.actions), discount)
    if key not in _BUILT:
        _BUILT[key] = _build(model, particles, state_size, leaf, discount)
    step, is_terminal, estimate = _BUILT[key]
    leaf_data = (model.data, () if leaf is None else leaf.data)
    return (CompiledModel(step, is_terminal, model.data, model.actions,
                          BeliefRoots(model.sample_states, particles, state_size),
                          BeliefOfVector(model.from_vector, particles, state_size)),
            CompiledLeaf(estimate, leaf_data))


@attrs.frozen
class BeliefRoots:
    """``sample_states`` of the belief MDP: ``count`` copies of one belief vector, m states drawn from the belief
    by the model's own ``sample_states``, equally weighted (module-level, so a planner on it pickles)."""

    sample_states: Any
    particles: int
    state_size: int

    def __call__(self, belief: Any, count: int, rng: np.random.Generator) -> np.ndarray:
        m, size = self.particles, self.state_size
        states = np.asarray(self.sample_states(belief, m, rng), dtype=float).reshape(m, size)
        vector = np.concatenate([np.full(m, 1.0 / m), states.ravel()])
        return np.tile(vector, (count, 1))


@attrs.frozen
class BeliefOfVector:
    """``from_vector`` of the belief MDP: a belief vector as m (weight, state) pairs."""

    from_vector: Any
    particles: int
    state_size: int

    def __call__(self, vector: np.ndarray) -> tuple:
        m, size = self.particles, self.state_size
        return tuple((float(vector[i]), self.from_vector(vector[m + i * size:m + (i + 1) * size])) for i in range(m))


def _build(model: CompiledModel, m: int, size: int, leaf: CompiledLeaf | None, gamma: float):
    base_step, base_terminal = model.step, model.is_terminal
    observe, log_likelihood = model.observe, model.observation_log_likelihood
    rollout_step = model.rollout_step if model.rollout_step is not None else model.step
    n_actions = len(model.actions)

    @numba.njit
    def step(belief, action_index, stream, data, out):
        rewards = np.zeros(m)
        for i in range(m):
            here = belief[m + i * size:m + (i + 1) * size]
            there = out[m + i * size:m + (i + 1) * size]
            if base_terminal(here, data):
                there[:] = here
            else:
                rewards[i], _ = base_step(here, action_index, stream, data, there)
        j = _draw_particle(belief, m, stream)
        observation = observe(out[m + j * size:m + (j + 1) * size], action_index, stream, data)
        total, reward = 0.0, 0.0
        for i in range(m):
            reward += belief[i] * rewards[i]
            there = out[m + i * size:m + (i + 1) * size]
            weight = 0.0
            if belief[i] > 0.0 and not base_terminal(there, data):
                weight = belief[i] * math.exp(log_likelihood(observation, action_index, there, data))
            out[i] = weight
            total += weight
        for i in range(m):
            out[i] = out[i] / total if total > 0.0 else 1.0 / m
        return reward, CONTINUOUS

    @numba.njit
    def is_terminal(belief, data):
        for i in range(m):
            if not base_terminal(belief[m + i * size:m + (i + 1) * size], data):
                return False
        return True

    if leaf is None:
        @numba.njit
        def estimate(belief, depth, stream, data):
            i = _draw_particle(belief, m, stream)
            here = belief[m + i * size:m + (i + 1) * size].copy()
            there = np.empty(size)
            total, weight = 0.0, 1.0
            for _ in range(depth):
                if base_terminal(here, data[0]):
                    break
                reward, _ = rollout_step(here, integers(stream, n_actions), stream, data[0], there)
                total += weight * reward
                weight *= gamma
                here, there = there, here
            return total
    else:
        base_estimate = leaf.estimate

        @numba.njit
        def estimate(belief, depth, stream, data):
            i = _draw_particle(belief, m, stream)
            return base_estimate(belief[m + i * size:m + (i + 1) * size], depth, stream, data[1])
    return step, is_terminal, estimate


@numba.njit(cache=True)
def _draw_particle(belief, m, stream):
    target, i = uniform(stream), 0
    while i < m - 1 and target >= belief[i]:
        target -= belief[i]
        i += 1
    return i
