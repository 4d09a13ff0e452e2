"""The T-junction's test world: the real SUMO simulator (libsumo, in-process) as a pomdpkit Environment.

One episode: ``reset(seed)`` (re)loads SUMO, lets main-road traffic flow for ``warmup`` seconds, inserts the
ego standing with its front bumper on the minor road's stop line and returns the first
:class:`~pomdpkit.problems.intersection.observation.Observation`. Each ``step(a)`` commands the ego's speed
``clip(v + a dt, 0, max_speed)`` for one SUMO step of ``dt`` = 0.25 s and returns
``(Observation, reward, done, info)``.

Choices:

- Dynamics: ``--step-method.ballistic`` (positions advance by ``dt (v + v') / 2``). The ego runs with speed
  mode 32 (no safe-speed, acceleration, right-of-way or junction checks) and lane-change mode 0, so SUMO never
  overrides the command. When the command clips at v' = 0, SUMO spreads the stop over the whole step.
- Traffic: main-road cars only, going straight; who drives is ``traffic`` (``traffic.py``): ``calm`` (the
  default) is SUMO's IDM with every car alike (``drivers``, a ``DriverParameters``), ``mixed`` and
  ``aggressive`` draw each driver (EIDM with driver errors, headway, accelerations, ...). ``density`` is
  the paper's probability of a vehicle per second, *in total over both directions*, split evenly: each lane
  gets a SUMO ``<flow probability="density/2">`` of cars inserted at their desired speed (``departSpeed
  desired``: a car waits at the road's end until that is safe). A lane saturates, so the realised flow falls
  below the nominal one at high densities (measured in the README, The SUMO world).
- Observation: other cars whose *true centre* lies within ``sensor_range`` of the junction centre and that the
  ego's front bumper sees past the buildings of ``occlusion`` (``visibility.py``; ``none``, the default: none); their
  centres (SUMO reports front bumpers; centre = front - length/2 along the heading) and speeds get white
  Gaussian noise (``sigma_position`` per axis, ``sigma_speed``) from a Generator seeded from the episode seed;
  headings are exact. The ego's state is exact: ``s`` = SUMO's odometer + depart position, converted to the
  arc length of ``geometry.ego_path(turn)`` (the network's turn shapes are that path, see ``network.py``).
- Termination: collision, crossing (ego ``s`` >= path length) or ``timeout``. A collision is actual contact:
  SUMO reports the ego among its colliding vehicles (``--collision.action warn``, junctions checked,
  ``--collision.mingap-factor 0``) *or* the ego's footprint overlaps another car's (5 x 1.8 m rectangles from
  the rear to the front bumper, SUMO's own vehicle shape, ``geometry.rectangles_overlap``). The footprint test
  is needed: SUMO reports some contacts on the junction a step late or not at all (README, The SUMO world).
- ``info`` of every step carries the metrics so far (``metrics.py``); the final step's are the episode's.
- Seeds: ``reset(seed)`` derives SUMO's ``--seed`` (it draws the speed factors and the cars' arrivals), the
  sensor-noise Generator and the drivers' Generator (each car's drawn parameters, in order of insertion) from
  ``numpy.random.SeedSequence(seed)``; the same seed gives an identical episode. ``reset()`` without a seed
  draws the next seed from a Generator seeded with ``config.seed``.

libsumo runs one simulation per process: SUMO starts once per process and later episodes ``load`` anew
(a few ms). Only the most recently reset environment of a process is usable; run parallel episodes in
separate processes.
"""

from __future__ import annotations

import hashlib
import math
from typing import Any

import attrs
import numpy as np

from pomdpkit.environment import Environment
from pomdpkit.settings import build

from ..geometry import TJunctionGeometry, occlusion_layout
from ..observation import EgoState, Observation
from ..reward import ACCELERATIONS, Reward
from ..visibility import cars_in_sight
from .cars import centre_states, sumo_rows, touches
from .export import EpisodeTrace
from .metrics import BRAKING_THRESHOLD, STOPPED_SPEED, MetricsAccumulator
from .network import (
    INSTALL_HINT,
    SumoMissingError,
    minor_start_s,
    network_file,
    routes_xml,
    work_directory,
)
from .traffic import CALM, DriverParameters, TrafficPopulation, apply_drivers, traffic_population

DT = 0.25
"""SUMO step length and decision period (s)."""

MAX_DENSITY = 2.0
"""The highest traffic density (vehicles per second, both directions together) the SUMO world accepts."""

EGO_ID = "ego"
EGO_SPEED_MODE = 32  # all of SUMO's checks off: the commanded speed is applied as is
_positive = attrs.validators.gt(0)
_non_negative = attrs.validators.ge(0)


def _drivers(value: Any) -> DriverParameters:
    return DriverParameters(**value) if isinstance(value, dict) else value


@attrs.frozen
class SumoIntersectionConfig:
    """Configuration of the SUMO world; units m, s, m/s. See the module docstring for the choices."""

    turn: str = attrs.field(default="left", validator=attrs.validators.in_(("left", "right")))
    density: float = attrs.field(default=0.2, validator=[_non_negative, attrs.validators.le(MAX_DENSITY)])  # veh/s
    sigma_position: float = attrs.field(default=0.1, validator=_non_negative)  # m, per axis
    sigma_speed: float = attrs.field(default=0.1, validator=_non_negative)  # m/s
    sensor_range: float = attrs.field(default=100.0, validator=_positive)  # m from the junction centre
    # The buildings hiding the main road: a layout of geometry.OCCLUSION_LAYOUTS ("none": an open junction).
    occlusion: str = attrs.field(default="none", converter=occlusion_layout)
    max_speed: float = attrs.field(default=13.88, validator=_positive)  # speed limit of all cars and the ego
    drivers: DriverParameters = attrs.field(factory=DriverParameters, converter=_drivers,
                                            validator=attrs.validators.instance_of(DriverParameters))
    # Who drives: a preset name of traffic.TRAFFIC_PRESETS (calm, mixed, aggressive) or a TrafficPopulation.
    traffic: TrafficPopulation = attrs.field(default=CALM, converter=traffic_population,
                                             validator=attrs.validators.instance_of(TrafficPopulation))
    timeout: float = attrs.field(default=60.0, validator=_positive)  # episode time limit, s
    warmup: float = attrs.field(default=30.0, validator=_non_negative)  # traffic time before the ego appears, s
    seed: int = attrs.field(default=0, validator=[attrs.validators.instance_of(int), _non_negative])
    braking_threshold: float = attrs.field(default=BRAKING_THRESHOLD, validator=_non_negative)  # m/s^2
    stopped_speed: float = attrs.field(default=STOPPED_SPEED, validator=_non_negative)  # m/s
    discount: float = attrs.field(default=0.95, validator=[_positive, attrs.validators.le(1.0)])
    geometry: TJunctionGeometry = attrs.field(factory=TJunctionGeometry)

    def __attrs_post_init__(self):
        self.traffic.check(self.drivers)

    @property
    def max_steps(self) -> int:
        """Steps until the timeout: pass at least this as ``max_steps`` to ``simulate``."""
        return math.ceil(self.timeout / DT - 1e-9)


def _libsumo():
    try:
        import libsumo
    except ImportError as error:
        raise SumoMissingError(f"libsumo is not installed ({error}); {INSTALL_HINT}") from error
    return libsumo


_started = False  # libsumo has a running simulation in this process
_active: object | None = None  # the environment whose episode that simulation is


class SumoIntersectionEnv(Environment):
    """The T-junction in SUMO: ``reset(seed) -> Observation``, ``step(a) -> (Observation, r, done, info)``.

    Construct with a :class:`SumoIntersectionConfig` and/or its fields as keywords, e.g.
    ``SumoIntersectionEnv(turn="right", density=0.4)``.
    """

    dt = DT

    def __init__(self, config: SumoIntersectionConfig | None = None, **fields: Any):
        if config is None or fields:
            base = attrs.asdict(config, recurse=False) if config is not None else {}
            config = build(SumoIntersectionConfig, {**base, **fields}, "SumoIntersectionEnv")
        self.config = config
        self.discount = config.discount
        self.reward_model = Reward()
        self.path = config.geometry.ego_path(config.turn)
        self._seeds = np.random.default_rng(config.seed)
        self._sigma = np.array([config.sigma_position, config.sigma_position, config.sigma_speed])
        self.buildings = config.geometry.packed_buildings(config.occlusion)
        self._first: Observation | None = None
        self._done = True
        self.trace: EpisodeTrace | None = None

    @property
    def max_steps(self) -> int:
        """Steps until the timeout (``config.max_steps``)."""
        return self.config.max_steps

    def actions(self) -> tuple[float, ...]:
        """The ego's actions: accelerations (m/s^2), ``reward.ACCELERATIONS``."""
        return ACCELERATIONS

    def gym_observation_encoding(self, max_cars: int = 16):
        """For ``pomdpkit.gym``: observations as a ``Dict`` of arrays (``gym_spaces.TJunctionObservations``)."""
        from ..gym_spaces import TJunctionObservations

        return TJunctionObservations(max_cars)

    @property
    def _traci(self):
        return _libsumo()

    @property
    def _start_time(self) -> float:
        """SUMO time (s) at which the ego stands on the stop line: the first whole step after the warm-up."""
        return (math.ceil(self.config.warmup / DT - 1e-9) + 1) * DT

    def __getstate__(self) -> dict:
        # A pickled copy (e.g. sent to a worker process) is a fresh environment with the same configuration.
        return {"config": self.config}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["config"])

    # --- episode ----------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        """Start an episode (see the module docstring); returns the first observation, also kept as prior()."""
        global _active
        self._done = True
        if seed is None:
            seed = int(self._seeds.integers(2**63))
        if not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        sumo_seeds, noise_seeds, traffic_seeds = np.random.SeedSequence(int(seed)).spawn(3)
        self._noise = np.random.default_rng(noise_seeds)
        self._drivers_rng = np.random.default_rng(traffic_seeds)
        self._load(int(sumo_seeds.generate_state(1)[0] >> 1))
        _active = self
        sim, vehicle = self._traci.simulation, self._traci.vehicle
        if self._start_time > DT:
            self._advance(self._start_time - DT)  # warm-up (a target time of 0 would mean "one step")
        lane_length = self.config.geometry.minor_length
        vehicle.add(EGO_ID, f"ego_{self.config.turn}", typeID="ego", depart="now", departLane="0",
                    departPos=str(lane_length), departSpeed="0")
        self._advance()
        if EGO_ID not in vehicle.getIDList():
            raise RuntimeError("SUMO did not insert the ego on the minor road's stop line")
        vehicle.setSpeedMode(EGO_ID, EGO_SPEED_MODE)
        vehicle.setLaneChangeMode(EGO_ID, 0)
        vehicle.setSpeed(EGO_ID, 0.0)
        if abs(sim.getTime() - self._start_time) > 1e-9:
            raise RuntimeError(f"SUMO is at t = {sim.getTime()} s, expected {self._start_time} s")
        self._s_offset = lane_length + minor_start_s(self.config.geometry)
        self._metrics = MetricsAccumulator(DT, self.config.braking_threshold, self.config.stopped_speed)
        self._done = False
        self.seed = int(seed)
        self.trace = EpisodeTrace(DT, header=self._header())
        self._first, _ = self._observe()
        return self._first

    def prior(self) -> Observation:
        """The first observation of the episode: what the belief updater is initialised with."""
        if self._first is None:
            raise RuntimeError("call reset(seed) before prior()")
        return self._first

    def step(self, action: float) -> tuple[Observation, float, bool, dict]:
        """Apply acceleration ``action`` (m/s^2, one of ACCELERATIONS) for one step of dt = 0.25 s."""
        self._check_usable()
        try:
            a = float(action)
        except (TypeError, ValueError):
            a = math.nan
        if a not in ACCELERATIONS:
            raise ValueError(f"action must be an acceleration in {ACCELERATIONS} (m/s^2), got {action!r}")
        vehicle = self._traci.vehicle
        v = vehicle.getSpeed(EGO_ID)
        vehicle.setSpeed(EGO_ID, min(max(v + a * DT, 0.0), self.config.max_speed))
        self._advance()
        observation, scene = self._observe()
        collided = self._contact or EGO_ID in self._traci.simulation.getCollidingVehiclesIDList()
        crossed = observation.ego.s >= self.path.length
        self._metrics.add_step(scene[:, 1], scene[:, 0])
        timeout = observation.time >= self.config.timeout - 1e-9
        reward = self.reward_model(a, collided, crossed)
        self._done = collided or crossed or timeout
        info = {**self._metrics.result(collided, crossed, timeout).as_dict(), "time": observation.time}
        self.trace.add_action(a, reward)
        if self._done:
            self.trace.metrics = info
        return observation, reward, self._done, info

    def close(self) -> None:
        """End this environment's episode; SUMO itself stays loaded for the process's next environment."""
        global _active
        self._done = True
        if _active is self:
            _active = None

    def export(self, beliefs=None, decisions=None) -> dict:
        """The current episode as the export dict of ``export.py`` (``beliefs``: optional, one per frame;
        ``decisions``: optional, one per action, see ``export.decision_frames``)."""
        if self.trace is None:
            raise RuntimeError("no episode to export: call reset(seed) and step() first")
        return self.trace.to_dict(beliefs, decisions)

    # --- SUMO -------------------------------------------------------------------------------------------
    def _sumo_arguments(self, sumo_seed: int) -> list[str]:
        directory = work_directory()
        routes_text = routes_xml(self.config)
        routes = directory / f"routes-{hashlib.sha1(routes_text.encode()).hexdigest()[:12]}.rou.xml"
        if not routes.exists():
            routes.write_text(routes_text + "\n")
        self._error_log = directory / "sumo-errors.log"
        return [
            "--net-file", str(network_file(self.config.geometry, self.config.max_speed)),
            "--route-files", str(routes),
            "--step-length", str(DT),
            "--step-method.ballistic", "true",
            "--collision.action", "warn",
            "--collision.check-junctions", "true",
            "--collision.mingap-factor", "0",
            "--time-to-teleport", "-1",  # jammed cars wait instead of jumping ahead
            "--seed", str(sumo_seed),
            "--no-step-log", "true",
            "--no-warnings", "true",
            "--error-log", str(self._error_log),
        ]

    def _load(self, sumo_seed: int) -> None:
        global _started
        traci = _libsumo()  # outside the try: a missing libsumo is not a failed start
        arguments = self._sumo_arguments(sumo_seed)
        try:
            if _started:
                traci.load(arguments)
            else:
                traci.start(["sumo", *arguments])
                _started = True
        except Exception as error:
            _started = False
            log = self._error_log.read_text().strip() if self._error_log.exists() else ""
            raise RuntimeError(
                f"SUMO failed to start: {log or error}\n(arguments: {' '.join(arguments)}); if SUMO is not "
                f"installed properly, {INSTALL_HINT}"
            ) from error

    def _advance(self, until: float | None = None) -> None:
        """One SUMO step, or all steps up to the time ``until`` (s); every car inserted meanwhile gets its driver
        drawn from the traffic population (none to draw for ``calm``: SUMO runs exactly as before populations)."""
        sim, traffic = self._traci.simulation, self.config.traffic
        if not traffic.varies:
            sim.step() if until is None else sim.step(until)
            return
        while True:
            sim.step()
            new = [car for car in sim.getDepartedIDList() if car != EGO_ID]
            apply_drivers(self._traci, new, traffic, self._drivers_rng)
            if until is None or sim.getTime() >= until - 1e-9:
                return

    def _check_usable(self) -> None:
        if self._done:
            raise RuntimeError("the episode is over (or never started): call reset(seed) first")
        if _active is not self:
            raise RuntimeError(
                "another SumoIntersectionEnv was reset in this process and replaced this one's simulation "
                "(libsumo runs one simulation per process); use one environment per process"
            )

    def _observe(self) -> tuple[Observation, np.ndarray]:
        """Read SUMO, record a frame, return the Observation and the scene's true [speed, accel] rows (n, 2)."""
        vehicle = self._traci.vehicle
        ids = vehicle.getIDList()
        raw = sumo_rows(vehicle, ids)
        states = centre_states(raw, self.config.geometry.car_length)
        is_ego = np.array([i == EGO_ID for i in ids], dtype=bool)
        ego_row = states[is_ego][0]
        ego = EgoState(vehicle.getDistance(EGO_ID) + self._s_offset, ego_row[3], ego_row[4])
        # The ego's footprint spans its front and rear bumpers on the (curved) path, as SUMO's vehicle shape does.
        length = self.config.geometry.car_length
        front = raw[is_ego][0, :2]
        rear = self._path_point(ego.s - length) if ego.s >= length else 2 * ego_row[:2] - front
        ego_row[:2] = (front + rear) / 2
        ego_row[2] = math.atan2(front[0] - rear[0], front[1] - rear[1])
        car_ids = [i for i in ids if i != EGO_ID]
        cars = states[~is_ego]
        width = self.config.geometry.car_width
        self._contact = touches(ego_row, cars, length, width)
        seen = np.hypot(cars[:, 0], cars[:, 1]) <= self.config.sensor_range
        if self.buildings[0] and seen.any():
            seen[seen] = cars_in_sight(front, cars[seen], length / 2, width / 2, self.buildings)
        observed_ids = tuple(i for i, keep in zip(car_ids, seen.tolist(), strict=True) if keep)
        true = cars[seen]
        noise = self._noise.standard_normal((len(true), 3)) * self._sigma
        measured = true[:, :4].copy()
        measured[:, :2] += noise[:, :2]  # x, y and (below) v: the same sums as one fancy-indexed add, faster
        measured[:, 3] += noise[:, 2]
        time = self._traci.simulation.getTime() - self._start_time
        observation = Observation(ego, observed_ids, measured, time)
        self.trace.add_frame(time, (ego.s, ego.v, ego.a, *ego_row[:3]), car_ids, cars, observed_ids, measured)
        return observation, true[:, 3:5]

    def _path_point(self, s: float) -> np.ndarray:
        """(x, y) on the ego path at arc length ``s`` (m); the path's own ``pose`` is slower for one scalar."""
        path = self.path
        return np.array([np.interp(s, path.s, path.points[:, 0]), np.interp(s, path.s, path.points[:, 1])])

    def _header(self) -> dict:
        return {
            "turn": self.config.turn,
            "seed": self.seed,
            "config": attrs.asdict(self.config, recurse=True),
            "geometry": attrs.asdict(self.config.geometry),
            "ego_path": np.round(self.path.points, 4).tolist(),
            "buildings": [b.tolist() for b in self.config.geometry.buildings(self.config.occlusion)],
        }
