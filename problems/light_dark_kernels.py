"""Light Dark's model as numba kernels (``LightDark1D.compiled_model()``), on state vectors [position, ended].

Imported only when a compiled search asks for them (numba is optional). The kernels compute what
``LightDark1D.step`` computes; a test checks they agree.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from pomdpkit import Categorical, Deterministic, Particles, Uniform
from pomdpkit.compiled import CONTINUOUS
from pomdpkit.compiled_random import standard_normal

LIGHT, MIN_NOISE, GOAL_REWARD, MISS_PENALTY, MOVE_COST = range(5)  # indices of data[0]
STOP_KEY = 0  # the observation after stopping is always 0.0: one key


@numba.njit(cache=True)
def _move(state, action_index, data, out):
    parameters, moves = data[0], data[1]
    move = moves[action_index]
    if move == 0.0:
        out[0], out[1] = state[0], 1.0
        return parameters[GOAL_REWARD] if state[0] == 0.0 else parameters[MISS_PENALTY]
    out[0], out[1] = state[0] + move, 0.0
    return parameters[MOVE_COST]


@numba.njit(cache=True)
def light_dark_step(state, action_index, stream, data, out):
    """``CompiledModel.step``; ``data`` = ([light, min_noise, goal reward, miss penalty, move cost], moves)."""
    reward = _move(state, action_index, data, out)
    if out[1] != 0.0:
        return reward, STOP_KEY
    standard_normal(stream)  # the noisy position, drawn as the Python step draws it; continuous, so no key
    return reward, CONTINUOUS


@numba.njit(cache=True)
def light_dark_move(state, action_index, stream, data, out):
    """``CompiledModel.rollout_step``: the move and its reward, no observation drawn."""
    return _move(state, action_index, data, out), CONTINUOUS


@numba.njit(cache=True)
def light_dark_observe(next_state, action_index, stream, data):
    """``CompiledModel.observe``: the position with noise N(0, (|s - light| + min_noise)^2); [0] once ended."""
    if next_state[1] != 0.0:
        return np.zeros(1)
    parameters = data[0]
    std = abs(next_state[0] - parameters[LIGHT]) + parameters[MIN_NOISE]
    return np.array([next_state[0] + std * standard_normal(stream)])


@numba.njit(cache=True)
def light_dark_log_likelihood(observation, action_index, next_state, data):
    """``CompiledModel.observation_log_likelihood``: the Normal log density (0 once ended: any observation)."""
    if next_state[1] != 0.0:
        return 0.0
    parameters = data[0]
    std = abs(next_state[0] - parameters[LIGHT]) + parameters[MIN_NOISE]
    z = (observation[0] - next_state[0]) / std
    return -0.5 * z * z - math.log(std) - 0.5 * math.log(2.0 * math.pi)


@numba.njit(cache=True)
def light_dark_is_terminal(state, data):
    """Whether the state vector [x, done] (shape (2,)) has ended the episode: ``done`` != 0."""
    return state[1] != 0.0


@numba.njit(cache=True)
def table_leaf(state, depth, stream, data):
    """``CompiledLeaf.estimate``: the MDP value of the position from a table over -reach..reach; 0 once ended."""
    if state[1] != 0.0:
        return 0.0
    reach = data[1][0]
    index = int(min(max(state[0], -reach), reach) + reach)
    return data[0][index]


def to_vector(state: Any) -> tuple[float, float]:
    """A Light Dark state (an integer position or ``"terminal"``) as [position, ended]."""
    return (0.0, 1.0) if isinstance(state, str) else (float(state), 0.0)


def sample_states(belief: Any, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` state vectors (count, 2) drawn from a belief over Light Dark states."""
    if isinstance(belief, Deterministic):
        return np.tile(np.array(to_vector(belief.value)), (count, 1))
    if isinstance(belief, Uniform | Categorical | Particles):
        values = belief.states if isinstance(belief, Particles) else belief.values
        if isinstance(belief, Uniform):
            weights = np.full(len(values), 1.0 / len(values))
        else:
            weights = np.asarray(belief.weights if isinstance(belief, Particles) else belief.probabilities)
        cumulative = np.cumsum(weights)
        cumulative[-1] = np.inf
        vectors = np.array([to_vector(v) for v in values])
        return vectors[np.searchsorted(cumulative, rng.random(count), side="right")]
    return np.array([to_vector(belief.sample(rng)) for _ in range(count)])
