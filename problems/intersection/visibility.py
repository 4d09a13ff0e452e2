"""What the ego can see past the buildings: one definition for the SUMO world, the belief and the planning model.

The sensor sits at the ego's front bumper (the centre of its front edge, where the path is). A car is visible
when the sight line from the sensor to at least one corner of its footprint crosses no building; the sensor
range (the car's centre within ``sensor_range`` of the junction centre) is checked by the callers, as before
buildings existed. A sight line that only grazes a building's corner or edge is clear.

Buildings come as one float vector read from ``offset`` (``TJunctionGeometry.packed_buildings``): their number,
then per building 4 corners (x, y) counter-clockwise. The functions are plain scalar Python, compiled by numba when
it is installed: the planner's kernels (``planning/kernels.py``) call the very same code as the SUMO world and the
belief (which run without numba too). numba's cache keys a kernel on its own file: after editing this one, delete
the ``__pycache__/*.nbi`` and ``*.nbc`` of ``planning/`` and ``policies/``.
"""

from __future__ import annotations

import math

import numpy as np

GRAZE = 1e-9
"""A sight line inside a building for less than this fraction of its length grazes it and stays clear."""


def segment_blocked(ax: float, ay: float, bx: float, by: float, buildings: np.ndarray, offset: int) -> bool:
    """Whether the segment from (ax, ay) to (bx, by) (m) passes through any building (convex, corners
    counter-clockwise): Cyrus-Beck clipping of the segment against each building's edges."""
    dx, dy = bx - ax, by - ay
    for k in range(int(buildings[offset])):
        base = offset + 1 + 8 * k
        t_in, t_out = 0.0, 1.0
        for e in range(4):
            px, py = buildings[base + 2 * e], buildings[base + 2 * e + 1]
            nxt = base + 2 * ((e + 1) % 4)
            nx, ny = buildings[nxt + 1] - py, -(buildings[nxt] - px)  # the edge's outward normal
            inside = nx * (ax - px) + ny * (ay - py)  # > 0: the start lies outside this edge
            rate = nx * dx + ny * dy
            if rate == 0.0:
                if inside >= 0.0:
                    t_in, t_out = 1.0, 0.0  # parallel to the edge, outside or along it: misses this building
                    break
                continue
            t = -inside / rate
            if rate < 0.0:
                t_in = max(t_in, t)
            else:
                t_out = min(t_out, t)
            if t_in >= t_out:
                break
        if t_out - t_in > GRAZE:
            return True
    return False


def car_in_sight(sx: float, sy: float, x: float, y: float, sin_t: float, cos_t: float, half_length: float,
                 half_width: float, buildings: np.ndarray, offset: int) -> bool:
    """Whether the sensor at (sx, sy) sees a car centred at (x, y) with heading (sin_t, cos_t) (radians clockwise
    from north) and half extents ``half_length`` x ``half_width`` (m): a clear sight line to one of its
    corners. Always True without buildings."""
    if buildings[offset] == 0.0:
        return True
    for along in (half_length, -half_length):
        for across in (half_width, -half_width):
            cx = x + along * sin_t - across * cos_t
            cy = y + along * cos_t + across * sin_t
            if not segment_blocked(sx, sy, cx, cy, buildings, offset):
                return True
    return False


MAX_BUILDINGS = 4
SIGHT_BUILDINGS = 3
SIGHT_SIZE = SIGHT_BUILDINGS + 1 + 8 * MAX_BUILDINGS
"""The planning model's sight block (:func:`sight_block`): the sensor range squared (m^2), a car's half length and
half width (m), then from ``SIGHT_BUILDINGS`` on the buildings as above, room for ``MAX_BUILDINGS``."""


def sight_block(buildings: np.ndarray, sensor_range: float, half_length: float, half_width: float) -> np.ndarray:
    """The sight block (``SIGHT_SIZE`` floats) that :func:`car_seen` reads: ``buildings`` as packed by
    ``TJunctionGeometry.packed_buildings``."""
    if buildings[0] > MAX_BUILDINGS:
        raise ValueError(f"{int(buildings[0])} buildings, but the planning model holds at most {MAX_BUILDINGS}")
    block = np.zeros(SIGHT_SIZE)
    block[:3] = sensor_range * sensor_range, half_length, half_width
    block[SIGHT_BUILDINGS:SIGHT_BUILDINGS + buildings.size] = buildings
    return block


def car_seen(sx: float, sy: float, x: float, vx: float, y: float, vy: float, sight: np.ndarray, offset: int) -> bool:
    """Whether the sensor at (sx, sy) sees a car of the planning model, given by its centre (x, y) and velocity
    (vx, vy) (heading atan2(vx, vy), north at rest): centre within the sensor range of the junction centre and in
    sight past the buildings; ``sight[offset:]`` holds a :func:`sight_block`."""
    if x * x + y * y > sight[offset]:
        return False
    if sight[offset + SIGHT_BUILDINGS] == 0.0:
        return True
    speed = math.sqrt(vx * vx + vy * vy)
    sin_t, cos_t = (vx / speed, vy / speed) if speed > 0.0 else (0.0, 1.0)
    return car_in_sight(sx, sy, x, y, sin_t, cos_t, sight[offset + 1], sight[offset + 2], sight,
                        offset + SIGHT_BUILDINGS)


def cars_in_sight(sensor: tuple[float, float], cars: np.ndarray, half_length: float, half_width: float,
                  buildings: np.ndarray) -> np.ndarray:
    """:func:`car_in_sight` of each row [x, y, theta, ...] of ``cars`` (n, >= 3), as a bool array (n,)."""
    sx, sy = float(sensor[0]), float(sensor[1])
    return np.array([car_in_sight(sx, sy, float(c[0]), float(c[1]), math.sin(c[2]), math.cos(c[2]), half_length,
                                  half_width, buildings, 0) for c in cars], dtype=bool).reshape(-1)


try:  # compiled in place (same names), so that numba-compiled callers inline these and Python callers run fast
    from numba import njit
except ImportError:  # pragma: no cover - numba is optional
    pass
else:
    segment_blocked = njit(cache=True)(segment_blocked)
    car_in_sight = njit(cache=True)(car_in_sight)
    car_seen = njit(cache=True, inline="always")(car_seen)
