"""SUMO's cars as the T-junction's observation reads them: every car's row from one subscription dictionary a step,
its centre from SUMO's front-bumper position, and whether the ego's footprint touches another car's."""

from __future__ import annotations

import math

import numpy as np

from ..geometry import rectangles_overlap

# TraCI's variable codes (libsumo.constants) of what the observation reads of every car
VAR_SPEED, VAR_POSITION, VAR_ANGLE, VAR_ACCELERATION = 0x40, 0x42, 0x43, 0x72
_SUBSCRIBED = (VAR_POSITION, VAR_ANGLE, VAR_SPEED, VAR_ACCELERATION)


def centre_states(raw: np.ndarray, length: float) -> np.ndarray:
    """SUMO's rows [x_front, y_front, angle_deg, v, a] (n, 5) -> rows [x, y, theta, v, a] (n, 5).

    (x, y) is the car's centre, half of ``length`` (m) behind the front bumper along the heading; theta in [-pi, pi).
    """
    states = raw.copy()
    theta = states[:, 2] = np.remainder(np.radians(raw[:, 2]) + math.pi, 2 * math.pi) - math.pi
    states[:, 0] -= length / 2 * np.sin(theta)
    states[:, 1] -= length / 2 * np.cos(theta)
    return states


def touches(ego: np.ndarray, cars: np.ndarray, length: float, width: float) -> bool:
    """Whether the ego's footprint (row [x, y, theta, ...]) overlaps any car's (rows of ``cars``)."""
    near = cars[np.hypot(cars[:, 0] - ego[0], cars[:, 1] - ego[1]) < math.hypot(length, width)]
    if not len(near):
        return False
    return any(rectangles_overlap(ego[:2], ego[2], c[:2], c[2], length / 2, width / 2) for c in near)


def sumo_rows(vehicle, ids: list[str]) -> np.ndarray:
    """SUMO's rows [x_front, y_front, angle_deg, v, a] (n, 5) of the cars ``ids``, from their subscriptions (the
    values after the last step, the getters' own), subscribing a car seen for the first time (its values come at
    once). One dictionary for all cars costs ~3x less than four getter calls a car; ``load`` drops every
    subscription, and a car that leaves drops its own."""
    results = vehicle.getAllSubscriptionResults()
    rows = []
    for car in ids:
        values = results.get(car)
        if values is None:
            vehicle.subscribe(car, _SUBSCRIBED)
            values = vehicle.getSubscriptionResults(car)
        (x, y), angle = values[VAR_POSITION], values[VAR_ANGLE]
        rows.append((x, y, angle, values[VAR_SPEED], values[VAR_ACCELERATION]))
    return np.array(rows, dtype=float).reshape(-1, 5)
