"""The T-junction's generative step written plainly in numpy: the readable definition of the model.

``kernels.py`` computes the same thing as compiled loops for speed; the tests check that both give the same
numbers from the same noise. Randomness enters only through ``noise`` (n, STEP_NOISE) of standard normals, per
car: 6 of process noise, 1 for the mode switch, 3 of sensor noise (z_x, z_y, z_v) (layout in ``state.py``).

One step of ``dt``: (1) the ego moves along its path under the action; (2) each car's mode switches with
probability ``switching[mode]`` and the car moves under its new mode's linear-Gaussian dynamics; (3) the step
collides when the ego's footprint overlaps a car's (oriented rectangles, inflated by ``collision_margin``) and
crosses when the ego reaches the end of its path; (4) reward from ``Reward``; (5) cars within the sensor range
that the ego sees past the buildings (``visibility.py``, from its front bumper) are measured.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import rectangles_overlap
from ..visibility import SIGHT_BUILDINGS, car_seen
from .state import (
    CAR_FIELDS,
    COLLIDED,
    CROSSED,
    EGO_S,
    EGO_V,
    HEADER,
    MODE,
    NOISE_MODE,
    NOISE_SENSOR,
    PHYSICAL,
    RUNNING,
    TIME,
)


def advance_ego(s: float, v: float, a: float, dt: float, max_speed: float) -> tuple[float, float]:
    """Arc length and speed after ``dt`` at acceleration ``a``; the speed is clipped to [0, max_speed].

    Stopping within the step stops the ego where its speed reaches zero; reaching ``max_speed`` within the step
    advances it by the average speed, as SUMO's ballistic update does.
    """
    v_next = v + a * dt
    if v_next < 0.0:
        return s + v * v / (2.0 * -a), 0.0
    if v_next > max_speed:
        return s + dt * (v + max_speed) / 2.0, max_speed
    return s + v * dt + a * dt * dt / 2.0, v_next


def ego_centre(problem, s: float) -> tuple[float, float, float]:
    """The ego's centre (x, y) and heading theta at arc length ``s`` of its front bumper."""
    x, y, theta = problem.path.pose(s)
    half = problem.geometry.car_length / 2.0
    return float(x - half * math.sin(theta)), float(y - half * math.cos(theta)), float(theta)


def car_headings(cars: np.ndarray) -> np.ndarray:
    """Heading of each car (n,) from its velocity: atan2(vx, vy), radians clockwise from north."""
    return np.arctan2(cars[:, 1], cars[:, 4])


def switch_modes(modes: np.ndarray, thresholds: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Next modes (n,): a car in mode m goes to CV when its standard normal is below thresholds[m] =
    Phi^-1(switching[m, CV]) (``MotionModel.switch_thresholds``), else to CA."""
    return np.where(normals < thresholds[modes], 0, 1)


def move_cars(cars: np.ndarray, modes: np.ndarray, F: np.ndarray, S: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Physical states after one step (n, 6): x' = F[m] x + S[m] w with w standard normal (n, 6)."""
    return np.einsum("nij,nj->ni", F[modes], cars) + np.einsum("nij,nj->ni", S[modes], normals)


def measure(cars: np.ndarray, sensor, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Observation rows [z_x, z_y, theta, z_v] of all cars (n, 4) and which are within sensor range (n,)."""
    speed = np.hypot(cars[:, 1], cars[:, 4])
    rows = np.column_stack([
        cars[:, 0] + sensor.sigma_position * normals[:, 0],
        cars[:, 3] + sensor.sigma_position * normals[:, 1],
        car_headings(cars),
        speed + sensor.sigma_speed * normals[:, 2],
    ])
    return rows, np.hypot(cars[:, 0], cars[:, 3]) <= sensor.sensor_range


def seen(problem, s: float, cars: np.ndarray, in_range: np.ndarray) -> np.ndarray:
    """Which of the ``cars`` (n, 6) in sensor range (``in_range``, (n,)) the ego, its front bumper at arc length
    ``s``, sees past the buildings (``problem.sight``, ``visibility.car_seen``), (n,)."""
    if not problem.sight[SIGHT_BUILDINGS]:
        return in_range
    sx, sy, _ = problem.path.pose(s)
    return in_range & np.array([car_seen(float(sx), float(sy), *map(float, c[[0, 1, 3, 4]]), problem.sight, 0)
                                for c in cars], dtype=bool).reshape(-1)


def reference_transition(problem, vector: np.ndarray, action: float,
                         noise: np.ndarray) -> tuple[np.ndarray, float]:
    """One step of ``problem`` (a TJunction) from state ``vector`` under ``action`` (m/s^2) without observing:
    the next state vector and the reward. ``noise`` (n, >= TRANSITION_NOISE) standard normals."""
    g = problem.geometry
    body = vector[HEADER:].reshape(-1, CAR_FIELDS)
    cars, modes = body[:, :PHYSICAL], body[:, MODE].astype(int)
    s, v = advance_ego(vector[EGO_S], vector[EGO_V], action, problem.dt, problem.max_speed)

    F, S, thresholds = problem.motion_arrays
    modes = switch_modes(modes, thresholds, noise[:, NOISE_MODE])
    cars = move_cars(cars, modes, F, S, noise[:, :PHYSICAL])

    ego_x, ego_y, ego_theta = ego_centre(problem, s)
    half_length = g.car_length / 2 + problem.collision_margin / 2
    half_width = g.car_width / 2 + problem.collision_margin / 2
    headings = car_headings(cars)
    collided = any(
        rectangles_overlap((ego_x, ego_y), ego_theta, (c[0], c[3]), h, half_length, half_width)
        for c, h in zip(cars, headings, strict=True)
    )
    crossed = s >= problem.path.length
    status = COLLIDED if collided else (CROSSED if crossed else RUNNING)
    reward = problem.reward_model(action, collided, crossed)
    next_vector = np.concatenate([[s, v, action, vector[TIME] + problem.dt, status],
                                  np.column_stack([cars, modes]).reshape(-1)])
    return next_vector, reward


def reference_step(problem, vector: np.ndarray, action: float,
                   noise: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """One generative step: the next state vector, the observation rows of all cars (n, 4), which cars the ego
    sees (n,) and the reward. ``noise`` (n, STEP_NOISE) standard normals."""
    next_vector, reward = reference_transition(problem, vector, action, noise)
    cars = next_vector[HEADER:].reshape(-1, CAR_FIELDS)[:, :PHYSICAL]
    rows, in_range = measure(cars, problem.sensor, noise[:, NOISE_SENSOR:NOISE_SENSOR + 3])
    return next_vector, rows, seen(problem, next_vector[EGO_S], cars, in_range), reward
