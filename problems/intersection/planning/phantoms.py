"""Phantom cars: what the belief holds where the buildings hide the main road (after Bouton, Nakhaei, Fujimura and
Kochenderfer, ICRA 2018, who place them at the edge of the visible region).

For each lane of the main road, the ego (its sensor at its front bumper) sees the approaching traffic up to some
distance from the junction; beyond it, within the sensor range, a car would be hidden (``visibility.py``). A
phantom is a car just there: on the lane's centre line at the nearest hidden position, heading for the junction at
``phantom_speed`` (the speed limit by default). So the belief never holds the road free where the ego cannot see
it: any hidden car is at least as far away as the phantom. A phantom lives for one decision: the updater places
them anew after every observation, so one disappears once the ego sees its lane empty to the sensor range, and
moves out as the ego creeps forward and sees further.

Phantoms are ordinary IMM tracks to the planner (it samples them, predicts them and may collide with them); their
ids, ``("phantom", lane)``, let the policies that see only the visible cars (TTC, the stop-line rule) leave them
out (:func:`is_phantom`).
"""

from __future__ import annotations

import math

import numpy as np

from ..visibility import SIGHT_BUILDINGS, car_in_sight

PHANTOM = "phantom"
LANES = ("eastbound", "westbound")
STEP = 1.0  # m: the scan along a lane, then bisection
RESOLUTION = 0.01  # m: how far before the phantom a hidden stretch may begin


def is_phantom(car_id) -> bool:
    """Whether a track id is a phantom's."""
    return isinstance(car_id, tuple) and len(car_id) == 2 and car_id[0] == PHANTOM


def lane_geometry(problem, lane: str) -> tuple[float, float]:
    """(y of the lane's centre line, direction of travel along x: +1 east, -1 west)."""
    g = problem.geometry
    return (g.eastbound_y, 1.0) if lane == "eastbound" else (g.westbound_y, -1.0)


def hidden_edge(problem, s: float, lane: str) -> float | None:
    """The nearest distance d (m, along x from the junction centre, upstream) at which a car on ``lane``, centred on
    its centre line, is hidden from the ego (front bumper at arc length ``s``) and within the sensor range; None if
    it sees the whole lane to the range. Visibility along a lane past convex corner buildings changes once (seen
    near, hidden beyond): a scan by ``STEP`` then bisection to ``RESOLUTION``."""
    sight = problem.sight
    if not sight[SIGHT_BUILDINGS]:
        return None
    sx, sy, _ = problem.path.pose(s)
    sx, sy = float(sx), float(sy)
    y, direction = lane_geometry(problem, lane)
    half_length, half_width = float(sight[1]), float(sight[2])
    sin_t = direction  # heading +-pi/2: (sin, cos) = (+-1, 0)

    def hidden(d: float) -> bool:
        return not car_in_sight(sx, sy, -direction * d, y, sin_t, 0.0, half_length, half_width, sight, SIGHT_BUILDINGS)

    far = math.sqrt(max(float(sight[0]) - y * y, 0.0))
    near = 0.0
    d = 0.0
    while d < far:
        d = min(d + STEP, far)
        if hidden(d):
            low, high = near, d
            while high - low > RESOLUTION:
                mid = (low + high) / 2
                low, high = (low, mid) if hidden(mid) else (mid, high)
            return high
        near = d
    return None


def phantom_measurements(problem, s: float) -> tuple[tuple, np.ndarray, np.ndarray]:
    """The phantoms for the ego at arc length ``s``: their ids (m,), and as measurements for
    ``TJunctionUpdater.new_tracks``, [x, y, vx, vy] (m, 4) and covariances (m, 4, 4): the position along the lane
    with ``phantom_position_std``, across it and the speed with the sensor's noise."""
    ids, rows = [], []
    for lane in LANES:
        d = hidden_edge(problem, s, lane)
        if d is not None:
            y, direction = lane_geometry(problem, lane)
            ids.append((PHANTOM, lane))
            rows.append([-direction * d, y, direction * problem.phantom_speed, 0.0])
    sensor = problem.sensor
    variances = [problem.phantom_position_std**2, sensor.sigma_position**2, sensor.sigma_speed**2,
                 sensor.sigma_speed**2]
    z = np.array(rows, dtype=float).reshape(-1, 4)
    return tuple(ids), z, np.broadcast_to(np.diag(variances), (len(ids), 4, 4)).copy()
