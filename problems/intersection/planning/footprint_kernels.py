"""Compiled (numba) footprint tests of the T-junction's model: two cars' rectangles overlap (the separating axis
test of ``geometry.rectangles_overlap``, the plain one ``reference.py`` uses), and whether a model car hits the ego.

Headings are clockwise from north, so a footprint with heading theta has its long axis along (sin, cos). These are
inlined into ``kernels.py``: after editing this file, delete the ``__pycache__/*.nbi`` and ``*.nbc`` of
``planning/`` and ``policies/`` (numba's disk cache keys each kernel on its own file only).
"""

from __future__ import annotations

import math

from numba import njit

STOPPED_SPEED = 0.1  # m/s: below it a car's footprint lies along its lane (:func:`hits_ego`)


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


@njit(cache=True, inline="always")
def hits_ego(x, vx, y, vy, ex, ey, e_sin, e_cos, half_length, half_width):
    """Whether a car at (x, y) with velocity (vx, vy) overlaps the ego's footprint centred at (ex, ey)."""
    dx, dy = x - ex, y - ey
    if dx * dx + dy * dy > 4.0 * (half_length * half_length + half_width * half_width):
        return False  # farther apart than the circumscribed diameter: no heading needed
    speed = math.sqrt(vx * vx + vy * vy)
    # a (nearly) stopped car lies along its lane: its velocity's direction is noise, and turned it would reach
    # across the junction
    c_sin, c_cos = (vx / speed, vy / speed) if speed > STOPPED_SPEED else (1.0, 0.0)  # heading atan2(vx, vy)
    return footprints_overlap(ex, ey, e_sin, e_cos, x, y, c_sin, c_cos, half_length, half_width)
