"""The T-junction's compiled model (``pomdpkit.compiled.CompiledModel``): the kernels the compiled POMCP-DPW calls,
over ``kernels.py``'s model vector and transition.

Each takes the search's ``pomdpkit.compiled_random`` stream (parameter ``stream``, the compiled contract) and draws
only the numbers it reads: the step draws its noise as the transition reads it (``kernels.transition_drawn``).
numba's disk cache keys each kernel on this file only: after editing ``kernels.py``, ``reaction_kernel.py``,
``visibility.py`` or ``pomdpkit/compiled_random.py`` (inlined here), delete this package's ``__pycache__/*.nbi``
and ``*.nbc``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pomdpkit.compiled_random import standard_normal

from ..visibility import car_seen
from .kernels import SIGHT, SIGMA_POSITION, SIGMA_SPEED, sensor, transition_drawn_as
from .state import CAR_FIELDS, HEADER, RUNNING, STATUS


@njit(cache=True, inline="always")
def _search_step(state, action_index, stream, model, out, reactive):
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    reward = transition_drawn_as(state, action_index, stream, model, out, reactive)
    key = 0
    sx, sy = sensor(out, model)
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        if car_seen(sx, sy, out[base], out[base + 1], out[base + 3], out[base + 4], model, SIGHT):
            key = -1
            break
    return reward, key


@njit(cache=True)
def search_step(state, action_index, stream, data, out):
    """``CompiledModel.step``: the transition, its noise drawn from ``stream``, written into ``out``; ``data`` =
    (model vector,). The observation key is -1 (continuous) while the ego sees a car (observed with noise), else
    0: the ego alone is observed, exactly, so such observations from one history are all equal."""
    return _search_step(state, action_index, stream, data[0], out, True)


@njit(cache=True)
def search_step_ignoring(state, action_index, stream, data, out):
    """:func:`search_step` for a model whose drivers ignore the ego (``kernels.reacts`` False): the same numbers,
    compiled without the reaction."""
    return _search_step(state, action_index, stream, data[0], out, False)


@njit(cache=True)
def search_observe(next_state, action_index, stream, data):
    """``CompiledModel.observe``: per car [seen (1 or 0), z_x, z_y, z_v] (4 n,), the position and speed with the
    sensor's noise (the exact heading, a function of the velocity, is left out)."""
    model = data[0]
    n = (next_state.shape[0] - HEADER) // CAR_FIELDS
    out = np.zeros(4 * n)
    sx, sy = sensor(next_state, model)
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        x, vx, y, vy = next_state[base], next_state[base + 1], next_state[base + 3], next_state[base + 4]
        if car_seen(sx, sy, x, vx, y, vy, model, SIGHT):
            out[4 * i] = 1.0
            out[4 * i + 1] = x + model[SIGMA_POSITION] * standard_normal(stream)
            out[4 * i + 2] = y + model[SIGMA_POSITION] * standard_normal(stream)
            out[4 * i + 3] = math.hypot(vx, vy) + model[SIGMA_SPEED] * standard_normal(stream)
    return out


@njit(cache=True)
def search_log_likelihood(observation, action_index, next_state, data):
    """``CompiledModel.observation_log_likelihood`` of :func:`search_observe`'s observation: -inf when whether a car
    is seen differs, else the Gaussian log density of every observed position and speed."""
    model = data[0]
    n = (next_state.shape[0] - HEADER) // CAR_FIELDS
    sp, sv = max(model[SIGMA_POSITION], 1e-6), max(model[SIGMA_SPEED], 1e-6)
    total = 0.0
    sx, sy = sensor(next_state, model)
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        x, vx, y, vy = next_state[base], next_state[base + 1], next_state[base + 3], next_state[base + 4]
        seen = car_seen(sx, sy, x, vx, y, vy, model, SIGHT)
        if seen != (observation[4 * i] != 0.0):
            return -np.inf
        if seen:
            dx, dy = (observation[4 * i + 1] - x) / sp, (observation[4 * i + 2] - y) / sp
            dv = (observation[4 * i + 3] - math.hypot(vx, vy)) / sv
            total -= 0.5 * (dx * dx + dy * dy + dv * dv) + 2.0 * math.log(sp) + math.log(sv) \
                + 1.5 * math.log(2.0 * math.pi)
    return total


@njit(cache=True)
def search_is_terminal(state, data):
    """``CompiledModel.is_terminal``: collided or crossed."""
    return state[STATUS] != RUNNING
