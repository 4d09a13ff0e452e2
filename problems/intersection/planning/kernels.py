"""Compiled (numba) kernels of the T-junction's model: the generative step, the compiled model (and, re-exported from
``sampling.py``, belief sampling).

Distances are compared squared and lengths taken as sqrt(x^2 + y^2), not ``math.hypot`` (4x slower here; the
values agree with the reference's ``np.hypot`` to the last bit or two).

These are the loops of ``reference.py`` (the readable definition; the tests check both agree number for number);
the rollout policies' kernels, which step this model, are ``policies/kernels.py``. Noise comes in as arrays of
standard normals (layout in ``state.py``) that the caller draws from its ``numpy.random.Generator``: handing a
Generator itself to a numba function costs ~25 us per call, one numpy draw ~1-2 us. The compiled model's kernels
(the end of this module), called from inside the compiled search, draw their noise themselves: from the
``pomdpkit.compiled_random`` stream the search hands them, and only the numbers a transition reads
(:func:`draw_noise`). numba's disk cache keys each kernel on this file only: after editing
``pomdpkit/compiled_random.py`` (inlined here), delete this package's ``__pycache__/*.nbi`` and ``*.nbc``, or the
kernels keep the old draws; after editing this file, delete those of ``policies/`` too (they inline these).

Each call's overhead grows with its number of array arguments, so a problem's constants travel as ONE float
vector, the *model* (built by :func:`pack_model`):

- ``[0, N_PARAMS)``: the scalars indexed below (``DT``, ``MAX_SPEED``, ...);
- ``[THRESHOLDS, +2)``: per current mode, the normal draw below which the next mode is CV;
- ``[CV_PROBABILITY, +2)``: per current mode, the probability that the next is CV (Phi of the threshold);
- ``[DYNAMICS, +144)``: (2, 2, 6, 6): per mode (CV, CA) the transition matrix F and the noise factor S (S S^T = Q),
  both block-diagonal per axis (checked): the transition sums the 36 terms of the two 3 x 3 blocks;
- ``[NOISE_COLUMNS, +12)``: (2, 6): per mode, 1 where a column of S is not zero (its normal is drawn), else 0;
- ``[SIGHT, +SIGHT_SIZE)``: what the ego sees past the buildings (``visibility.sight_block``);
- ``[REACTION, +N_REACTION)``: the drivers' reaction to the ego and its braking cost (``reaction_kernel.py``);
- ``[PATH, end)``: (k, 6): the ego path's vertices, rows [s, x, y, heading of the segment starting there, its sin,
  its cos] (sin and cos by ``math``, as numba computes them: a lookup saves ~45 ns per step of a rollout).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.special import ndtr

from pomdpkit.compiled_random import standard_normal, uniform

from ..reward import ACCELERATIONS
from ..visibility import SIGHT_BUILDINGS, SIGHT_SIZE, car_seen
from .reaction_kernel import N_REACTION, pack_reaction, react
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

# --- the model vector ---------------------------------------------------------------------------------------
DT, MAX_SPEED, CAR_HALF_LENGTH, HIT_HALF_LENGTH, HIT_HALF_WIDTH = 0, 1, 2, 3, 4
SIGMA_POSITION, SIGMA_SPEED, SENSOR_RANGE, COLLISION_REWARD, GOAL_REWARD, PATH_LENGTH, DISCOUNT = 5, 6, 7, 8, 9, 10, 11
ACTION_COSTS = 12  # four entries, in the order of ACCELERATIONS
ACCELERATION_VALUES = 16  # four entries: ACCELERATIONS
N_PARAMS = 20
THRESHOLDS = N_PARAMS
CV_PROBABILITY = THRESHOLDS + 2
DYNAMICS = CV_PROBABILITY + 2
NOISE_COLUMNS = DYNAMICS + 2 * 2 * 6 * 6
SIGHT = NOISE_COLUMNS + 2 * 6
REACTION = SIGHT + SIGHT_SIZE
PATH = REACTION + N_REACTION


def pack_model(problem) -> np.ndarray:
    """The model vector of a ``TJunction`` (layout in the module docstring)."""
    g, reward, path = problem.geometry, problem.reward_model, problem.path
    p = np.zeros(N_PARAMS)
    p[DT], p[MAX_SPEED], p[PATH_LENGTH], p[DISCOUNT] = problem.dt, problem.max_speed, path.length, problem.discount
    p[CAR_HALF_LENGTH] = g.car_length / 2
    p[HIT_HALF_LENGTH] = g.car_length / 2 + problem.collision_margin / 2
    p[HIT_HALF_WIDTH] = g.car_width / 2 + problem.collision_margin / 2
    p[SIGMA_POSITION], p[SIGMA_SPEED] = problem.sensor.sigma_position, problem.sensor.sigma_speed
    p[SENSOR_RANGE] = problem.sensor.sensor_range
    p[COLLISION_REWARD], p[GOAL_REWARD] = reward.collision, reward.goal
    for k, a in enumerate(ACCELERATIONS):
        p[ACTION_COSTS + k] = reward.action_costs[a]
        p[ACCELERATION_VALUES + k] = a
    F, S, thresholds = problem.motion_arrays
    for name, matrix in (("F", F), ("S", S)):
        if np.any(matrix[:, :3, 3:]) or np.any(matrix[:, 3:, :3]):
            raise ValueError(f"the compiled kernels need the motion model's {name} block-diagonal per axis (x and y "
                             "independent, as MotionModel builds them); got coupled axes")
    dynamics = np.stack([F, S], axis=1)
    headings = np.append(path.headings, path.headings[-1])
    table = np.column_stack([path.s, path.points, headings, [math.sin(h) for h in headings],
                             [math.cos(h) for h in headings]])
    used = np.any(S != 0.0, axis=1).astype(float)  # (2, 6): the columns of each mode's S that are not zero
    return np.concatenate([p, thresholds, ndtr(thresholds), dynamics.reshape(-1), used.reshape(-1), problem.sight,
                           pack_reaction(problem), table.reshape(-1)])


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
    """(row, fraction): the offset in ``model`` of the path vertex starting the segment that holds arc length
    ``s``, and how far along it s lies (0 before the path, 1 beyond it).

    The table is read in place (``model[PATH + 6 * i + j]``): a reshaped view of it costs ~70 ns per call here,
    as much as the rest of the lookup."""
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
def path_pose(model, s):
    """(x, y, theta) at arc length s of the model's path table, as ``geometry.Path.pose``."""
    a, f = _path_segment(model, s)
    x, y = _path_point(model, a, f)
    return x, y, model[a + 3]


@njit(cache=True, inline="always")
def _reach(sin_t, cos_t, ax, ay, half_length, half_width):
    """Half the extent along the unit axis (ax, ay) of a footprint with heading (sin_t, cos_t)."""
    return half_length * abs(sin_t * ax + cos_t * ay) + half_width * abs(cos_t * ax - sin_t * ay)


@njit(cache=True, inline="always")
def footprints_overlap(ax, ay, a_sin, a_cos, bx, by, b_sin, b_cos, half_length, half_width):
    """The separating axis test of ``reference.rectangles_overlap``, headings given as (sin, cos)."""
    dx, dy = bx - ax, by - ay
    # footprints whose circumscribed circles are apart cannot overlap: the common case, decided cheaply
    if dx * dx + dy * dy > 4.0 * (half_length * half_length + half_width * half_width):
        return False
    for s_, c_ in ((a_sin, a_cos), (b_sin, b_cos)):
        for axis_x, axis_y in ((s_, c_), (c_, -s_)):
            reach = (_reach(a_sin, a_cos, axis_x, axis_y, half_length, half_width)
                     + _reach(b_sin, b_cos, axis_x, axis_y, half_length, half_width))
            if abs(dx * axis_x + dy * axis_y) > reach:
                return False
    return True


@njit(cache=True)
def rectangles_overlap(ax, ay, a_theta, bx, by, b_theta, half_length, half_width):
    """:func:`footprints_overlap` with headings as angles (radians clockwise from north)."""
    return footprints_overlap(ax, ay, math.sin(a_theta), math.cos(a_theta), bx, by, math.sin(b_theta),
                              math.cos(b_theta), half_length, half_width)


@njit(cache=True)
def transition(state, action_index, noise, model):
    """Next state vector and reward (``reference.reference_transition``); ``noise`` (n, >= TRANSITION_NOISE)."""
    nxt = np.empty_like(state)
    return nxt, transition_into(state, action_index, noise, model, nxt)


@njit(cache=True)
def transition_into(state, action_index, noise, model, nxt):
    """:func:`transition` writing the next state into ``nxt`` (not ``state``); returns the reward."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    a = model[ACCELERATION_VALUES + action_index]
    s, v = advance_ego(state[EGO_S], state[EGO_V], a, model[DT], model[MAX_SPEED])
    nxt[EGO_S], nxt[EGO_V], nxt[EGO_A], nxt[TIME] = s, v, a, state[TIME] + model[DT]
    ex, ey, e_sin, e_cos = path_frame(model, s)
    ex -= model[CAR_HALF_LENGTH] * e_sin  # the ego's centre, half a car behind its front bumper
    ey -= model[CAR_HALF_LENGTH] * e_cos
    collided, reward = False, model[ACTION_COSTS + action_index]
    touch_squared = 4.0 * (model[HIT_HALF_LENGTH] ** 2 + model[HIT_HALF_WIDTH] ** 2)  # circumscribed diameter^2
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        mode = 0 if noise[i, NOISE_MODE] < model[THRESHOLDS + int(state[base + MODE])] else 1
        f = DYNAMICS + 72 * mode  # F of this mode at f + 6 r + c, its noise factor S 36 entries on
        for axis in range(0, 6, 3):  # F and S are block-diagonal per axis (x, vx, ax), (y, vy, ay): 36 terms of 72
            for r in range(axis, axis + 3):
                total = 0.0
                for c in range(axis, axis + 3):
                    total += model[f + 6 * r + c] * state[base + c] + model[f + 36 + 6 * r + c] * noise[i, c]
                nxt[base + r] = total
        nxt[base + MODE] = mode
        reward += react(state, nxt, base, s, v, ex, ey, e_sin, e_cos, model, REACTION)  # 0 unless the block is on
        dx, dy = nxt[base] - ex, nxt[base + 3] - ey
        if not collided and dx * dx + dy * dy <= touch_squared:  # else too far apart to touch: no heading needed
            vx, vy = nxt[base + 1], nxt[base + 4]
            speed = math.sqrt(vx * vx + vy * vy)
            c_sin, c_cos = (vx / speed, vy / speed) if speed > 0.0 else (0.0, 1.0)  # heading atan2(vx, vy)
            collided = footprints_overlap(ex, ey, e_sin, e_cos, nxt[base], nxt[base + 3], c_sin, c_cos,
                                          model[HIT_HALF_LENGTH], model[HIT_HALF_WIDTH])
    if collided:
        nxt[STATUS] = COLLIDED
        reward += model[COLLISION_REWARD]
    elif s >= model[PATH_LENGTH]:
        nxt[STATUS] = CROSSED
        reward += model[GOAL_REWARD]
    else:
        nxt[STATUS] = RUNNING
    return reward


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


# --- the compiled model (``pomdpkit.compiled``): what the compiled POMCP-DPW calls ---------------------------------
@njit(cache=True)
def draw_noise(state, steps, stream, model):
    """The noise of ``steps`` transitions from ``state``, (steps, n, TRANSITION_NOISE), drawn from ``stream``
    (``pomdpkit.compiled_random``), only what the transitions read: each car's next mode, then standard normals in
    the columns its next mode's S uses (the rest stay 0).

    The mode is drawn as a uniform against the switching probability, and its column holds -inf (CV) or +inf
    (CA), which the transition's comparison with the normal threshold reads as that mode: a uniform costs a third
    of a normal. A car's mode sequence depends on its mode draws alone, so it is known before its process noise is
    drawn. Equal in distribution to a full draw of normals (a zero column of S multiplies its normal by 0) and
    cheaper: a CV car uses 4 of the 6 process-noise columns."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    noise = np.zeros((steps, n, TRANSITION_NOISE))
    for i in range(n):
        mode = int(state[HEADER + CAR_FIELDS * i + MODE])
        for t in range(steps):
            mode = 0 if uniform(stream) < model[CV_PROBABILITY + mode] else 1
            noise[t, i, NOISE_MODE] = -np.inf if mode == 0 else np.inf  # below / above any threshold
            used = NOISE_COLUMNS + 6 * mode
            for c in range(6):
                if model[used + c] != 0.0:
                    noise[t, i, c] = standard_normal(stream)
    return noise


@njit(cache=True)
def search_step(state, action_index, stream, data, out):
    """``CompiledModel.step``: the transition with its noise drawn from ``stream``, written into ``out``; ``data`` =
    (model vector,). The observation key is -1 (continuous) while a car is in sensor range (its position is
    observed with noise), else 0: the ego alone is observed, exactly, so such observations from one history are
    all equal."""
    model = data[0]
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    reward = transition_into(state, action_index, draw_noise(state, 1, stream, model)[0], model, out)
    key = 0
    sx, sy = sensor(out, model)
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        if car_seen(sx, sy, out[base], out[base + 1], out[base + 3], out[base + 4], model, SIGHT):
            key = -1
            break
    return reward, key


@njit(cache=True)
def search_observe(next_state, action_index, stream, data):
    """``CompiledModel.observe``: per car [in sensor range (1 or 0), z_x, z_y, z_v] (4 n,), the position and speed
    with the sensor's noise (the exact heading, a function of the velocity, is left out)."""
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
    """``CompiledModel.observation_log_likelihood`` of :func:`search_observe`'s observation: -inf when a car's
    sensor range differs, else the Gaussian log density of every observed position and speed."""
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
