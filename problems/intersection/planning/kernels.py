"""Compiled (numba) kernels of the T-junction's model: the model vector and the generative step (belief sampling
is ``sampling.py``, re-exported here; the compiled model the search calls is ``search_kernels.py``).

Distances are compared squared and lengths taken as sqrt(x^2 + y^2), not ``math.hypot`` (4x slower here; the
values agree with the reference's ``np.hypot`` to the last bit or two).

These are the loops of ``reference.py`` (the readable definition; the tests check both agree number for number);
the rollout policies' kernels, which step this model, are ``policies/kernels.py``. Noise comes in as arrays of
standard normals (layout in ``state.py``) drawn by the caller (a Generator handed to a numba function costs ~25 us
per call), or, inside the compiled search, from the ``pomdpkit.compiled_random`` stream the search hands it, as a
transition reads it (:func:`transition_drawn`, the numbers of :func:`draw_noise`). numba's disk cache keys each
kernel on this file only: after editing ``pomdpkit/compiled_random.py``, ``visibility.py``, ``footprint_kernels.py``,
``reaction_kernel.py`` or ``car_kernels.py`` (inlined here), delete this package's ``__pycache__/*.nbi`` and
``*.nbc``; after editing this file, delete those of ``policies/`` too (they inline these).

The model's constants travel as ONE float vector, the *model* (``model_vector.py``: its layout and
:func:`pack_model`, re-exported here).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pomdpkit.compiled_random import (
    load_words,
    standard_normal,
    store_words,
    uniform,
    uniform_of,
)

from ..visibility import SIGHT_BUILDINGS, car_seen
from .car_kernels import draw_car_noise, next_car, used_columns
from .footprint_kernels import hits_ego
from .model_vector import (  # noqa: F401 (the layout and pack_model, re-exported)
    ACCELERATION_VALUES,
    ACTION_COSTS,
    CAR_HALF_LENGTH,
    COLLISION_REWARD,
    CV_PROBABILITY,
    DISCOUNT,
    DT,
    GOAL_REWARD,
    HIT_HALF_LENGTH,
    HIT_HALF_WIDTH,
    MAX_SPEED,
    N_PARAMS,
    NOISE_COLUMNS,
    PATH,
    PATH_LENGTH,
    REACTION,
    SENSOR_RANGE,
    SIGHT,
    SIGMA_POSITION,
    SIGMA_SPEED,
    THRESHOLDS,
    pack_model,
)
from .reaction_kernel import R_ON, react
from .sampling import sample_state, sample_state_into, sample_states  # noqa: F401 (the belief's, re-exported)
from .state import (
    CAR_FIELDS,
    COLLIDED,
    CROSSED,
    EGO_A,
    EGO_S,
    EGO_V,
    HEADER,
    MODE,
    NOISE_MODE,
    NOISE_SENSOR,
    RUNNING,
    STATUS,
    TIME,
    TRANSITION_NOISE,
)


@njit(cache=True, inline="always")
def advance_ego(s, v, a, dt, max_speed):
    v_next = v + a * dt
    if v_next < 0.0:
        return s + v * v / (2.0 * -a), 0.0
    if v_next > max_speed:
        return s + dt * (v + max_speed) / 2.0, max_speed
    return s + v * dt + a * dt * dt / 2.0, v_next


@njit(cache=True, inline="always")
def _path_segment(model, s):
    """(row, fraction): the offset in ``model`` of the path vertex starting the segment holding arc length ``s``,
    and how far along it s lies (0 before the path, 1 beyond); read in place (a reshaped view costs ~70 ns)."""
    k = (model.shape[0] - PATH) // 6
    if s <= model[PATH]:
        return PATH, 0.0
    last = PATH + 6 * (k - 1)
    if s >= model[last]:
        return last - 6, 1.0  # the end of the last segment
    lo, hi = 0, k - 1  # invariant: s(lo) <= s < s(hi)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if model[PATH + 6 * mid] <= s:
            lo = mid
        else:
            hi = mid
    a = PATH + 6 * lo
    return a, (s - model[a]) / (model[a + 6] - model[a])


@njit(cache=True, inline="always")
def _path_segment_from(model, s, lo):
    """:func:`_path_segment` found by walking forward from vertex ``lo`` (a vertex index whose arc length is at
    most ``s``, or 0), not by bisection: (row, fraction, the segment's vertex index). The same segment (the last
    vertex at or before s) for the same s, so the same values; cheaper when s grows in short steps from the last
    lookup (``path_obstacle``'s 1 m steps: 0-3 vertices a step, where bisection costs ~20 ns of mispredictions)."""
    k = (model.shape[0] - PATH) // 6
    if s <= model[PATH]:
        return PATH, 0.0, 0
    last = PATH + 6 * (k - 1)
    if s >= model[last]:
        return last - 6, 1.0, k - 2
    while model[PATH + 6 * (lo + 1)] <= s:
        lo += 1
    a = PATH + 6 * lo
    return a, (s - model[a]) / (model[a + 6] - model[a]), lo


@njit(cache=True, inline="always")
def _path_point(model, a, f):
    """(x, y) a fraction ``f`` along the segment starting at row offset ``a``; at f = 1 (beyond the end, or a
    hair before a vertex by rounding) the vertex itself, as the geometry returns it."""
    if f == 1.0:
        return model[a + 7], model[a + 8]
    return model[a + 1] + f * (model[a + 7] - model[a + 1]), model[a + 2] + f * (model[a + 8] - model[a + 2])


@njit(cache=True, inline="always")
def path_frame(model, s):
    """(x, y, sin theta, cos theta) at arc length s of the model's path, theta its heading there."""
    a, f = _path_segment(model, s)
    x, y = _path_point(model, a, f)
    return x, y, model[a + 4], model[a + 5]


@njit(cache=True, inline="always")
def path_vertex(model, s):
    """The index of the path vertex starting the segment that holds arc length ``s`` (by bisection)."""
    return (_path_segment(model, s)[0] - PATH) // 6


@njit(cache=True, inline="always")
def path_frame_from(model, s, lo):
    """:func:`path_frame` at arc length ``s``, walking forward from path vertex ``lo`` (at or before s, or 0):
    (x, y, sin theta, cos theta, the vertex starting s's segment, to walk on from)."""
    a, f, lo = _path_segment_from(model, s, lo)
    x, y = _path_point(model, a, f)
    return x, y, model[a + 4], model[a + 5], lo


@njit(cache=True, inline="always")
def path_pose(model, s):
    """(x, y, theta) at arc length s of the model's path table, as ``geometry.Path.pose``."""
    a, f = _path_segment(model, s)
    x, y = _path_point(model, a, f)
    return x, y, model[a + 3]


@njit(cache=True)
def transition(state, action_index, noise, model):
    """Next state vector and reward (``reference.reference_transition``); ``noise`` (n, >= TRANSITION_NOISE)."""
    nxt = np.empty_like(state)
    return nxt, transition_into(state, action_index, noise, model, nxt)


# A transition's pieces read ``model`` before writing ``nxt`` (loads after the stores measured ~50 ns a step more)
@njit(cache=True, inline="always")
def _next_ego(state, action_index, model):
    """The ego's next (s, v, a) and its centre's pose (x, y, sin, cos) there, half a car behind its front bumper."""
    a = model[ACCELERATION_VALUES + action_index]
    s, v = advance_ego(state[EGO_S], state[EGO_V], a, model[DT], model[MAX_SPEED])
    x, y, e_sin, e_cos = path_frame(model, s)
    return s, v, a, x - model[CAR_HALF_LENGTH] * e_sin, y - model[CAR_HALF_LENGTH] * e_cos, e_sin, e_cos


@njit(cache=True, inline="always")
def _next_ego_at(state, action_index, model, frame):
    """:func:`_next_ego` reusing ``frame`` = (s, x, y, sin, cos), the path's frame at arc length s (``path_frame``),
    when the ego's next arc length is that s (a waiting ego stays put: no search of the path); returns its values
    and the frame at the next arc length."""
    a = model[ACCELERATION_VALUES + action_index]
    s, v = advance_ego(state[EGO_S], state[EGO_V], a, model[DT], model[MAX_SPEED])
    frame_s, x, y, e_sin, e_cos = frame
    if s != frame_s:
        x, y, e_sin, e_cos = path_frame(model, s)
    half = model[CAR_HALF_LENGTH]
    return s, v, a, x - half * e_sin, y - half * e_cos, e_sin, e_cos, (s, x, y, e_sin, e_cos)


NO_FRAME = (np.nan, 0.0, 0.0, 0.0, 0.0)
"""A frame (s, x, y, sin, cos) no arc length matches (nan): :func:`transition_words_at` searches the path."""


@njit(cache=True, inline="always")
def _store_car(nxt, base, mode, x, vx, ax, y, vy, ay):
    nxt[base], nxt[base + 1], nxt[base + 2], nxt[base + 3], nxt[base + 4], nxt[base + 5] = x, vx, ax, y, vy, ay
    nxt[base + MODE] = mode


@njit(cache=True, inline="always")
def _react_and_hit(state, nxt, base, x, vx, y, vy, s, v, ex, ey, e_sin, e_cos, model, reactive):
    """After the car at ``base`` stepped to (x, vx, y, vy), stored in ``nxt``: its reaction to the ego
    (``reaction_kernel.react``, only with the block on; it may rewrite the car's step in ``nxt``) and whether it then
    overlaps the ego. Returns (reward, hit). ``reactive`` False (a literal): the block is known to be off, and the
    reaction's code is left out of the compiled step."""
    reward = 0.0
    if reactive and model[REACTION + R_ON] != 0.0:  # off, the step stays in registers (read back, ~2x slower)
        reward = react(state, nxt, base, s, v, ex, ey, e_sin, e_cos, model, REACTION)
        x, vx, y, vy = nxt[base], nxt[base + 1], nxt[base + 3], nxt[base + 4]
    return reward, hits_ego(x, vx, y, vy, ex, ey, e_sin, e_cos, model[HIT_HALF_LENGTH], model[HIT_HALF_WIDTH])


def reacts(model: np.ndarray) -> bool:
    """Whether the model vector's drivers react to the ego or their braking costs (its reaction block is on):
    False lets a caller pick the kernels compiled without the reaction (``*_ignoring``, :func:`transition_drawn_as`),
    which give the same numbers."""
    return bool(model[REACTION + R_ON] != 0.0)


@njit(cache=True, inline="always")
def _settle(state, nxt, s, v, a, collided, reward, model):
    """Write the ego, the time and the status into ``nxt``; returns the step's reward (``reward``, the action's cost
    and the cars' reactions, plus the collision's or the goal's)."""
    time, crossed = state[TIME] + model[DT], s >= model[PATH_LENGTH]
    reward += model[COLLISION_REWARD] if collided else (model[GOAL_REWARD] if crossed else 0.0)
    nxt[EGO_S], nxt[EGO_V], nxt[EGO_A], nxt[TIME] = s, v, a, time
    nxt[STATUS] = COLLIDED if collided else (CROSSED if crossed else RUNNING)
    return reward


@njit(cache=True)
def transition_into(state, action_index, noise, model, nxt):
    """:func:`transition` writing the next state into ``nxt`` (not ``state``); returns the reward."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    s, v, a, ex, ey, e_sin, e_cos = _next_ego(state, action_index, model)
    collided, reward = False, model[ACTION_COSTS + action_index]
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        mode = 0 if noise[i, NOISE_MODE] < model[THRESHOLDS + int(state[base + MODE])] else 1
        x, vx, ax, y, vy, ay = next_car(state, base, mode, model, noise[i, 0], noise[i, 1], noise[i, 2],
                                         noise[i, 3], noise[i, 4], noise[i, 5])
        _store_car(nxt, base, mode, x, vx, ax, y, vy, ay)
        car_reward, hit = _react_and_hit(state, nxt, base, x, vx, y, vy, s, v, ex, ey, e_sin, e_cos, model, True)
        reward, collided = reward + car_reward, collided or hit
    return _settle(state, nxt, s, v, a, collided, reward, model)


@njit(cache=True, inline="always")
def transition_drawn(state, action_index, stream, model, nxt):
    """:func:`transition_into` drawing its noise from ``stream`` (every car's, before any car moves), exactly the
    numbers and in the order of one step of :func:`draw_noise` (so both give the same state bit for bit), with no
    noise array."""
    return transition_drawn_as(state, action_index, stream, model, nxt, True)


@njit(cache=True, inline="always")
def transition_drawn_as(state, action_index, stream, model, nxt, reactive):
    """:func:`transition_drawn`, or, ``reactive`` False (a literal), the same numbers for a model whose drivers
    ignore the ego (``reacts(model)`` False) compiled without the reaction: its code in the car step costs the
    rollouts ~1.2x even when off."""
    s0, s1, s2, s3 = load_words(stream)
    reward, s0, s1, s2, s3 = transition_words(state, action_index, s0, s1, s2, s3, model, nxt, reactive)
    store_words(stream, s0, s1, s2, s3)
    return reward


@njit(cache=True, inline="always")
def transition_words(state, action_index, s0, s1, s2, s3, model, nxt, reactive):
    """:func:`transition_drawn_as` on the stream's four words held in variables (``compiled_random.load_words``):
    (reward, s0, s1, s2, s3 advanced). A rollout keeps the words in registers over all its steps."""
    reward, s0, s1, s2, s3, _ = transition_words_at(state, action_index, s0, s1, s2, s3, model, nxt, reactive,
                                                    NO_FRAME)
    return reward, s0, s1, s2, s3


@njit(cache=True, inline="always")
def transition_words_at(state, action_index, s0, s1, s2, s3, model, nxt, reactive, frame):
    """:func:`transition_words` given ``frame``, the path's frame (s, x, y, sin, cos) at some arc length s
    (:data:`NO_FRAME`: none), reused when the ego ends the step there: (reward, s0, s1, s2, s3, the frame at the
    ego's new arc length). ``nxt`` must not be ``state``: each car's noise passes through its slots in ``nxt``."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    s, v, a, ex, ey, e_sin, e_cos, frame = _next_ego_at(state, action_index, model, frame)
    # Every car's draws first, then every car's motion: the same numbers in the same order, but the drawing loop
    # holds little besides the stream's words, which then stay in registers (drawn beside the motion's values,
    # they were spilled to memory at every draw: ~5 % of a 6-car decision).
    used_cv, used_ca = used_columns(model, 0), used_columns(model, 1)
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        u, s0, s1, s2, s3 = uniform_of(s0, s1, s2, s3)
        mode = 0 if u < model[CV_PROBABILITY + int(state[base + MODE])] else 1
        nxt[base + MODE] = mode
        s0, s1, s2, s3 = draw_car_noise(s0, s1, s2, s3, used_cv if mode == 0 else used_ca, nxt, base)
    collided, reward = False, model[ACTION_COSTS + action_index]
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        mode = int(nxt[base + MODE])
        x, vx, ax, y, vy, ay = next_car(state, base, mode, model, nxt[base], nxt[base + 1], nxt[base + 2],
                                         nxt[base + 3], nxt[base + 4], nxt[base + 5])
        _store_car(nxt, base, mode, x, vx, ax, y, vy, ay)
        car_reward, hit = _react_and_hit(state, nxt, base, x, vx, y, vy, s, v, ex, ey, e_sin, e_cos, model,
                                         reactive)
        reward, collided = reward + car_reward, collided or hit
    return _settle(state, nxt, s, v, a, collided, reward, model), s0, s1, s2, s3, frame


@njit(cache=True, inline="always")
def sensor(state, model):
    """The ego's sensor (x, y): its front bumper on the path; (0, 0), unused, without buildings."""
    return path_frame(model, state[EGO_S])[:2] if model[SIGHT + SIGHT_BUILDINGS] else (0.0, 0.0)


@njit(cache=True)
def measure(state, noise, model):
    """Observation rows [z_x, z_y, theta, z_v] (m, 4) of the cars the ego sees, in car order."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    rows = np.empty((n, 4))
    m = 0
    sx, sy = sensor(state, model)
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        x, vx, y, vy = state[base], state[base + 1], state[base + 3], state[base + 4]
        if not car_seen(sx, sy, x, vx, y, vy, model, SIGHT):
            continue
        rows[m, 0] = x + model[SIGMA_POSITION] * noise[i, NOISE_SENSOR]
        rows[m, 1] = y + model[SIGMA_POSITION] * noise[i, NOISE_SENSOR + 1]
        rows[m, 2] = math.atan2(vx, vy)
        rows[m, 3] = math.hypot(vx, vy) + model[SIGMA_SPEED] * noise[i, NOISE_SENSOR + 2]
        m += 1
    return rows[:m]


@njit(cache=True)
def step(state, action_index, noise, model):
    """The generative step: (next state, observation rows of the cars in sensor range, reward)."""
    nxt, reward = transition(state, action_index, noise, model)
    return nxt, measure(nxt, noise, model), reward


# --- the noise the compiled model and the rollouts draw (``search_kernels.py``, ``policies/kernels.py``) --------
@njit(cache=True)
def draw_noise(state, steps, stream, model):
    """The noise of ``steps`` transitions from ``state``, (steps, n, TRANSITION_NOISE), from ``stream``
    (``pomdpkit.compiled_random``), only what they read, step by step and car by car as :func:`transition_drawn`
    draws it: the next mode as a uniform against the switching probability (a third of a normal's cost), stored as
    -inf (CV) or +inf (CA), which the transition's threshold reads as that mode, then normals in the columns the
    mode's S uses (the rest stay 0). Equal in distribution to a full draw of normals: a CV car reads 4 of 6."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    noise = np.zeros((steps, n, TRANSITION_NOISE))
    modes = state[HEADER + MODE::CAR_FIELDS].astype(np.int64)
    for t in range(steps):
        for i in range(n):
            mode = 0 if uniform(stream) < model[CV_PROBABILITY + modes[i]] else 1
            modes[i] = mode
            noise[t, i, NOISE_MODE] = -np.inf if mode == 0 else np.inf  # below / above any threshold
            used = NOISE_COLUMNS + 6 * mode
            for c in range(6):
                if model[used + c] != 0.0:
                    noise[t, i, c] = standard_normal(stream)
    return noise
