"""Drivers who react to the ego, an option of the planning model (``TJunction(reaction=DriverReaction())``), and the
braking the ego imposes on them (``Reward.imposed_braking``).

In the default model the other cars ignore the ego (their CV / CA motion). SUMO's drivers do not: they brake for
an ego that already blocks the junction or drives ahead of them on their lane (README, Drivers' courtesy). With a
:class:`DriverReaction`, a car whose way the ego blocks drives the IDM with the ego as its leader. The ego is in a
car's way when the ego lies ahead of the car along its lane (the car's centre behind the ego's) and either

- the ego's footprint reaches into the car's lane (across the lane, closer than half a car width plus the ego's
  own half extent to the lane's centre line), or
- the ego has crossed the stop line, its path crosses or joins the car's lane (the right turn's does not cross the
  far lane), and it has not cleared that lane yet (the ego's rear is still short of the lane's far edge): the
  car's conflict zone.

The car's IDM: a = a_max (1 - (v / v0)^delta - (s* / gap)^2), s* = s0 + max(0, v T + v (v - v_ego) / (2 sqrt(a_max
b))), with v the car's speed along its lane, v_ego the ego's velocity along the lane (>= 0), gap from the car's
front bumper to the near edge of the ego's footprint along the lane (at least 1 cm), and a free-road term of 0 for a
car at or above v0 (it keeps its own speed: SUMO's speed factors let cars drive faster than the limit, and braking
back to v0 is no reaction to the ego); a is at least -``max_deceleration``. The car takes this acceleration for the
step instead of its CV / CA motion along the lane when it is the lower of the two (across the lane, and its mode,
it moves as before), its speed not below 0. The ego's position is that at the end of the step (the drivers see
where the ego is going), the car's at its start.

The braking a car needs because of the ego is -a when a < 0, at most its speed over dt (a car in the ego's way,
whether or not it reacts; a stopped car brakes no more): ``Reward.imposed_braking`` costs each m/s^2 of it beyond
``Reward.comfortable_braking``, per car and second.

The compiled form, and its block of the model vector, is ``reaction_kernel.py``; the plain one is ``reference.py``'s
(the tests check both agree).
"""

from __future__ import annotations

import attrs
import numpy as np

_positive = attrs.validators.gt(0)

@attrs.frozen
class DriverReaction:
    """The IDM the other cars drive towards an ego in their way (module docstring); SUMO's calm drivers' values
    (``sumo/traffic.py``, ``DriverParameters``). Units m, s, m/s, m/s^2."""

    max_acceleration: float = attrs.field(default=2.0, validator=_positive)  # IDM a_max
    desired_speed: float = attrs.field(default=13.88, validator=_positive)  # IDM v0
    delta: float = attrs.field(default=4.0, validator=_positive)  # IDM exponent
    headway: float = attrs.field(default=1.0, validator=attrs.validators.ge(0))  # IDM T
    min_gap: float = attrs.field(default=2.0, validator=attrs.validators.ge(0))  # IDM s0
    deceleration: float = attrs.field(default=3.0, validator=_positive)  # IDM b, comfortable
    max_deceleration: float = attrs.field(default=4.5, validator=_positive)  # the hardest a driver brakes


def reaction_or_none(value) -> DriverReaction | None:
    """``TJunction.reaction``'s converter: None or False (cars ignore the ego), True (the defaults), a mapping of
    :class:`DriverReaction`'s fields, or a DriverReaction."""
    if value is None or value is False:
        return None
    if value is True:
        return DriverReaction()
    if isinstance(value, dict):
        return DriverReaction(**value)
    if not isinstance(value, DriverReaction):
        raise ValueError(f"reaction must be None, True, a DriverReaction or a mapping of its fields, got {value!r}")
    return value


def lanes_crossed(problem) -> tuple[bool, bool]:
    """Whether the ego's path comes within a car width plus the collision margin of the (near, far) lane's centre
    line (left turn: both; right turn: the near lane only)."""
    g = problem.geometry
    _, y, _ = problem.path.pose(np.linspace(0.0, problem.path.length, 2001))
    reach = g.car_width + problem.collision_margin
    return bool(np.min(np.abs(y - g.eastbound_y)) < reach), bool(np.min(np.abs(y - g.westbound_y)) < reach)
