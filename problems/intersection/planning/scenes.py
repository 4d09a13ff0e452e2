"""Hand-made T-junction scenes for tests and benchmarks: the state, the belief after seeing it exactly once, and
whether an action collides on every noise-free continuation of the plain model (``reference.py``), the oracle
that the compiled safety check (``policies/safety.py``) and the planners' picks are checked against."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence

import numpy as np

from ..observation import EgoState, Observation
from .reference import reference_transition
from .state import CAR_FIELDS, COLLIDED, HEADER, RUNNING, STATUS, STEP_NOISE, TJunctionState


def scene_state(ego_s: float = 10.0, ego_v: float = 0.0, cars: Sequence[Sequence[float]] = ()) -> TJunctionState:
    """The ego at arc length ``ego_s`` (m; default: at rest on the default junction's stop line) and speed
    ``ego_v`` (m/s) with ``cars``, rows (x, vx, ax, y, vy, ay) in m, m/s, m/s^2 (n, 6), all in mode 0."""
    cars = np.array(cars, dtype=float).reshape(-1, 6)
    return TJunctionState.build(EgoState(ego_s, ego_v), cars, np.zeros(len(cars), dtype=int))


def scene_belief(problem, scene: TJunctionState):
    """``problem``'s belief (its default updater's) after observing ``scene`` exactly once: each car measured at
    its true position, heading and speed."""
    rows = np.array([[c[0], c[3], math.atan2(c[1], c[4]), math.hypot(c[1], c[4])] for c in scene.cars])
    return problem.default_updater().initialize(Observation(scene.ego, scene.ids, rows.reshape(-1, 4), 0.0))


def collides_on_every_continuation(problem, vector: np.ndarray, first: float,
                                   continuations: Iterable[Sequence[float]]) -> bool:
    """Whether ``first`` (m/s^2) from state ``vector``, followed by each action sequence of ``continuations`` in
    turn, collides every time on the plain model without noise (the cars on their mean motion). A continuation
    that crosses or is still running after its last action escapes; a first step that ends the episode decides
    alone."""
    zero = np.zeros(((vector.shape[0] - HEADER) // CAR_FIELDS, STEP_NOISE))
    after, _ = reference_transition(problem, vector, first, zero)
    if after[STATUS] != RUNNING:
        return after[STATUS] == COLLIDED
    for actions in continuations:
        current = after
        for a in actions:
            current, _ = reference_transition(problem, current, a, zero)
            if current[STATUS] != RUNNING:
                break
        if current[STATUS] != COLLIDED:
            return False
    return True


def certain_collision(problem, scene: TJunctionState, first_action: float, continuations: int = 3,
                      tail: int = 16) -> bool:
    """Whether ``first_action`` (m/s^2) collides on every noise-free continuation: each of the
    ``len(actions) ** continuations`` action sequences, then ``tail`` steps accelerating at the largest action."""
    actions = problem.actions()
    sequences = ((*rest, *[max(actions)] * tail) for rest in itertools.product(actions, repeat=continuations))
    return collides_on_every_continuation(problem, scene.vector, first_action, sequences)
