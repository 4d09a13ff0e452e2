"""The T-junction POMDP of Bouton, Cosgun and Kochenderfer (2017): the planner's generative model.

- State (:class:`~.state.TJunctionState`): the ego's exact (s, v, a) along its path plus, per other car, the
  6-D IMM state [x, vx, ax, y, vy, ay] and its behaviour mode (CV or CA).
- Actions: ``reward.ACCELERATIONS`` (m/s^2), applied for ``dt`` = 0.25 s.
- Transition: the ego moves along ``geometry.ego_path(turn)``; each car switches mode by ``switching`` and moves
  under its mode's linear-Gaussian dynamics (``dynamics.MotionModel``).
- Observation (:class:`~.observation.Observation`): the ego exactly; per car within ``sensor_range`` that the
  ego sees past the buildings of ``occlusion`` (``geometry.OCCLUSION_LAYOUTS``, ``visibility.py``: none for
  ``none``, the default) its centre with noise ``sigma_position``, its exact heading atan2(vx, vy) and its speed
  with noise ``sigma_speed``. A car hidden behind a building is not observed.
- Reactive drivers (``reaction``, beyond the paper; None by default: the cars ignore the ego): a car whose way
  the ego blocks drives the IDM towards it (``reaction.DriverReaction``); with ``reward_model.imposed_braking`` the
  braking the ego imposes on the cars costs reward.
- Reward: ``reward.Reward`` (paper Table I). Terminal on collision (the footprints, 5 x 1.8 m, inflated by
  ``collision_margin``, overlap) or crossing (the ego's front reaches the end of its path).

Choices the paper leaves open (fitted values come from ``benchmarks/fit_motion_model.py`` on SUMO traffic):

- ``discount`` 0.95: a horizon of 1 / (1 - 0.95) = 20 steps = 5 s, about the time to clear the junction from
  rest; over the 15-step search depth the weight falls to 0.46, so a predicted collision dominates anywhere in the
  horizon while near ones, which the model predicts best, weigh the most.
- ``collision_margin`` 0.5 m (0.25 m added on every side): a buffer for the prediction error and for contact
  between two 0.25 s time steps.
- ``initial_state()`` (so the POMDP runs on its own): ``n_cars`` cars alternating between the eastbound (even
  index) and westbound (odd) lanes, uniformly within ``spawn_range`` m of the junction along x, at speeds uniform
  in ``speed_range``; modes from ``initial_mode_probabilities`` (default: the switching chain's stationary
  distribution), CA cars with acceleration N(0, ``initial_acceleration_std``^2).

The step runs as a compiled kernel (``kernels.py``) when numba is installed, else as the numpy reference
(``reference.py``); both give the same numbers from the same Generator.
"""

from __future__ import annotations

import math
from typing import Any

import attrs
import numpy as np

from pomdpkit import POMDP, Step
from pomdpkit.compiled import CompiledModel

from ..geometry import Path, TJunctionGeometry, occlusion_layout
from ..observation import EgoState, Observation
from ..reward import ACCELERATIONS, Reward
from ..visibility import sight_block
from . import reference
from .departed import departed_cars, departure_line
from .dynamics import MotionModel, SensorModel, car_imm
from .reaction import DriverReaction, reaction_or_none
from .scene import InitialScene, compiled_kernels
from .state import (
    CAR_FIELDS,
    COLLIDED,
    CROSSED,
    HEADER,
    RUNNING,
    STATUS,
    STEP_NOISE,
    TJunctionState,
)

_ACTION_INDEX = {a: i for i, a in enumerate(ACCELERATIONS)}


def _probabilities_or_none(value):
    if value is None:
        return None
    p = np.asarray(value, dtype=float)
    if p.shape != (2,) or np.any(p < 0) or not math.isclose(p.sum(), 1.0, abs_tol=1e-9):
        raise ValueError(f"initial_mode_probabilities must be (Pr(CV), Pr(CA)) summing to 1, got {value!r}")
    return tuple(float(x) for x in p)


def _speed_range(value) -> tuple[float, float]:
    low, high = (float(x) for x in value)
    if not 0.0 <= low <= high:
        raise ValueError(f"speed_range must be (low, high) with 0 <= low <= high (m/s), got {value!r}")
    return low, high


def _turn(instance, attribute, value):
    if value not in ("left", "right"):
        raise ValueError(f"turn must be 'left' or 'right', got {value!r}")


@attrs.frozen(eq=False)
class TJunction(POMDP):
    """The T-junction crossing problem; every field is a configuration value (units m, s, m/s, m/s^2)."""

    turn: str = attrs.field(default="left", validator=_turn)
    sigma_cv: Any = attrs.field(default=MotionModel().sigma_cv)  # sqrt spectral density, one value or (x, y)
    sigma_ca: Any = attrs.field(default=MotionModel().sigma_ca)  # sqrt spectral density, one value or (x, y)
    switching: Any = attrs.field(default=MotionModel().switching.tolist())  # p[i, j], modes (CV, CA)
    discount: float = attrs.field(default=0.95, validator=[attrs.validators.gt(0), attrs.validators.le(1)])
    sigma_position: float = attrs.field(default=0.1)
    sigma_speed: float = attrs.field(default=0.1)
    sigma_cross: float = attrs.field(default=0.01)
    sensor_range: float = attrs.field(default=100.0)
    occlusion: str = attrs.field(default="none", converter=occlusion_layout)  # the buildings; the belief's phantoms:
    phantom_speed: float = attrs.field(default=13.88, validator=attrs.validators.ge(0))  # m/s, towards the junction
    phantom_position_std: float = attrs.field(default=0.5, validator=attrs.validators.gt(0))  # m, along the lane
    collision_margin: float = attrs.field(default=0.5, validator=attrs.validators.ge(0))
    max_speed: float = attrs.field(default=13.88, validator=attrs.validators.gt(0))
    dt: float = attrs.field(default=0.25, validator=attrs.validators.gt(0))
    n_cars: int = attrs.field(default=4, validator=[attrs.validators.instance_of(int), attrs.validators.ge(0)])
    spawn_range: float = attrs.field(default=80.0, validator=attrs.validators.gt(0))
    speed_range: tuple = attrs.field(default=(8.0, 13.88), converter=_speed_range)
    initial_mode_probabilities: Any = attrs.field(default=None, converter=_probabilities_or_none)
    initial_acceleration_std: float = attrs.field(default=1.0, validator=attrs.validators.ge(0))
    reward_model: Reward = attrs.field(factory=Reward)
    reaction: DriverReaction | None = attrs.field(default=None, converter=reaction_or_none)  # None: cars ignore the ego
    geometry: TJunctionGeometry = attrs.field(factory=TJunctionGeometry)
    use_kernels: bool = attrs.field(default=True)  # False: always the numpy reference (for tests and debugging)
    drop_departed_cars: bool = attrs.field(default=False, validator=attrs.validators.instance_of(bool))  # departed.py

    motion: MotionModel = attrs.field(init=False)
    sensor: SensorModel = attrs.field(init=False)
    path: Path = attrs.field(init=False, repr=False)  # the ego's path; arc length 0 is 10 m before the stop line
    sight: np.ndarray = attrs.field(init=False, repr=False)  # visibility.sight_block of the buildings
    motion_arrays: tuple = attrs.field(init=False, repr=False)  # F (2, 6, 6), S (2, 6, 6), switch thresholds (2,)
    _departure: tuple | None = attrs.field(init=False, repr=False, default=None)  # see departure
    _imm: Any = attrs.field(init=False, repr=False, default=None)  # see imm
    _model_vector: Any = attrs.field(init=False, repr=False)
    _rewards: dict = attrs.field(init=False, repr=False)  # action -> reward by next status (RUNNING, COLLIDED, CROSSED)

    def __attrs_post_init__(self):
        set_ = object.__setattr__
        set_(self, "motion", MotionModel(self.dt, self.sigma_cv, self.sigma_ca, self.switching))
        set_(self, "sensor", SensorModel(self.sigma_position, self.sigma_speed, self.sigma_cross, self.sensor_range))
        if self.spawn_range + self.geometry.car_length > self.geometry.main_half_length:
            raise ValueError(f"spawn_range ({self.spawn_range} m) must keep the cars on the main road "
                             f"(|x| <= {self.geometry.main_half_length} m)")
        set_(self, "path", self.geometry.ego_path(self.turn))
        g = self.geometry
        set_(self, "sight", sight_block(g.packed_buildings(self.occlusion), self.sensor_range, g.car_length / 2,
                                        g.car_width / 2))
        F, _ = self.motion.matrices()
        set_(self, "motion_arrays", (F, self.motion.noise_factors(), self.motion.switch_thresholds()))
        kernels = self._kernels
        set_(self, "_model_vector", kernels.pack_model(self) if kernels is not None else None)
        r = self.reward_model
        set_(self, "_rewards", {a: (r(a, False, False), r(a, True, False), r(a, False, True)) for a in ACCELERATIONS})

    @property
    def _kernels(self):
        # looked up, not stored: a module cannot be pickled, and problems travel to worker processes
        return compiled_kernels() if self.use_kernels else None

    @property
    def stop_line_s(self) -> float:
        """The ego's position on its path (m) at the stop line."""
        return self.geometry.stop_line_s()

    def imm(self):
        """The IMM tracker of one car under this model's motion and sensor (``pomdpkit.imm.IMM``), built on first
        use (it is immutable; every episode's updater asks for it, and building it checks its matrices)."""
        if self._imm is None:
            backend = "auto" if self.use_kernels else "numpy"  # without kernels, the numpy reference throughout
            object.__setattr__(self, "_imm", car_imm(self.motion, self.sensor, backend))
        return self._imm

    # --- the POMDP --------------------------------------------------------------------------------------
    def actions(self, state: Any = None) -> tuple[float, ...]:
        return ACCELERATIONS

    def initial_state(self) -> InitialScene:
        return InitialScene(self)

    def is_terminal(self, state: TJunctionState) -> bool:
        return state.vector[STATUS] != RUNNING

    def reward(self, state: TJunctionState, action: float, next_state: TJunctionState) -> float:
        """The reward of a step that led to ``next_state`` (it records whether that step collided or crossed)."""
        if state.vector[STATUS] != RUNNING:
            return 0.0
        if self.reward_model.imposed_braking > 0.0:
            return reference.step_reward(self, action, state.vector, next_state.vector)
        return self._rewards[action][int(next_state.vector[STATUS])]

    def step(self, state: TJunctionState, action: float, rng: np.random.Generator) -> Step:
        """Sample (next state, observation, reward). A terminal state is absorbing with reward 0."""
        try:
            index = _ACTION_INDEX[action]
        except (KeyError, TypeError):
            raise ValueError(f"action must be one of {ACCELERATIONS} (m/s^2), got {action!r}") from None
        vector = state.vector
        if vector[STATUS] != RUNNING:
            return Step(state, self.noiseless_observation(state), 0.0)
        n = (vector.shape[0] - HEADER) // CAR_FIELDS
        noise = rng.standard_normal((n, STEP_NOISE))
        if self._kernels is not None:
            nxt, rows, reward = self._kernels.step(vector, index, noise, self._model_vector)
            ids = state.ids if rows.shape[0] == n else self._ids_seen(nxt, state.ids)
        else:
            nxt, rows, in_range, reward = reference.reference_step(self, vector, ACCELERATIONS[index], noise)
            rows = rows[in_range]
            ids = tuple(i for i, keep in zip(state.ids, in_range, strict=True) if keep)
        s, v, a, time = nxt[:4].tolist()
        return Step(TJunctionState(nxt, state.ids), _fast_observation(_fast_ego(s, v, a), ids, rows, time), reward)

    def _ids_seen(self, vector: np.ndarray, ids: tuple) -> tuple:
        cars = vector[HEADER:].reshape(-1, CAR_FIELDS)[:, :6]
        seen = reference.seen(self, vector[0], cars, np.hypot(cars[:, 0], cars[:, 3]) <= self.sensor.sensor_range)
        return tuple(i for i, keep in zip(ids, seen.tolist(), strict=True) if keep)

    def noiseless_observation(self, state: TJunctionState) -> Observation:
        """What a perfect sensor would report in ``state`` (the cars the ego sees)."""
        rows, in_range = reference.measure(state.cars, self.sensor, np.zeros((state.n_cars, 3)))
        seen = reference.seen(self, state.ego.s, state.cars, in_range)
        ids = tuple(i for i, keep in zip(state.ids, seen, strict=True) if keep)
        return Observation(state.ego, ids, rows[seen], state.time)

    def compiled_model(self) -> CompiledModel | None:
        """The model as compiled kernels (``pomdpkit.compiled``) for the compiled POMCP-DPW; None without numba
        or with ``use_kernels=False``."""
        if self._kernels is None:
            return None
        from . import search_kernels as kernels  # numba is installed: _kernels imported

        step = kernels.search_step if self._kernels.reacts(self._model_vector) else kernels.search_step_ignoring
        return CompiledModel(step=step, is_terminal=kernels.search_is_terminal,
                             data=(self._model_vector,), actions=ACCELERATIONS, sample_states=self._planning_states,
                             from_vector=_state_of_vector, observe=kernels.search_observe,
                             observation_log_likelihood=kernels.search_log_likelihood)

    @property
    def departure(self) -> tuple[float, float]:
        """``departed.departure_line`` of this problem (direction, x_line), computed on first use (only the search
        with ``drop_departed_cars`` reads it: ~0.2 ms that every other problem skips)."""
        if self._departure is None:
            object.__setattr__(self, "_departure", departure_line(self))
        return self._departure

    def _planning_states(self, belief, count: int, rng: np.random.Generator) -> np.ndarray:
        """The compiled search's root states: ``count`` vectors drawn from ``belief``, without its departed cars
        (``departed.py``) when ``drop_departed_cars``."""
        tracks = getattr(belief, "tracks", None)
        if self.drop_departed_cars and tracks is not None and tracks.n_tracks:
            departed = departed_cars(self, *tracks.combined())
            if departed.any():
                return belief.sample_vectors(count, rng, keep=np.flatnonzero(~departed))
        return _sample_vectors(belief, count, rng)

    def gym_observation_encoding(self, max_cars: int = 16):
        """For ``pomdpkit.gym``: observations as a ``Dict`` of arrays (``gym_spaces.TJunctionObservations``)."""
        from ..gym_spaces import TJunctionObservations

        return TJunctionObservations(max_cars, ego_start=(self.stop_line_s, 0.0, 0.0))  # at rest on the line

    def default_updater(self):
        """The IMM belief updater (``belief.TJunctionUpdater``): exact ego plus one IMM track per observed car."""
        from .belief import TJunctionUpdater

        return TJunctionUpdater(self)


def _sample_vectors(belief, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` state vectors from a ``TJunctionBelief`` (or any distribution over ``TJunctionState``)."""
    sample_vectors = getattr(belief, "sample_vectors", None)
    if sample_vectors is not None:
        return sample_vectors(count, rng)
    return np.stack([belief.sample(rng).vector for _ in range(count)])


def _state_of_vector(vector: np.ndarray) -> TJunctionState:
    return TJunctionState(np.array(vector, dtype=float), tuple(range((len(vector) - HEADER) // CAR_FIELDS)))


def _fast_ego(s: float, v: float, a: float) -> EgoState:
    """An EgoState from three floats, skipping the converters (they are floats already): the hot path."""
    ego = object.__new__(EgoState)
    object.__setattr__(ego, "s", s)
    object.__setattr__(ego, "v", v)
    object.__setattr__(ego, "a", a)
    return ego


def _fast_observation(ego: EgoState, ids: tuple, rows: np.ndarray, time: float) -> Observation:
    """An Observation from values already of the right types (a tuple, a float (n, 4) array): the hot path."""
    observation = object.__new__(Observation)
    object.__setattr__(observation, "ego", ego)
    object.__setattr__(observation, "ids", ids)
    object.__setattr__(observation, "cars", rows)
    object.__setattr__(observation, "time", time)
    return observation


__all__ = ["TJunction", "InitialScene", "TJunctionState", "RUNNING", "COLLIDED", "CROSSED"]
