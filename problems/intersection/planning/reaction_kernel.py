"""The drivers' reaction to the ego (``reaction.py`` defines it) as a compiled kernel, inlined into the model's
transition (``kernels.transition_into``), and its constants: the reaction block of the model vector
(:func:`pack_reaction`, placed by ``kernels.pack_model``).

numba's disk cache keys each kernel on its own file only: after editing this file, delete the ``__pycache__/*.nbi``
and ``*.nbc`` of this package and of ``policies/`` (their kernels inline this one).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .reaction import DriverReaction, lanes_crossed

# --- the reaction block of the model vector (``kernels.pack_model``): offsets from its start ------------------------
R_ON, R_APPLY, R_COST, R_COMFORTABLE = 0, 1, 2, 3  # on: apply or cost; apply: the cars react; cost per m/s^2 s
R_MAX_ACCELERATION, R_DESIRED_SPEED, R_DELTA, R_HEADWAY, R_MIN_GAP, R_DECELERATION, R_MAX_DECELERATION = range(4, 11)
R_STOP_LINE_S, R_NEAR, R_FAR, R_LANE_Y, R_HALF_LENGTH, R_HALF_WIDTH, R_DT = range(11, 18)
N_REACTION = 18


def pack_reaction(problem) -> np.ndarray:
    """The reaction block of a ``TJunction``'s model vector (layout above); all zeros when the cars neither react
    nor cost anything (the default model)."""
    block = np.zeros(N_REACTION)
    reaction, reward = problem.reaction, problem.reward_model
    if reaction is None and reward.imposed_braking == 0.0:
        return block
    reaction_used = reaction or DriverReaction()  # the cost alone: the IDM tells what braking a car would need
    g = problem.geometry
    near, far = lanes_crossed(problem)
    block[[R_ON, R_APPLY, R_COST, R_COMFORTABLE]] = 1.0, reaction is not None, reward.imposed_braking, \
        reward.comfortable_braking
    block[R_MAX_ACCELERATION:R_MAX_DECELERATION + 1] = (
        reaction_used.max_acceleration, reaction_used.desired_speed, reaction_used.delta, reaction_used.headway,
        reaction_used.min_gap, reaction_used.deceleration, reaction_used.max_deceleration)
    block[R_STOP_LINE_S:R_DT + 1] = (problem.stop_line_s, near, far, g.westbound_y, g.car_length / 2,
                                     g.car_width / 2, problem.dt)
    return block


@njit(cache=True, inline="always")
def react(state, nxt, base, s, v, ex, ey, e_sin, e_cos, model, r):
    """The reaction of the car at ``base`` to the ego (``reaction.py``): the car's state at the start of the step
    is in ``state``, its CV / CA step in ``nxt`` (overwritten along the lane when it reacts); (s, v) the ego's arc
    length and speed and (ex, ey, e_sin, e_cos) its centre and heading at the end of the step; ``r`` the offset of
    the reaction block in ``model``. Returns the reward of the braking imposed on the car (<= 0), 0 with the block
    off."""
    if model[r + R_ON] == 0.0:
        return 0.0
    x, vx, y = state[base], state[base + 1], state[base + 3]
    d = 1.0 if y < 0.0 else -1.0  # the near lane (y < 0) runs east, the far lane west
    ahead = d * (ex - x)
    if ahead <= 0.0:
        return 0.0
    hl, hw = model[r + R_HALF_LENGTH], model[r + R_HALF_WIDTH]
    reach_x = hl * abs(e_sin) + hw * abs(e_cos)  # the ego footprint's half extents along x and y
    reach_y = hl * abs(e_cos) + hw * abs(e_sin)
    lane_y = -d * model[r + R_LANE_Y]
    if abs(ey - lane_y) >= reach_y + hw:  # not in the lane: in the car's conflict zone?
        crossed = model[r + R_NEAR] if d > 0.0 else model[r + R_FAR]
        if crossed == 0.0 or s <= model[r + R_STOP_LINE_S] or ey - reach_y >= lane_y + hw:
            return 0.0
    gap = max(ahead - reach_x - hl, 0.01)
    speed = max(d * vx, 0.0)
    leader = max(d * v * e_sin, 0.0)
    a_max, v0 = model[r + R_MAX_ACCELERATION], model[r + R_DESIRED_SPEED]
    free = 1.0 - (speed / v0) ** model[r + R_DELTA] if speed < v0 else 0.0
    desired = model[r + R_MIN_GAP] + max(
        speed * model[r + R_HEADWAY] + speed * (speed - leader) / (2.0 * math.sqrt(a_max * model[r + R_DECELERATION])),
        0.0)
    a = max(a_max * (free - (desired / gap) ** 2), -model[r + R_MAX_DECELERATION])
    dt = model[r + R_DT]
    if model[r + R_APPLY] != 0.0 and a < d * (nxt[base + 1] - vx) / dt:
        v_next = speed + a * dt
        if v_next < 0.0:
            travel, v_next = speed * speed / (2.0 * -a), 0.0
        else:
            travel = speed * dt + a * dt * dt / 2.0
        nxt[base], nxt[base + 1], nxt[base + 2] = x + d * travel, d * v_next, d * a
    braking = min(-a, speed / dt)  # a car cannot shed more speed than it has: a stopped car brakes no more
    if braking <= 0.0:
        return 0.0
    return -model[r + R_COST] * max(braking - model[r + R_COMFORTABLE], 0.0) * dt
