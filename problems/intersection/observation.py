"""What the ego perceives each step: the contract between the planning model, the belief and the SUMO world."""

from __future__ import annotations

import attrs
import numpy as np


def _float_array(shape_tail: tuple[int, ...]):
    def convert(x) -> np.ndarray:
        a = np.asarray(x, dtype=float)
        return a.reshape((-1, *shape_tail)) if a.size else np.zeros((0, *shape_tail))

    return convert


@attrs.frozen(eq=False)
class EgoState:
    """The ego's exact state along its path: arc length ``s`` (m), speed ``v`` (m/s), last acceleration ``a``
    (m/s^2)."""

    s: float = attrs.field(converter=float)
    v: float = attrs.field(converter=float)
    a: float = attrs.field(converter=float, default=0.0)


@attrs.frozen(eq=False)
class Observation:
    """One measurement of the scene.

    - ``ego``: the ego's exact :class:`EgoState`;
    - ``ids``: tuple of n identifiers of the other cars (stable while a car stays in the scene);
    - ``cars``: array (n, 4) of ``[z_x, z_y, theta, z_v]``: measured centre position (m, junction frame), exact
      heading (rad, clockwise from north), measured speed (m/s).
    - ``time``: seconds since the episode started.
    """

    ego: EgoState
    ids: tuple = attrs.field(converter=tuple, factory=tuple)
    cars: np.ndarray = attrs.field(converter=_float_array((4,)), factory=lambda: np.zeros((0, 4)))
    time: float = attrs.field(converter=float, default=0.0)

    def __attrs_post_init__(self):
        if self.cars.shape != (len(self.ids), 4):
            raise ValueError(f"{len(self.ids)} ids but car measurements of shape {self.cars.shape}; need (n, 4)")
