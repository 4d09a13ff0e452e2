"""The T-junction's generative step written plainly in numpy: the readable definition of the model.

``kernels.py`` computes the same thing as compiled loops for speed; the tests check that both give the same
numbers from the same noise. Randomness enters only through ``noise`` (n, STEP_NOISE) of standard normals, per
car: 6 of process noise, 1 for the mode switch, 3 of sensor noise (z_x, z_y, z_v) (layout in ``state.py``).

One step of ``dt``: (1) the ego moves along its path under the action; (2) each car's mode switches with
probability ``switching[mode]`` and the car moves under its new mode's linear-Gaussian dynamics; (3) the step
collides when the ego's footprint overlaps a car's (oriented rectangles, inflated by ``collision_margin``) and
crosses when the ego reaches the end of its path; (4) reward from ``Reward``; (5) cars within the sensor range
that the ego sees past the buildings (``visibility.py``, from its front bumper) are measured. With reactive
drivers (``TJunction.reaction``) or a cost of imposed braking, a car whose way the ego blocks drives the IDM
towards it after (2) (:func:`react_to_ego`, ``reaction.py``).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import rectangles_overlap
from ..visibility import SIGHT_BUILDINGS, car_seen
from .reaction import DriverReaction, lanes_crossed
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
    STATUS,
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


def footprint_headings(cars: np.ndarray, stopped_speed: float = 0.1) -> np.ndarray:
    """Heading of each car's footprint (n,): :func:`car_headings`, but along the lanes (east, pi / 2) for a car
    slower than ``stopped_speed`` (m/s), whose velocity's direction is noise."""
    return np.where(np.hypot(cars[:, 1], cars[:, 4]) > stopped_speed, car_headings(cars), math.pi / 2)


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
    before, cars = cars, move_cars(cars, modes, F, S, noise[:, :PHYSICAL])
    imposed = []
    if problem.reaction is not None or problem.reward_model.imposed_braking > 0.0:
        cars, imposed = react_to_ego(problem, s, v, before, cars)

    ego_x, ego_y, ego_theta = ego_centre(problem, s)
    half_length = g.car_length / 2 + problem.collision_margin / 2
    half_width = g.car_width / 2 + problem.collision_margin / 2
    headings = footprint_headings(cars)
    collided = any(
        rectangles_overlap((ego_x, ego_y), ego_theta, (c[0], c[3]), h, half_length, half_width)
        for c, h in zip(cars, headings, strict=True)
    )
    crossed = s >= problem.path.length
    status = COLLIDED if collided else (CROSSED if crossed else RUNNING)
    reward = _reward(problem.reward_model, action, imposed, collided, crossed)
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


def _reward(reward_model, action: float, imposed, collided: bool, crossed: bool) -> float:
    """``reward_model(action, collided, crossed)`` with the imposed braking's rewards added in car order after the
    action cost (the order of the compiled transition's sum)."""
    if not len(imposed):
        return reward_model(action, collided, crossed)
    total = reward_model.action_costs[float(action)]
    for r in imposed:
        total += r
    if collided:
        return total + reward_model.collision
    return total + reward_model.goal if crossed else total


def react_to_ego(problem, s: float, v: float, before: np.ndarray,
                 after: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """The cars' reaction to the ego (``reaction.py``): ``before`` (n, 6) the cars at the start of the step,
    ``after`` (n, 6) their CV / CA step, (s, v) the ego's arc length (m) and speed (m/s) at its end. Returns the
    cars after the step (a copy of ``after``, rows along the lane replaced where a car reacts) and the reward of
    the braking imposed on each car (n,)."""
    g, reaction = problem.geometry, problem.reaction or DriverReaction()
    cost, comfortable, dt = problem.reward_model.imposed_braking, problem.reward_model.comfortable_braking, problem.dt
    ex, ey, theta = ego_centre(problem, s)
    e_sin, e_cos = math.sin(theta), math.cos(theta)
    half_length, half_width = g.car_length / 2, g.car_width / 2
    reach_x = half_length * abs(e_sin) + half_width * abs(e_cos)  # the ego footprint's half extents along x, y
    reach_y = half_length * abs(e_cos) + half_width * abs(e_sin)
    near, far = lanes_crossed(problem)
    cars, imposed = after.copy(), []
    for car, moved in zip(before, cars, strict=True):
        x, vx, y = car[0], car[1], car[3]
        d = 1.0 if y < 0.0 else -1.0  # the near lane runs east, the far lane west
        lane_y = g.eastbound_y if d > 0.0 else g.westbound_y
        in_lane = abs(ey - lane_y) < reach_y + half_width
        in_zone = (near if d > 0.0 else far) and s > problem.stop_line_s and ey - reach_y < lane_y + half_width
        ahead = d * (ex - x)
        if ahead <= 0.0 or not (in_lane or in_zone):
            imposed.append(0.0)
            continue
        gap = max(ahead - reach_x - half_length, 0.01)
        speed, leader = max(d * vx, 0.0), max(d * v * e_sin, 0.0)
        a_max, v0 = reaction.max_acceleration, reaction.desired_speed
        free = 1.0 - (speed / v0) ** reaction.delta if speed < v0 else 0.0
        desired = reaction.min_gap + max(speed * reaction.headway
                                         + speed * (speed - leader) / (2.0 * math.sqrt(a_max * reaction.deceleration)),
                                         0.0)
        a = max(a_max * (free - (desired / gap) ** 2), -reaction.max_deceleration)
        if problem.reaction is not None and a < d * (moved[1] - vx) / dt:
            v_next = speed + a * dt
            travel = speed * speed / (2.0 * -a) if v_next < 0.0 else speed * dt + a * dt * dt / 2.0
            moved[0], moved[1], moved[2] = x + d * travel, d * max(v_next, 0.0), d * a
        braking = min(-a, speed / dt)  # the speed it can shed: a stopped car brakes no more
        imposed.append(0.0 if braking <= 0.0 else -cost * max(braking - comfortable, 0.0) * dt)
    return cars, imposed


def step_reward(problem, action: float, vector: np.ndarray, next_vector: np.ndarray) -> float:
    """The reward of the step under ``action`` from state ``vector`` to ``next_vector`` (which records whether it
    collided or crossed), the braking imposed on the cars included."""
    before = vector[HEADER:].reshape(-1, CAR_FIELDS)[:, :PHYSICAL]
    after = next_vector[HEADER:].reshape(-1, CAR_FIELDS)[:, :PHYSICAL]
    _, imposed = react_to_ego(problem, next_vector[EGO_S], next_vector[EGO_V], before, after)
    status = next_vector[STATUS]
    return _reward(problem.reward_model, action, imposed, status == COLLIDED, status == CROSSED)
