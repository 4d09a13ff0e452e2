"""Compiled (numba) kernels of the T-junction's rollout policies: the paper's TTC rule and the yielding rule, as
actions on a state vector, as rollouts and as the compiled search's leaf estimators.

These are the rules of ``baselines.py`` and ``rollouts.py`` on planner states, stepped by the model kernels
(``planning/kernels.py``, the *model* vector of ``planning/model_vector.py``). Each rule's constants travel as a
second small float vector: the TTC rule's *policy* (:func:`pack_policy`) and the yielding rule's
(:func:`pack_yielding`). numba's disk cache keys each kernel on its own file only, and these inline the model
kernels: after editing ``planning/`` (or ``pomdpkit/compiled_random.py``), delete this package's
``__pycache__/*.nbi`` and ``*.nbc`` too, or these kernels keep the old model.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pomdpkit.compiled_random import load_words, store_words

from ..planning.kernels import (
    ACCELERATION_VALUES,
    ACTION_COSTS,
    CAR_HALF_LENGTH,
    DISCOUNT,
    DT,
    GOAL_REWARD,
    MAX_SPEED,
    NO_FRAME,
    PATH_LENGTH,
    SENSOR_RANGE,
    advance_ego,
    path_frame,
    path_frame_from,
    path_vertex,
    transition_into,
    transition_words,
    transition_words_at,
)
from ..planning.state import CAR_FIELDS, EGO_S, EGO_V, HEADER, RUNNING, STATUS

_NO_NOISE = np.zeros((0, 0, 0))  # the noise argument of a rollout that draws its own (never read)

# --- the policy vector ----------------------------------------------------------------------------------------
TTC_THRESHOLD, STOP_LINE_S, IDM_MAX_ACCELERATION, IDM_DESIRED_SPEED, IDM_DELTA = 0, 1, 2, 3, 4
N_POLICY = 5


def pack_policy(threshold: float, stop_line_s: float, max_acceleration: float, desired_speed: float,
                delta: float) -> np.ndarray:
    """The TTC rule's vector: threshold (s), stop line arc length (m) and the IDM's a (m/s^2), v0 (m/s), delta."""
    p = np.zeros(N_POLICY)
    p[TTC_THRESHOLD], p[STOP_LINE_S] = threshold, stop_line_s
    p[IDM_MAX_ACCELERATION], p[IDM_DESIRED_SPEED], p[IDM_DELTA] = max_acceleration, desired_speed, delta
    return p


# --- the TTC rule on a state -----------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def min_time_to_collision(state, model):
    """Smallest TTC (s) over the cars in sensor range: distance from a car's front bumper to the line x = x_ego
    over its closing speed relative to the ego; inf when no car approaches (``baselines.time_to_collision``)."""
    return conflicting_time_to_collision(state, model, 2.0)


@njit(cache=True, inline="always")
def nearest_action(acceleration, model):
    """Index of the action nearest to ``acceleration`` (the lower one on a tie)."""
    best, best_gap = 0, np.inf
    for k in range(4):
        gap = abs(model[ACCELERATION_VALUES + k] - acceleration)
        if gap < best_gap:
            best, best_gap = k, gap
    return best


@njit(cache=True, inline="always")
def power(x, delta):
    """x ** delta, by two multiplications for the IDM's usual delta = 4 (a general power costs ~30 ns here,
    once per rollout step; the two agree to an ulp or so)."""
    if delta == 4.0:
        x2 = x * x
        return x2 * x2
    return x ** delta


@njit(cache=True, inline="always")
def idm_acceleration(v, policy):
    return policy[IDM_MAX_ACCELERATION] * (1.0 - power(v / policy[IDM_DESIRED_SPEED], policy[IDM_DELTA]))


@njit(cache=True, inline="always")
def ttc_action(state, model, policy):
    """Action index of the memoryless TTC rule (``rollouts.TTCRolloutPolicy``)."""
    return ttc_action_at(state, model, policy, NO_FRAME)[0]


@njit(cache=True, inline="always")
def ttc_action_at(state, model, policy, frame):
    """:func:`ttc_action` given ``frame``, the path's frame (s, x, y, sin, cos) at some arc length s, reused when s is
    the ego's (``NO_FRAME``: none): (action index, the frame at the ego's arc length if the rule needed it, else
    ``frame``)."""
    moving = state[EGO_V] > 0.0 or state[EGO_S] > policy[STOP_LINE_S] + 1e-9
    if moving:
        return nearest_action(idm_acceleration(state[EGO_V], policy), model), frame
    frame_s, x, y, sin_theta, cos_theta = frame
    if state[EGO_S] != frame_s:
        x, y, sin_theta, cos_theta = path_frame(model, state[EGO_S])
    frame = (state[EGO_S], x, y, sin_theta, cos_theta)
    if _conflicting_ttc_at(state, model, 2.0, x, sin_theta) > policy[TTC_THRESHOLD]:
        return nearest_action(idm_acceleration(state[EGO_V], policy), model), frame
    return nearest_action(0.0, model), frame


@njit(cache=True, inline="always")
def _step(state, t, action, noise, words, drawn, reactive, model, nxt):
    """One rollout step from ``state`` into ``nxt``, its noise ``noise[t]`` or, ``drawn``, from the stream's four
    ``words`` (``compiled_random.load_words``); with ``reactive`` False (a literal) the transition without the
    drivers' reaction (the model's block is off). Returns (reward, words advanced)."""
    s0, s1, s2, s3 = words
    if not drawn:
        return transition_into(state, action, noise[t], model, nxt), s0, s1, s2, s3
    return transition_words(state, action, s0, s1, s2, s3, model, nxt, reactive)


# The rollouts step from ``here`` into ``there`` and copy it back, rather than swap the two names each step (a copy
# of ~50 floats costs a few ns; two steps a pass would compile each step twice). Each rollout loop is compiled on its
# own without reference counting (``_nrt=False``, the ``*_loop`` kernels, one per literal pair (drawn, reactive)),
# on two buffers its caller allocates: inlined into a counting function, numba counted the arrays its pieces pass
# around at every step (perf: ~15 % of a courteous decision in dense traffic).
@njit(cache=True, inline="always")
def _copy(source, target):
    for j in range(source.shape[0]):
        target[j] = source[j]


@njit(cache=True, inline="always")
def _buffers(state):
    """Two state buffers for a rollout loop, in one allocation."""
    buffers = np.empty((2, state.shape[0]))
    return buffers[0], buffers[1]



@njit(cache=True, inline="always")
def _ttc_return(state, depth, noise, stream, drawn, reactive, model, policy, here, there):
    """:func:`ttc_rollout` with each step's noise from ``noise`` or, ``drawn``, from ``stream`` as it is read,
    stepping between the buffers ``here`` and ``there`` (no allocation)."""
    total, weight = 0.0, 1.0
    _copy(state, here)
    s0, s1, s2, s3 = load_words(stream)  # the stream in registers over the steps, stored back at the end
    frame = NO_FRAME  # the path's frame at the ego's arc length, once searched: a waiting ego needs it each step
    for t in range(depth):
        if here[STATUS] != RUNNING:
            break
        action, frame = ttc_action_at(here, model, policy, frame)
        if drawn:
            reward, s0, s1, s2, s3, frame = transition_words_at(here, action, s0, s1, s2, s3, model, there,
                                                                reactive, frame)
        else:
            reward = transition_into(here, action, noise[t], model, there)
        total += weight * reward
        _copy(there, here)
        weight *= model[DISCOUNT]
    store_words(stream, s0, s1, s2, s3)
    return total


@njit(cache=True)
def ttc_rollout(state, depth, noise, model, policy):
    """Discounted return of the TTC rule from ``state`` for at most ``depth`` steps or until terminal;
    ``noise`` (depth, n, TRANSITION_NOISE) holds each step's noise (``state.py``; from :func:`draw_noise`, the mode
    column is -inf or +inf)."""
    here, there = _buffers(state)
    return _ttc_loop(state, depth, noise, np.zeros(4, np.uint64), model, policy, here, there)


@njit(cache=True, _nrt=False)
def _ttc_loop(state, depth, noise, stream, model, policy, here, there):
    return _ttc_return(state, depth, noise, stream, False, True, model, policy, here, there)


@njit(cache=True, _nrt=False)
def _ttc_drawn_loop(state, depth, stream, model, policy, here, there):
    return _ttc_return(state, depth, _NO_NOISE, stream, True, True, model, policy, here, there)


@njit(cache=True, _nrt=False)
def _ttc_drawn_ignoring_loop(state, depth, stream, model, policy, here, there):
    return _ttc_return(state, depth, _NO_NOISE, stream, True, False, model, policy, here, there)


# --- the yielding rollout: gap acceptance at the stop line, IDM car-following on the path ahead -----------------
# Its constants travel as a third small vector, the *yielding policy* (:func:`pack_yielding`).
Y_THRESHOLD, Y_STOP_LINE_S, Y_MAX_ACCELERATION, Y_DESIRED_SPEED, Y_DELTA = 0, 1, 2, 3, 4
Y_HEADWAY, Y_MIN_GAP, Y_COMFORT_DECELERATION, Y_LOOKAHEAD, Y_CLEARANCE, Y_TAIL, Y_LANES = 5, 6, 7, 8, 9, 10, 11
N_YIELDING = 12


def pack_yielding(threshold: float, stop_line_s: float, max_acceleration: float, desired_speed: float,
                  delta: float, headway: float, min_gap: float, comfort_deceleration: float, lookahead: float,
                  clearance: float, tail: bool, conflicting_lanes: int) -> np.ndarray:
    """The yielding rule's vector (``rollouts.YieldingParameters`` documents each value; m, s, m/s^2);
    ``conflicting_lanes``: 1 when only the near (eastbound, y < 0) lane conflicts with the ego's path (the right
    turn), 2 when both do."""
    return np.array([threshold, stop_line_s, max_acceleration, desired_speed, delta, headway, min_gap,
                     comfort_deceleration, lookahead, clearance, 1.0 if tail else 0.0, float(conflicting_lanes)])


@njit(cache=True, inline="always")
def conflicting_time_to_collision(state, model, lanes):
    """:func:`min_time_to_collision` over the cars of the conflicting lanes only (``lanes`` 1: the near lane,
    y < 0; 2: both)."""
    ego_x, _, sin_theta, _ = path_frame(model, state[EGO_S])
    return _conflicting_ttc_at(state, model, lanes, ego_x, sin_theta)


@njit(cache=True, inline="always")
def _conflicting_ttc_at(state, model, lanes, ego_x, sin_theta):
    """:func:`conflicting_time_to_collision` given the path's x and sin(heading) at the ego's arc length."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    ego_vx = state[EGO_V] * sin_theta
    all_lanes = lanes >= 2.0
    range_squared, half = model[SENSOR_RANGE] ** 2, model[CAR_HALF_LENGTH]
    best = np.inf
    for i in range(n):
        # without branches (the cars' sides and lanes mix, so branches on them are mispredicted): every car's TTC
        # is computed, and kept only when the car is seen, in a conflicting lane and closing
        base = HEADER + CAR_FIELDS * i
        x, vx, y = state[base], state[base + 1], state[base + 3]
        dx = x - ego_x
        closing = ego_vx - vx if dx > 0.0 else vx - ego_vx
        ttc = max(abs(dx) - half, 0.0) / (closing if closing > 0.0 else 1.0)
        counts = (x * x + y * y <= range_squared) & (closing > 0.0) & ((y < 0.0) | all_lanes)
        best = ttc if counts & (ttc < best) else best
    return best


@njit(cache=True, inline="always")
def path_obstacle(state, model, policy):
    """(gap, speed): arc length (m) from the ego's front bumper to the first point of its path ahead (within the
    lookahead, 1 m steps) that lies within ``clearance`` of a car's centre line, and that car's speed along the
    path there (m/s, >= 0); (inf, 0) when the path ahead is clear."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    s_front, lookahead, clearance = state[EGO_S], policy[Y_LOOKAHEAD], policy[Y_CLEARANCE]
    half = model[CAR_HALF_LENGTH]
    start = path_vertex(model, s_front)  # the 1 m steps along the path below walk on from here
    fx, fy, _, _, _ = path_frame_from(model, s_front, start)
    best_gap, best_speed = np.inf, 0.0
    for i in range(n):
        base = HEADER + CAR_FIELDS * i
        x, vx, y, vy = state[base], state[base + 1], state[base + 3], state[base + 4]
        if (x - fx) ** 2 + (y - fy) ** 2 > (lookahead + half + clearance) ** 2:
            continue
        speed = math.sqrt(vx * vx + vy * vy)
        ux, uy = (vx / speed, vy / speed) if speed > 0.1 else (1.0, 0.0)  # a stopped car lies along its lane
        k, vertex = 0.0, start
        while k <= lookahead and k < best_gap:
            px, py, sin_theta, cos_theta, vertex = path_frame_from(model, s_front + k, vertex)
            along = min(max((px - x) * ux + (py - y) * uy, -half), half)
            if (px - x - along * ux) ** 2 + (py - y - along * uy) ** 2 < clearance * clearance:
                best_gap = k
                best_speed = max(vx * sin_theta + vy * cos_theta, 0.0)
                break
            k += 1.0
    return best_gap, best_speed


@njit(cache=True, inline="always")
def idm_following(v, gap, leader_speed, policy):
    """The IDM's acceleration (m/s^2) at speed ``v`` behind a leader ``gap`` m ahead moving at ``leader_speed``
    (gap inf: free road)."""
    free = 1.0 - power(v / policy[Y_DESIRED_SPEED], policy[Y_DELTA])
    if gap == np.inf:
        return policy[Y_MAX_ACCELERATION] * free
    a, b = policy[Y_MAX_ACCELERATION], policy[Y_COMFORT_DECELERATION]
    desired = policy[Y_MIN_GAP] + max(v * policy[Y_HEADWAY] + v * (v - leader_speed) / (2.0 * math.sqrt(a * b)), 0.0)
    return a * (free - (desired / max(gap, 0.01)) ** 2)


@njit(cache=True, inline="always")
def yielding_action(state, model, policy):
    """Action index of the yielding rule: on the stop line, wait while a car's TTC is within the threshold;
    past it, drive the IDM behind the first car on the path ahead (free road if none).

    Past the stop line the ego is in the junction, where the priority drivers yield to it (SUMO's junction
    model, and people): stopping there makes them brake and wait for it. The rule therefore commits once it
    has crossed the line, and a planner using it values any creep over the line as a commitment to cross."""
    s, v = state[EGO_S], state[EGO_V]
    if (s <= policy[Y_STOP_LINE_S] + 1e-9
            and conflicting_time_to_collision(state, model, policy[Y_LANES]) <= policy[Y_THRESHOLD]):
        return nearest_action(0.0, model) if v <= 0.0 else 0
    gap, leader_speed = path_obstacle(state, model, policy)
    return nearest_action(idm_following(v, gap, leader_speed, policy), model)


@njit(cache=True)
def free_road_tail(s, v, weight, model, policy):
    """Discounted return (from weight ``weight``) of driving the quantized free-road IDM from (s, v) alone
    until the ego crosses: the leaf value beyond the rollout's horizon, without the other cars."""
    total = 0.0
    for _ in range(400):
        k = nearest_action(idm_following(v, np.inf, 0.0, policy), model)
        s, v = advance_ego(s, v, model[ACCELERATION_VALUES + k], model[DT], model[MAX_SPEED])
        if s >= model[PATH_LENGTH]:
            return total + weight * (model[ACTION_COSTS + k] + model[GOAL_REWARD])
        total += weight * model[ACTION_COSTS + k]
        weight *= model[DISCOUNT]
    return total


@njit(cache=True, inline="always")
def _yielding_return(state, depth, noise, stream, drawn, reactive, model, policy, here, there):
    """:func:`yielding_rollout` with each step's noise from ``noise`` or, ``drawn``, from ``stream``, stepping
    between the buffers ``here`` and ``there``."""
    total, weight = 0.0, 1.0
    _copy(state, here)
    s0, s1, s2, s3 = load_words(stream)  # the stream in registers over the steps, stored back at the end
    for t in range(depth):
        if here[STATUS] != RUNNING:
            break
        action = yielding_action(here, model, policy)
        reward, s0, s1, s2, s3 = _step(here, t, action, noise, (s0, s1, s2, s3), drawn, reactive, model, there)
        total += weight * reward
        _copy(there, here)
        weight *= model[DISCOUNT]
    store_words(stream, s0, s1, s2, s3)
    if policy[Y_TAIL] > 0.0 and here[STATUS] == RUNNING:
        total += free_road_tail(here[EGO_S], here[EGO_V], weight, model, policy)
    return total


@njit(cache=True)
def yielding_rollout(state, depth, noise, model, policy):
    """Discounted return of the yielding rule from ``state`` for at most ``depth`` steps or until terminal, plus
    (when the policy's tail flag is set and the ego is still running) the free-road tail beyond; ``noise``
    (depth, n, TRANSITION_NOISE)."""
    here, there = _buffers(state)
    return _yielding_loop(state, depth, noise, np.zeros(4, np.uint64), model, policy, here, there)


@njit(cache=True, _nrt=False)
def _yielding_loop(state, depth, noise, stream, model, policy, here, there):
    return _yielding_return(state, depth, noise, stream, False, True, model, policy, here, there)


@njit(cache=True, _nrt=False)
def _yielding_drawn_loop(state, depth, stream, model, policy, here, there):
    return _yielding_return(state, depth, _NO_NOISE, stream, True, True, model, policy, here, there)


@njit(cache=True, _nrt=False)
def _yielding_drawn_ignoring_loop(state, depth, stream, model, policy, here, there):
    return _yielding_return(state, depth, _NO_NOISE, stream, True, False, model, policy, here, there)
