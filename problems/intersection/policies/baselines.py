"""The T-junction's baseline policies on beliefs: the paper's TTC rule (with an IDM crossing phase), random, and
the stop-line yield rule around a planner (on :class:`PlannerWrapper`, the base of a policy that wraps a planner).

The TTC rule (paper, Sec. IV-C): for each car, TTC = d / V where d is the distance from its front bumper to the
line x = x_ego (through the ego along the y axis) and V its closing speed relative to the ego; a car that does not
approach has TTC = inf. While the minimum TTC exceeds ``threshold`` (4.5 s, the paper's) at ``consecutive_checks``
consecutive decisions, the ego waits on the stop line (it holds, braking hard if it is moving); then it crosses
and keeps crossing, with the IDM's free-road acceleration quantized to the nearest action.

IDM (Treiber, Hennecke and Helbing 2000) with no leader: a = a_max (1 - (v / v0)^delta), with a_max = 2 m/s^2
(the largest action, so the quantized IDM uses it), v0 = 13.88 m/s (the speed limit) and delta = 4 (the usual
exponent). Quantized, that is "accelerate at 2 m/s^2 until 0.84 v0 = 11.7 m/s, then hold the speed". The ego
follows no leader: after its turn the exit lane ahead is clear in this scenario (cars ahead recede).

:class:`TTCPolicy` is the rule on beliefs (the TTC from each track's mean, with memory of the consecutive checks
and of having started to cross): the SUMO baseline. Its forms on planner states, for rollouts, are in
``rollouts.py``. :class:`StopLineYield` (beyond the paper, ``presets.improved_planner``): the planner leaves the
stop line only when the gap check passes.

Both rules see only the cars the ego sees: behind buildings they leave out the belief's phantom cars
(``planning/phantoms.py``), the baseline's limited view; the planner around the stop-line rule does plan with them.
Behind buildings the stop-line rule also creeps forward to look (:class:`StopLineYield`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence

import attrs
import numpy as np

from pomdpkit import Policy, RandomPolicy

from ..planning.reaction import lanes_crossed
from ..reward import ACCELERATIONS


@attrs.frozen
class IDMParameters:
    """The IDM of the crossing phase, free road: a = max_acceleration (1 - (v / desired_speed) ** delta)."""

    max_acceleration: float = attrs.field(default=2.0, validator=attrs.validators.gt(0))  # a_max, m/s^2
    desired_speed: float = attrs.field(default=13.88, validator=attrs.validators.gt(0))  # v0, m/s
    delta: float = attrs.field(default=4.0, validator=attrs.validators.gt(0))

    def acceleration(self, v: float) -> float:
        """The IDM free-road acceleration (m/s^2) at speed ``v`` (m/s)."""
        return self.max_acceleration * (1.0 - (v / self.desired_speed) ** self.delta)


def nearest_action(acceleration: float) -> float:
    """The action in ACCELERATIONS nearest to ``acceleration`` (the lower one on a tie)."""
    return min(ACCELERATIONS, key=lambda a: (abs(a - acceleration), a))


def time_to_collision(ego_x: float, ego_vx: float, cars_x: np.ndarray, cars_vx: np.ndarray,
                      car_length: float) -> np.ndarray:
    """TTC (s) of each car (n,): distance from its front bumper to the line x = ego_x over its closing speed;
    inf for a car that does not approach. Positions are car centres (m), velocities along x (m/s)."""
    dx = np.asarray(cars_x, dtype=float) - ego_x
    relative_vx = np.asarray(cars_vx, dtype=float) - ego_vx
    closing = np.where(dx > 0.0, -relative_vx, relative_vx)
    distance = np.maximum(np.abs(dx) - car_length / 2, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(closing > 0.0, distance / closing, np.inf)


def _ego_line(problem, s: float, v: float) -> tuple[float, float]:
    """x of the ego's front bumper and its velocity along x."""
    x, _, theta = problem.path.pose(s)
    return float(x), v * math.sin(float(theta))


def _hold(v: float) -> float:
    return ACCELERATIONS[0] if v > 0.0 else 0.0


class TTCPolicy(Policy):
    """The paper's TTC baseline on beliefs; ``action_info`` reports ``{"ttc": min TTC (s), "crossing": bool,
    "checked": bool}``, ``checked`` when this decision compared the TTC with the threshold (the ego had not started
    to cross): the threshold enters only there (:func:`same_episode_thresholds`)."""

    def __init__(self, problem, threshold: float = 4.5, consecutive_checks: int = 2, idm: IDMParameters | None = None):
        if consecutive_checks < 1:
            raise ValueError(f"consecutive_checks must be >= 1, got {consecutive_checks}")
        if isinstance(threshold, bool) or not isinstance(threshold, numbers.Real) or not 0 < threshold < math.inf:
            raise ValueError(f"threshold must be a time to collision in seconds > 0 (the paper's: 4.5), got "
                             f"{threshold!r}")
        self.problem = problem
        self.threshold = float(threshold)
        self.consecutive_checks = int(consecutive_checks)
        self.idm = idm or IDMParameters()
        self.updater = problem.default_updater()
        self.reset()

    def reset(self) -> None:
        self._passed = 0
        self.crossing = False

    def min_ttc(self, belief) -> float:
        """Minimum TTC (s) over the tracked cars the ego sees (no phantoms), from each track's combined mean."""
        mean = belief.mean()[~belief.phantoms] if belief.n_cars else np.zeros((0, 6))
        if not len(mean):
            return math.inf
        ego_x, ego_vx = _ego_line(self.problem, belief.ego.s, belief.ego.v)
        return float(time_to_collision(ego_x, ego_vx, mean[:, 0], mean[:, 1], self.problem.geometry.car_length).min())

    def action_info(self, belief) -> tuple[float, dict]:
        ttc = self.min_ttc(belief)
        s, v = belief.ego.s, belief.ego.v
        checked = not self.crossing
        if checked:
            self._passed = self._passed + 1 if ttc > self.threshold else 0
            moving = v > 0.0 or s > self.problem.stop_line_s + 1e-9
            self.crossing = moving or self._passed >= self.consecutive_checks
        action = nearest_action(self.idm.acceleration(v)) if self.crossing else _hold(v)
        return action, {"ttc": ttc, "crossing": self.crossing, "checked": checked}


def same_episode_thresholds(action_infos: Sequence[Mapping], threshold: float) -> tuple[float, float]:
    """[low, high): the thresholds with which :class:`TTCPolicy` (its other parameters the same) decides as it did
    with ``threshold`` over an episode whose decisions reported ``action_infos``: every check ``ttc > threshold``
    then comes out the same, so it takes the same action at each step. In a world that is the same given its seed
    and the actions (SUMO), the episode is then the same, record for record. ``threshold`` itself is inside."""
    checked = [info["ttc"] for info in action_infos if info["checked"]]
    low = max((ttc for ttc in checked if ttc <= threshold), default=-math.inf)
    high = min((ttc for ttc in checked if ttc > threshold), default=math.inf)
    return low, high


class RandomTJunctionPolicy(RandomPolicy):
    """Uniformly random accelerations on beliefs, with the problem's IMM updater (so it runs in the SUMO world,
    which has no planning model of its own)."""

    def __init__(self, problem, rng: np.random.Generator | int | None = None):
        super().__init__(problem, rng)
        self.updater = problem.default_updater()


def conflicting_lanes(problem) -> tuple[bool, bool]:
    """Whether the ego's path comes close enough to the (near, far) lane for a car there to touch it: within a
    car width plus the collision margin of the lane's centre line. Left turn (True, True), right (True, False)."""
    return lanes_crossed(problem)


def creep_limit(problem) -> float:
    """The arc length (m) of the ego's front where its path reaches the near lane's edge (y = -lane_width): as far
    as it may creep to look without reaching into a lane (a car there spans y >= -lane_width / 2 - width / 2)."""
    s = np.linspace(problem.stop_line_s, problem.path.length, 4001)
    _, y, _ = problem.path.pose(s)
    return float(s[np.argmax(y >= -problem.geometry.lane_width)])


class PlannerWrapper(Policy):
    """A policy around a planner: its ``solver``, ``updater``, ``reset``, ``seed`` and ``observe`` are the
    planner's; a subclass decides in ``action_info`` when to ask ``self.planner`` and what to do instead."""

    def __init__(self, planner, problem):
        self.planner = planner
        self.problem = problem

    @property
    def solver(self):
        """The wrapped planner's solver (its parameters: depth, queries, ...)."""
        return self.planner.solver

    @property
    def updater(self):
        """The wrapped planner's belief updater."""
        return self.planner.updater

    def reset(self) -> None:
        self.planner.reset()

    def seed(self, rng: np.random.Generator) -> None:
        self.planner.seed(rng)

    def observe(self, action, observation, belief) -> None:
        self.planner.observe(action, observation, belief)


class StopLineYield(PlannerWrapper):
    """A planner that may leave the stop line only when no car's TTC is within ``threshold`` (s).

    The yield rule of an unsignalized junction: the minor-road driver must not enter while that would make a
    priority driver brake. In SUMO (and in traffic) a driver brakes for an ego that has entered the junction
    even when a planner's model, in which the cars ignore the ego, predicts that it would pass clear; creeping
    a few centimetres over the line is enough. So while the ego stands on the stop line and the TTC rule (on the
    belief's mean, as :class:`TTCPolicy`, over the cars of the lanes its path crosses or joins: the right turn
    ignores the far lane) says "wait", it waits without searching; otherwise ``planner`` decides.
    ``action_info`` reports the planner's info, or ``{"ttc": ..., "held": True}`` when it held.

    Behind buildings, while a phantom (a car the ego cannot see, ``planning/phantoms.py``) of a lane its path
    conflicts with has a TTC within ``threshold``, the ego creeps: it accelerates to ``creep_speed`` (m/s) and
    holds it, and stops where its front reaches the near lane's edge (:func:`creep_limit`), out of every lane, so
    the cars it sees do not matter. The planner cannot learn that creeping shows it more road: its model moves
    the phantom on, whereas the belief places it anew at the edge of the view after every step, so the planner
    waits for a car that never comes. ``action_info`` then reports ``{"phantom_ttc": ..., "creeping": True}``.
    """

    def __init__(self, planner, problem, threshold: float = 4.5, creep_speed: float = 1.0):
        super().__init__(planner, problem)
        self.threshold = float(threshold)
        self.creep_speed = float(creep_speed)
        self._lanes = conflicting_lanes(problem)
        self._creep_limit = creep_limit(problem)

    def min_ttc(self, belief, phantoms: bool = False) -> float:
        """Minimum TTC (s) over the tracked cars the ego sees (``phantoms`` True: over the phantoms instead) of the
        lanes the ego's path conflicts with (track means)."""
        near, far = self._lanes
        if belief.n_cars == 0:
            return math.inf
        mean = belief.mean()
        keep = np.where(mean[:, 3] < 0.0, near, far) & (belief.phantoms == phantoms)
        if not keep.any():
            return math.inf
        ego_x, ego_vx = _ego_line(self.problem, belief.ego.s, belief.ego.v)
        ttc = time_to_collision(ego_x, ego_vx, mean[keep, 0], mean[keep, 1], self.problem.geometry.car_length)
        return float(ttc.min())

    def creep(self, s: float, v: float) -> float:
        """The creeping action at arc length ``s`` (m) and speed ``v`` (m/s): towards ``creep_speed`` (accelerate or
        hold the speed), unless after that step a hard brake would no longer stop the ego before the creep limit:
        then brake hard (which keeps that true, from the ego at rest on the stop line on)."""
        dt, strong = self.problem.dt, -ACCELERATIONS[0]
        a = ACCELERATIONS[-1] if v + ACCELERATIONS[-1] * dt <= self.creep_speed + 1e-9 else 0.0
        v_next = v + a * dt
        if s + (v + v_next) / 2 * dt + v_next * v_next / (2.0 * strong) > self._creep_limit:
            return _hold(v)
        return a

    def action_info(self, belief) -> tuple[float, dict]:
        ego = belief.ego
        if belief.phantoms.any() and ego.s < self._creep_limit:
            phantom_ttc = self.min_ttc(belief, phantoms=True)
            if phantom_ttc <= self.threshold:
                return self.creep(ego.s, ego.v), {"phantom_ttc": phantom_ttc, "creeping": True}
        if ego.s <= self.problem.stop_line_s + 1e-9:
            ttc = self.min_ttc(belief)
            if ttc <= self.threshold:
                return _hold(ego.v), {"ttc": ttc, "held": True}
        return self.planner.action_info(belief)
