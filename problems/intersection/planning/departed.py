"""Departed cars: cars that have passed the junction away from the ego's way, which the compiled search can leave out
of its states (``TJunction.drop_departed_cars``, off by default).

The ego's path runs one way along x once it turns: east on the right turn, west on the left. A car has departed
when it drives the other way (at least :data:`MIN_SPEED` m/s along x) in its lane (westbound, the far lane, on the
right turn; eastbound, the near lane, on the left turn) and its centre lies beyond every centre the ego's footprint
takes along its path by more than :data:`reach`, each with three standard deviations of its belief to spare (its
x, its speed along x and its y, on the lane's side of the road's centre line). In such a
state the car changes nothing of a step but its own motion:

- it cannot touch the ego: the centres are farther apart than the two footprints' circumscribed diameter
  (``footprint_kernels.hits_ego``'s first test);
- the TTC rules (``policies/kernels.py``) count only cars closing on the ego along x, and the car drives away
  while the ego's velocity along x points the other way;
- the yielding rule's obstacle test looks for cars within its clearance (2 m by default) of the path ahead,
  and the reach exceeds half a car plus 4 m;
- a reacting driver reacts only to an ego ahead of it (``reaction_kernel.react``), and the ego is behind it.

tests/test_tjunction_departed.py checks these step by step on random states (the same ego, reward, status, other
cars and rule actions without the departed cars). What is assumed is that a departed car stays departed: SUMO's
cars keep their lanes and do not reverse, so it drives on away (the planning model's linear motion would let a
braking one reverse over many steps; the departed cars of dense SUMO traffic drive at ~11-13 m/s in the CV mode).
The option is off by default: the paper's planner decided differently with it in dense traffic, for reasons not
established (README, Speed), and the measured results stay those of the model they were measured with.
"""

from __future__ import annotations

import math

import numpy as np

MIN_SPEED = 2.0
"""m/s: a departed car drives away from the junction at least this fast (a slower one is kept)."""

BUFFER = 1.0
"""m, beyond the footprints' reach: for the distance a car covers in the step it is checked in, and rounding."""


def departure_line(problem) -> tuple[float, float]:
    """(direction, x_line) for a ``TJunction``: ``direction`` -1 when departed cars drive west (the right turn: the
    ego ends heading east), +1 when they drive east (the left turn), 0 when the ego's path runs both ways along x
    (then no car is ever departed); ``x_line`` the x beyond which a car's centre is out of reach."""
    path, g = problem.path, problem.geometry
    x, _, theta = path.pose(np.linspace(0.0, path.length, 2001))
    sin_theta = np.sin(theta)
    centres = x - g.car_length / 2 * sin_theta  # the ego's centre, half a car behind its front (kernels)
    if np.all(sin_theta >= -1e-12):
        direction, edge = -1.0, float(centres.min())
    elif np.all(sin_theta <= 1e-12):
        direction, edge = 1.0, float(centres.max())
    else:
        return 0.0, math.nan
    return direction, edge + direction * reach(problem)


def reach(problem) -> float:
    """m: the distance between centres within which a car can touch the ego (the circumscribed diameter of the
    footprints inflated by the collision margin), plus :data:`BUFFER`."""
    g = problem.geometry
    inflate = problem.collision_margin / 2
    half_length, half_width = g.car_length / 2 + inflate, g.car_width / 2 + inflate
    return 2.0 * math.hypot(half_length, half_width) + BUFFER


def departed_cars(problem, mean: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """Which cars have departed (module docstring), (n,) bool, from their belief's mean (n, 6) [x, vx, ax, y, vy,
    ay] and covariance (n, 6, 6) (``IMMState.combined``)."""
    direction, x_line = problem.departure
    if direction == 0.0 or mean.shape[0] == 0:
        return np.zeros(mean.shape[0], dtype=bool)
    x, vx, y = mean[:, 0], mean[:, 1], mean[:, 3]
    x_std, vx_std, y_std = (np.sqrt(np.maximum(covariance[:, k, k], 0.0)) for k in (0, 1, 3))
    in_lane = -direction * y > 3.0 * y_std  # westbound cars drive on y > 0 (``geometry``)
    away = direction * vx >= MIN_SPEED + 3.0 * vx_std
    beyond = direction * (x - x_line) > 3.0 * x_std
    return in_lane & away & beyond
