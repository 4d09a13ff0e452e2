"""The *model* vector: the T-junction model's constants as ONE float vector, which every compiled kernel of the
model and of its rollout policies takes (``kernels.py``, ``search_kernels.py``, ``policies/kernels.py``; a call's
overhead grows with its number of array arguments). Built by :func:`pack_model`; its layout:

- ``[0, N_PARAMS)``: the scalars indexed below (``DT``, ``MAX_SPEED``, ..., ``CV_SHAPED``);
- ``[THRESHOLDS, +2)``: per current mode, the normal draw below which the next mode is CV;
- ``[CV_PROBABILITY, +2)``: per current mode, the probability that the next is CV (Phi of the threshold);
- ``[DYNAMICS, +144)``: (2, 2, 6, 6): per mode (CV, CA) the transition matrix F and the noise factor S (S S^T = Q),
  both block-diagonal per axis (checked): the transition sums the 36 terms of the two 3 x 3 blocks (12 for
  a CV-shaped mode, ``CV_SHAPED``);
- ``[NOISE_COLUMNS, +12)``: (2, 6): per mode, 1 where a column of S is not zero (its normal is drawn), else 0;
- ``[SIGHT, +SIGHT_SIZE)``: what the ego sees past the buildings (``visibility.sight_block``);
- ``[REACTION, +N_REACTION)``: the drivers' reaction to the ego and its braking cost (``reaction_kernel.py``);
- ``[PATH, end)``: (k, 6): the ego path's vertices, rows [s, x, y, heading of the segment starting there, its sin,
  its cos] (sin and cos by ``math``, as numba computes them: a lookup saves ~45 ns per step of a rollout).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtr

from ..reward import ACCELERATIONS
from ..visibility import SIGHT_SIZE
from .reaction_kernel import N_REACTION, pack_reaction

DT, MAX_SPEED, CAR_HALF_LENGTH, HIT_HALF_LENGTH, HIT_HALF_WIDTH = 0, 1, 2, 3, 4
SIGMA_POSITION, SIGMA_SPEED, SENSOR_RANGE, COLLISION_REWARD, GOAL_REWARD, PATH_LENGTH, DISCOUNT = 5, 6, 7, 8, 9, 10, 11
ACTION_COSTS = 12  # four entries, in the order of ACCELERATIONS
ACCELERATION_VALUES = 16  # four entries: ACCELERATIONS
CV_SHAPED = 20  # 1 when mode 0's blocks have CV's zeros (:func:`cv_shaped`): the car step skips those terms
N_PARAMS = 21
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
    p[CV_SHAPED] = float(cv_shaped(F[0], S[0]))
    dynamics = np.stack([F, S], axis=1)
    headings = np.append(path.headings, path.headings[-1])
    table = np.column_stack([path.s, path.points, headings, [math.sin(h) for h in headings],
                             [math.cos(h) for h in headings]])
    used = np.any(S != 0.0, axis=1).astype(float)  # (2, 6): the columns of each mode's S that are not zero
    return np.concatenate([p, thresholds, ndtr(thresholds), dynamics.reshape(-1), used.reshape(-1), problem.sight,
                           pack_reaction(problem), table.reshape(-1)])


def cv_shaped(F: np.ndarray, S: np.ndarray) -> bool:
    """Whether the 6 x 6 transition ``F`` and noise factor ``S`` of a mode have, in each axis's 3 x 3 block, the zeros
    of constant velocity with the acceleration held at zero: F's third row and F[0, 2], F[1, 0], F[1, 2]; S's third
    row and first column (``dynamics.square_root`` puts the zero eigenvalue's column first)."""
    zeros_F = np.zeros((3, 3), dtype=bool)
    zeros_F[2, :] = zeros_F[0, 2] = zeros_F[1, 0] = zeros_F[1, 2] = True
    zeros_S = np.zeros((3, 3), dtype=bool)
    zeros_S[2, :] = zeros_S[:, 0] = True
    return all(not np.any(F[a:a + 3, a:a + 3][zeros_F]) and not np.any(S[a:a + 3, a:a + 3][zeros_S]) for a in (0, 3))
