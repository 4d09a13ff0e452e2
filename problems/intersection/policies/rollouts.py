"""Rollout policies for the T-junction's planners: the TTC rule and the yielding rule on planner states, and their
compiled leaf estimators.

- :class:`TTCRolloutPolicy`: the TTC rule of ``baselines.py`` on states, ``action(state, rng)``, memoryless: it
  crosses once the ego has moved or when the TTC exceeds the threshold at this one check. A rollout policy for
  any solver.
- :class:`TTCRolloutEstimator`: the same rule as a compiled leaf estimator ``estimate(state, depth, rng)``
  returning the discounted return of a TTC rollout; the paper's planner's (``presets.paper_planner``).

Beyond the paper (``presets.improved_planner``):

- :class:`YieldingRolloutPolicy` / :class:`YieldingRolloutEstimator`: on the stop line the TTC gap check over
  the lanes the path conflicts with; past the line, committed, an IDM that follows the first car on the ego's
  path (a stopped car, a queue on the exit lane, a car crossing in front) instead of the free-road IDM; the
  estimator adds the free-road return from the rollout's end to the goal.

The compiled forms run the kernels of ``kernels.py`` (they need numba).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import attrs
import numpy as np

from pomdpkit.compiled import CompiledLeaf

from ..planning.state import CAR_FIELDS, EGO_S, EGO_V, HEADER, RUNNING, STATUS, TRANSITION_NOISE
from ..reward import ACCELERATIONS
from .baselines import IDMParameters, _ego_line, _hold, conflicting_lanes, nearest_action, time_to_collision
from .parameters import INLINE, NOT_A_SETTING


class TTCRolloutPolicy:
    """The memoryless TTC rule on planner states: ``action(state, rng) -> acceleration`` (m/s^2)."""

    def __init__(self, problem, threshold: float = 4.5, idm: IDMParameters | None = None):
        self.problem = problem
        self.threshold = float(threshold)
        self.idm = idm or IDMParameters()

    def min_ttc(self, state) -> float:
        """The least time to collision (s) over the cars within sensor range of ``state`` (inf when none)."""
        cars = state.cars
        in_range = np.hypot(cars[:, 0], cars[:, 3]) <= self.problem.sensor.sensor_range
        ego_x, ego_vx = _ego_line(self.problem, state.vector[EGO_S], state.vector[EGO_V])
        ttc = time_to_collision(ego_x, ego_vx, cars[in_range, 0], cars[in_range, 1], self.problem.geometry.car_length)
        return float(ttc.min()) if ttc.size else math.inf

    def action(self, state, rng: np.random.Generator | None = None) -> float:
        """The rollout action (m/s^2, one of ACCELERATIONS) in ``state``."""
        s, v = state.vector[EGO_S], state.vector[EGO_V]
        moving = v > 0.0 or s > self.problem.stop_line_s + 1e-9
        if moving or self.min_ttc(state) > self.threshold:
            return nearest_action(self.idm.acceleration(v))
        return _hold(v)


@attrs.frozen(eq=False)
class TTCRolloutEstimator:
    """Leaf value of a TTC rollout, compiled: ``estimate(state, depth_remaining, rng)`` is the discounted return
    of :class:`TTCRolloutPolicy` from ``state`` for ``depth_remaining`` steps (or until terminal).

    Its parameters are fields (``attrs.evolve`` copies it with others): ``threshold`` (s) and the crossing
    phase's ``idm``. Without a ``problem`` it is only those parameters (a planner row's leaf, see
    ``presets.PlannerRow``); :meth:`bind` gives the estimator for a problem."""

    problem: Any = attrs.field(default=None, repr=False, metadata=NOT_A_SETTING)
    threshold: float = attrs.field(default=4.5, converter=float, validator=attrs.validators.gt(0))
    idm: IDMParameters = attrs.field(default=IDMParameters(), metadata=INLINE)
    compiled_leaf: CompiledLeaf | None = attrs.field(init=False, repr=False)  # for the compiled DPW; None unbound

    def __attrs_post_init__(self) -> None:
        leaf = None
        if self.problem is not None:  # needs numba; TTCRolloutPolicy is the pure-Python equivalent
            from ..planning import kernels as model_kernels
            from . import kernels, leaf_kernels

            policy = kernels.pack_policy(self.threshold, self.problem.stop_line_s, self.idm.max_acceleration,
                                         self.idm.desired_speed, self.idm.delta)
            model = model_kernels.pack_model(self.problem)
            leaf = CompiledLeaf(leaf_kernels.leaf_kernel("ttc", model), (model, policy, leaf_kernels.leaf_scratch()))
        object.__setattr__(self, "compiled_leaf", leaf)

    def bind(self, problem) -> TTCRolloutEstimator:
        """This estimator for ``problem`` (a copy)."""
        return attrs.evolve(self, problem=problem)

    def __call__(self, state, depth_remaining: int, rng: np.random.Generator) -> float:
        from . import kernels

        model, policy, _ = _arguments(self)
        vector = state.vector
        if depth_remaining <= 0 or vector[STATUS] != RUNNING:
            return 0.0
        n = (vector.shape[0] - HEADER) // CAR_FIELDS
        noise = rng.standard_normal((depth_remaining, n, TRANSITION_NOISE))
        return kernels.ttc_rollout(vector, depth_remaining, noise, model, policy)


class RandomRolloutPolicy:
    """Uniformly random accelerations on states: ``action(state, rng)``."""

    def action(self, state, rng: np.random.Generator) -> float:
        """The rollout action (m/s^2, one of ACCELERATIONS) in ``state``."""
        return ACCELERATIONS[int(rng.integers(len(ACCELERATIONS)))]


@attrs.frozen
class YieldingParameters:
    """The yielding rollout rule (``YieldingRolloutPolicy``): the TTC gap acceptance of the paper's rule, but
    re-checked at every step before the conflict area instead of committing once the ego moves, and an IDM that
    follows the first car on the ego's path ahead instead of a free-road IDM.

    - ``threshold`` (s): a car with TTC at most this is a conflict (the paper's 4.5 s);
    - ``max_acceleration`` a, ``desired_speed`` v0, ``delta``: the free-road IDM of ``IDMParameters``;
    - ``headway`` T (s), ``min_gap`` s0 (m), ``comfort_deceleration`` b (m/s^2): the IDM's car-following terms,
      those of the SUMO drivers (``sumo/env.py``, ``DriverParameters``);
    - ``lookahead`` (m): how far along its path the ego looks for a car in its way; ``clearance`` (m): a path
      point closer than this to a car's centre line (its centre +- half a car length along its heading) is
      blocked (car width 1.8 m plus a 0.2 m buffer);
    - ``tail``: whether the rollout's value includes the free-road return beyond its horizon (the goal reward,
      which the search depth cannot reach from rest on the left turn).
    """

    threshold: float = attrs.field(default=4.5, validator=attrs.validators.gt(0))
    max_acceleration: float = attrs.field(default=2.0, validator=attrs.validators.gt(0))
    desired_speed: float = attrs.field(default=13.88, validator=attrs.validators.gt(0))
    delta: float = attrs.field(default=4.0, validator=attrs.validators.gt(0))
    headway: float = attrs.field(default=1.0, validator=attrs.validators.ge(0))
    min_gap: float = attrs.field(default=2.0, validator=attrs.validators.ge(0))
    comfort_deceleration: float = attrs.field(default=3.0, validator=attrs.validators.gt(0))
    lookahead: float = attrs.field(default=30.0, validator=attrs.validators.gt(0))
    clearance: float = attrs.field(default=2.0, validator=attrs.validators.gt(0))
    tail: bool = True

    def pack(self, problem) -> np.ndarray:
        """These parameters as the float64 vector the compiled yielding rollout reads, for ``problem``."""
        from . import kernels

        return kernels.pack_yielding(self.threshold, problem.stop_line_s, self.max_acceleration,
                                     self.desired_speed, self.delta, self.headway, self.min_gap,
                                     self.comfort_deceleration, self.lookahead, self.clearance, self.tail,
                                     _lanes_code(problem))


def _lanes_code(problem) -> int:
    near, far = conflicting_lanes(problem)
    if not near:
        raise ValueError("the ego's path must cross or join the near (eastbound) lane")
    return 2 if far else 1


class YieldingRolloutPolicy:
    """The yielding rule (:class:`YieldingParameters`) on planner states: ``action(state, rng)`` (m/s^2)."""

    def __init__(self, problem, parameters: YieldingParameters | None = None):
        from ..planning import kernels as model_kernels  # needs numba
        from . import kernels

        self.problem = problem
        self.parameters = parameters or YieldingParameters()
        self._action = kernels.yielding_action
        self._model = model_kernels.pack_model(problem)
        self._policy = self.parameters.pack(problem)

    def action(self, state, rng: np.random.Generator | None = None) -> float:
        """The rollout action (m/s^2, one of ACCELERATIONS) in ``state``."""
        return ACCELERATIONS[self._action(state.vector, self._model, self._policy)]


def _integer_at_least_one(instance, attribute, value) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{attribute.name} must be an integer >= 1, got {value!r}")


@attrs.frozen(eq=False)
class YieldingRolloutEstimator:
    """Leaf value of a yielding rollout, compiled: ``estimate(state, depth_remaining, rng)`` is the discounted
    return of :class:`YieldingRolloutPolicy` for min(``depth_remaining``, ``rollout_steps``) steps (or until
    terminal), plus, with ``parameters.tail``, the free-road return from there to the goal.

    Its parameters are fields, as :class:`TTCRolloutEstimator`'s (without a ``problem``, only parameters;
    :meth:`bind` gives the estimator for a problem)."""

    problem: Any = attrs.field(default=None, repr=False, metadata=NOT_A_SETTING)
    parameters: YieldingParameters = attrs.field(default=YieldingParameters(), metadata=INLINE)
    rollout_steps: int = attrs.field(default=15, validator=_integer_at_least_one)
    compiled_leaf: CompiledLeaf | None = attrs.field(init=False, repr=False)  # for the compiled DPW; None unbound

    def __attrs_post_init__(self) -> None:
        leaf = None
        if self.problem is not None:
            from ..planning import kernels as model_kernels  # needs numba
            from . import leaf_kernels

            model = model_kernels.pack_model(self.problem)
            data = (model, self.parameters.pack(self.problem), np.array([float(self.rollout_steps)]),
                    leaf_kernels.leaf_scratch())
            leaf = CompiledLeaf(leaf_kernels.leaf_kernel("yielding", model), data)
        object.__setattr__(self, "compiled_leaf", leaf)

    def bind(self, problem) -> YieldingRolloutEstimator:
        """This estimator for ``problem`` (a copy)."""
        return attrs.evolve(self, problem=problem)

    def __call__(self, state, depth_remaining: int, rng: np.random.Generator) -> float:
        from . import kernels

        model, policy, _, _ = _arguments(self)
        vector = state.vector
        if depth_remaining <= 0 or vector[STATUS] != RUNNING:
            return 0.0
        steps = min(depth_remaining, self.rollout_steps)
        n = (vector.shape[0] - HEADER) // CAR_FIELDS
        noise = rng.standard_normal((steps, n, TRANSITION_NOISE))
        return kernels.yielding_rollout(vector, steps, noise, model, policy)


def _arguments(estimator) -> tuple:
    """The packed arrays of a bound estimator's compiled leaf."""
    if estimator.compiled_leaf is None:
        raise ValueError(f"this {type(estimator).__name__} has no problem: call .bind(problem) first, or give the "
                         "problem as its first argument")
    return estimator.compiled_leaf.data
