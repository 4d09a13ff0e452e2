"""A finite problem's tables as a :class:`~pomdpkit.compiled.CompiledModel`, so the one engine searches it.

The state vector is ``[state index]``; the observation key is the observation's index, so POMCP matches
observations exactly. The tables are those of :class:`~pomdpkit.solvers.tabular.TabularModel` (compressed
sparse rows of transitions and observations).
"""

from __future__ import annotations

from typing import Any

import attrs
import numba
import numpy as np

from pomdpkit import Categorical, Deterministic, Particles
from pomdpkit.compiled import CompiledModel
from pomdpkit.compiled_random import load_words, store_words, uniform, uniform_of

from ..tabular import TabularModel

_ROOT_SAMPLES = 4096  # states drawn from a belief of unknown type to estimate its distribution


@numba.njit(cache=True)
def _draw(start, cumulative, row, u):
    """Entry of CSR ``row`` whose cumulative probability first exceeds ``u``."""
    k = start[row]
    last = start[row + 1] - 1
    while k < last and u >= cumulative[k]:
        k += 1
    return k


@numba.njit(cache=True)
def _inverse_cdf(cumulative, values, u, out):
    """``out[i, 0] = values[k]`` for the first k with ``cumulative[k] > u[i]`` (``np.searchsorted(cumulative, u,
    side="right")``, by bisection): the root draws in one compiled call, not three numpy ones."""
    for i in range(u.shape[0]):
        low, high = 0, cumulative.shape[0] - 1
        while low < high:
            middle = (low + high) // 2
            if cumulative[middle] > u[i]:
                high = middle
            else:
                low = middle + 1
        out[i, 0] = values[low]


@numba.njit(cache=True)
def tabular_step(state, action, stream, data, out):
    """``CompiledModel.step`` of the tables; ``data`` = (t_start, t_next, t_cumulative, t_reward, o_start,
    o_value, o_cumulative, terminal, [states, actions])."""
    # data[i] rather than unpacking the tuple: unpacking takes a reference to every array, at every step
    n_states, n_actions = data[8][0], data[8][1]  # stored: an integer division per step costs ~10 ns
    k = _draw(data[0], data[2], int(state[0]) * n_actions + action, uniform(stream))
    next_state = data[1][k]
    out[0] = next_state
    return data[3][k], data[5][_draw(data[4], data[6], action * n_states + next_state, uniform(stream))]


@numba.njit(cache=True)
def tabular_transition(state, action, stream, data, out):
    """``CompiledModel.rollout_step`` of the tables: :func:`tabular_step` without drawing the observation."""
    k = _draw(data[0], data[2], int(state[0]) * data[8][1] + action, uniform(stream))
    out[0] = data[1][k]
    return data[3][k], -1


@numba.njit(cache=True)
def tabular_is_terminal(state, data):
    return data[7][int(state[0])]


# Without reference counting (it allocates nothing): the search calls it once per simulation (engine.py's
# random_rollout says why that matters).
@numba.njit(cache=True, _nrt=False)
def tabular_random_leaf(state, depth_remaining, stream, leaf_data):
    """``CompiledModel.random_leaf`` of the tables: the engine's ``random_rollout`` over :func:`tabular_transition`
    (an action by ``integers``, then the transition's uniform, per step, until terminal or ``depth_remaining``
    steps), the same numbers; ``leaf_data`` = (the tables' data, [discount]). The state index and the stream's words
    stay in registers."""
    data, gamma = leaf_data[0], leaf_data[1][0]
    t_start, t_next, t_cumulative, t_reward, terminal = data[0], data[1], data[2], data[3], data[7]
    n_actions = data[8][1]
    s = np.int64(state[0])
    s0, s1, s2, s3 = load_words(stream)
    total, weight, k = 0.0, 1.0, 0
    while k < depth_remaining and not terminal[s]:
        u, s0, s1, s2, s3 = uniform_of(s0, s1, s2, s3)
        row = s * n_actions + np.int64(u * n_actions)  # integers(stream, n_actions)
        u, s0, s1, s2, s3 = uniform_of(s0, s1, s2, s3)
        entry = t_start[row]
        for j in range(t_start[row], t_start[row + 1] - 1):  # _draw's entry, counted (the cumulatives ascend)
            entry += np.int64(u >= t_cumulative[j])
        total += weight * t_reward[entry]
        weight *= gamma
        s = t_next[entry]
        k += 1
    store_words(stream, s0, s1, s2, s3)
    return total


def compiled_tabular_model(model: TabularModel) -> CompiledModel:
    """The tables as a compiled model over state vectors ``[index]``; its Python parts are module-level callables
    holding ``model``, so a planner built on it pickles (process pools send it to their workers)."""
    data = (model.t_start, model.t_next, model.t_cumulative, model.t_reward, model.o_start, model.o_value,
            model.o_cumulative, model.terminal, np.array([len(model.states), len(model.actions)], np.int64))
    return CompiledModel(tabular_step, tabular_is_terminal, data, model.actions, TableRootSampler(model),
                         TableState(model), TableObservationKey(model), tabular_transition,
                         random_leaf=tabular_random_leaf)


@attrs.frozen
class TableRootSampler:
    """``CompiledModel.sample_states`` of the tables: ``count`` state vectors ``[index]`` drawn from a belief."""

    model: TabularModel

    def __call__(self, belief: Any, count: int, rng: np.random.Generator) -> np.ndarray:
        index = self.model.index_of_state
        if isinstance(belief, Deterministic):
            return np.full((count, 1), float(index(belief.value)))
        if isinstance(belief, Categorical | Particles):
            values = belief.values if isinstance(belief, Categorical) else belief.states
            weights = belief.probabilities if isinstance(belief, Categorical) else belief.weights
            indices = np.array([index(s) for s in values], float)
        else:
            indices = np.array([index(belief.sample(rng)) for _ in range(_ROOT_SAMPLES)], float)
            weights = np.full(len(indices), 1.0 / len(indices))
        cumulative = np.cumsum(weights)
        cumulative[-1] = np.inf  # rounding must never send a draw past the last value
        roots = np.empty((count, 1))
        _inverse_cdf(cumulative, indices, rng.random(count), roots)
        return roots


@attrs.frozen
class TableState:
    """``CompiledModel.from_vector`` of the tables: the state a vector ``[index]`` stands for."""

    model: TabularModel

    def __call__(self, vector: np.ndarray) -> Any:
        return self.model.states[int(vector[0])]


@attrs.frozen
class TableObservationKey:
    """``CompiledModel.observation_key`` of the tables: an observation's index, None when it is not one of theirs."""

    model: TabularModel

    def __call__(self, observation: Any) -> int | None:
        try:
            return self.model.observation_index.get(observation)
        except TypeError:  # unhashable: not one of the tables' observations
            return None
