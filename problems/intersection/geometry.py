"""The T-junction's geometry: the one source of truth for the planning model and the SUMO network.

Frame: metres, junction centre at the origin, x east, y north. Headings follow SUMO and the paper:
radians clockwise from north, so a car with heading theta moves by (sin theta, cos theta) per metre.

The main road runs along x with one lane each way: the near (south) lane carries eastbound traffic at
y = -lane_width/2, the far (north) lane westbound traffic at y = +lane_width/2 (right-hand traffic). The minor
road comes from the south along x = +lane_width/2 (northbound). The ego starts with its front bumper on the stop
line y = -junction_half and follows a left or right turn path made of a straight approach, a circular arc and
a straight exit.

A car's footprint is a rectangle (length x width) centred on the car, its long side along the heading:
:func:`footprint` gives its corners (for drawing), :func:`rectangles_overlap` decides whether two overlap, for the
planning model's reference step and the SUMO world's contact test alike (the compiled kernels are its twin).

Buildings (:meth:`TJunctionGeometry.buildings`) stand at the junction's two southern corners, beside the minor
road and the near lane, and hide the main road from a driver waiting on the minor road; ``visibility.py`` decides
what the ego sees past them. Their layouts are named by :data:`OCCLUSION_LAYOUTS`.
"""

from __future__ import annotations

import math
from functools import cached_property

import attrs
import numpy as np


@attrs.frozen(eq=False)
class Path:
    """A polyline parametrised by arc length ``s`` (m). ``points`` has shape (n, 2), ``s`` shape (n,)."""

    points: np.ndarray

    @cached_property
    def s(self) -> np.ndarray:
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(seg)])

    @cached_property
    def headings(self) -> np.ndarray:
        """Heading of each segment (n-1,), radians clockwise from north."""
        d = np.diff(self.points, axis=0)
        return np.arctan2(d[:, 0], d[:, 1])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def pose(self, s):
        """Position and heading at arc length ``s`` (scalar or array): returns (x, y, theta)."""
        # a scalar is clipped in Python: np.clip's dispatch costs more than the interpolation (a policy asks each step)
        if np.ndim(s) == 0:
            s = min(max(float(s), 0.0), self.length)
        else:
            s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        x = np.interp(s, self.s, self.points[:, 0])
        y = np.interp(s, self.s, self.points[:, 1])
        i = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.headings) - 1)
        return x, y, self.headings[i]


def _arc(center, radius, start_angle, end_angle, n):
    """Points on a circle, angles in the usual math convention (counter-clockwise from east)."""
    a = np.linspace(start_angle, end_angle, n)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])


OCCLUSION_LAYOUTS: dict[str, float | None] = {"none": None, "corners": 2.0, "tight": 1.0}
"""The named building layouts: the setback (m) of both corner buildings from the road's edges (the minor road's
and the near lane's), None for no buildings (the open junction). From the stop line the ego sees 18.0 m up the near lane
and 30.8 m up the far one past ``corners`` (7.6 and 14.6 m past ``tight``), both to the sensor range from 1.0 m
past the line (2.2 m)."""

BUILDING_DEPTH = 60.0
"""How far (m) each corner building extends away from the roads: beyond any sight line the sensor range allows."""


def occlusion_layout(value: str) -> str:
    """``value`` if it names a layout of :data:`OCCLUSION_LAYOUTS`, else a ValueError naming them."""
    if value not in OCCLUSION_LAYOUTS:
        raise ValueError(f"occlusion must be one of {', '.join(OCCLUSION_LAYOUTS)} (the building layouts), "
                         f"got {value!r}")
    return value


@attrs.frozen
class TJunctionGeometry:
    """Dimensions of the junction (m). Change a value here and the SUMO network and the planner follow."""

    lane_width: float = attrs.field(default=3.2, validator=attrs.validators.gt(0))
    junction_half: float = attrs.field(default=6.4)  # half side of the square junction box
    main_half_length: float = attrs.field(default=200.0)  # main road spans x in [-L, L]
    minor_length: float = attrs.field(default=60.0)  # minor road spans y in [-junction_half - minor_length, ...]
    ego_approach: float = attrs.field(default=10.0)  # straight path before the stop line kept in the ego path
    ego_exit: float = attrs.field(default=20.0)  # straight path after the junction; its end means "crossed"
    car_length: float = attrs.field(default=5.0)
    car_width: float = attrs.field(default=1.8)
    arc_points: int = attrs.field(default=32)

    def __attrs_post_init__(self):
        if self.junction_half <= self.lane_width:
            raise ValueError("junction_half must exceed lane_width so that the turns fit")

    # --- lanes of the main road -------------------------------------------------------------------------
    @property
    def eastbound_y(self) -> float:
        """y of the near (south) lane's centre line, traffic heading east (theta = pi/2)."""
        return -self.lane_width / 2

    @property
    def westbound_y(self) -> float:
        """y of the far (north) lane's centre line, traffic heading west (theta = -pi/2)."""
        return self.lane_width / 2

    @property
    def ego_x(self) -> float:
        """x of the minor road's northbound lane, where the ego waits."""
        return self.lane_width / 2

    # --- ego paths ------------------------------------------------------------------------------------------
    def ego_path(self, turn: str) -> Path:
        """The ego's path for ``turn`` in {"left", "right"}: approach, arc, exit; ``s`` = 0 at its start."""
        j, x0 = self.junction_half, self.ego_x
        approach = np.array([[x0, -j - self.ego_approach], [x0, -j]])
        if turn == "right":
            r = j - x0  # centre (j, -j): from (x0, -j) heading north to (j, -lane/2) heading east
            arc = _arc((j, -j), r, math.pi, math.pi / 2, self.arc_points)
            exit_ = np.array([[j + self.ego_exit, self.eastbound_y]])
        elif turn == "left":
            r = j + x0  # centre (-j, -j): from (x0, -j) heading north to (-j, lane/2) heading west
            arc = _arc((-j, -j), r, 0.0, math.pi / 2, self.arc_points)
            exit_ = np.array([[-j - self.ego_exit, self.westbound_y]])
        else:
            raise ValueError(f"turn must be 'left' or 'right', got {turn!r}")
        return Path(np.vstack([approach, arc[1:], exit_]))

    def stop_line_s(self) -> float:
        """Arc length of the stop line on either ego path (the ego starts there, front bumper on the line)."""
        return self.ego_approach

    # --- buildings ------------------------------------------------------------------------------------------
    def buildings(self, layout: str) -> tuple[np.ndarray, ...]:
        """The buildings of ``layout`` (a name of :data:`OCCLUSION_LAYOUTS`): rectangles as (4, 2) corner arrays,
        counter-clockwise; west of the minor road (south-west corner) and east of it (south-east corner)."""
        setback = OCCLUSION_LAYOUTS[occlusion_layout(layout)]
        if setback is None:
            return ()
        top = -self.lane_width - setback  # the buildings' north faces, south of the near lane
        west, east = -setback, self.lane_width + setback  # their faces beside the minor road (x in [0, lane])
        d = BUILDING_DEPTH
        return (_rectangle(west - d, top - d, west, top), _rectangle(east, top - d, east + d, top))

    def packed_buildings(self, layout: str) -> np.ndarray:
        """``buildings(layout)`` as one float vector: their number, then 8 coordinates (x0, y0, ..., x3, y3) each:
        the layout ``visibility.py`` reads."""
        polygons = self.buildings(layout)
        return np.concatenate([[float(len(polygons))], *(p.reshape(-1) for p in polygons)])


def _rectangle(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """The axis-aligned rectangle [x0, x1] x [y0, y1] as (4, 2) corners, counter-clockwise."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def footprint(x: float, y: float, theta: float, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) of a car centred at (x, y) heading ``theta`` (radians clockwise from north)."""
    forward = np.array([math.sin(theta), math.cos(theta)])
    left = np.array([-forward[1], forward[0]])
    half_l, half_w = length / 2 * forward, width / 2 * left
    centre = np.array([x, y])
    return np.array([centre + half_l + half_w, centre + half_l - half_w, centre - half_l - half_w,
                     centre - half_l + half_w])


def rectangles_overlap(a_centre, a_theta: float, b_centre, b_theta: float, half_length: float,
                       half_width: float) -> bool:
    """Whether two equal rectangles (half extents along and across the heading) overlap: the separating axis
    test on the four edge normals. Headings are clockwise from north, so the long axis is (sin, cos)."""
    axes = [(math.sin(t), math.cos(t)) for t in (a_theta, b_theta)]
    axes += [(c, -s) for s, c in axes]  # the across-heading axes
    d = (b_centre[0] - a_centre[0], b_centre[1] - a_centre[1])

    def radius(theta: float, axis) -> float:
        along = abs(math.sin(theta) * axis[0] + math.cos(theta) * axis[1])
        across = abs(math.cos(theta) * axis[0] - math.sin(theta) * axis[1])
        return half_length * along + half_width * across

    for axis in axes:
        if abs(d[0] * axis[0] + d[1] * axis[1]) > radius(a_theta, axis) + radius(b_theta, axis):
            return False
    return True
