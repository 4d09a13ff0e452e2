"""The T-junction's belief: the ego's exact state plus one IMM track per observed car, and its updater.

A track starts at a car's first observation and ends when the car's id is no longer observed (it left the sensor
range). Between observations every track runs one IMM cycle (``pomdpkit.imm.IMM``): mixing, one Kalman filter per
mode (CV, CA), mode probability update, with the measurement built by ``dynamics.SensorModel.linear_measurement``.

``TJunctionBelief.sample(rng)`` draws a full planner state: per car a mode from the mode probabilities, then the
physical state from that mode's Gaussian.

Behind buildings (the problem's ``occlusion``), the updater also holds a phantom car at the edge of what the ego
sees on each lane (``phantoms.py``), placed anew after every observation; ``TJunctionBelief.phantoms`` marks them.
"""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np
from scipy.special import ndtr

from pomdpkit import Distribution, Updater
from pomdpkit.imm import IMMState

from ..observation import EgoState, Observation
from .dynamics import square_root
from .phantoms import is_phantom, phantom_measurements
from .scene import InitialScene, compiled_kernels
from .state import NOISE_MODE, PHYSICAL, RUNNING, TRANSITION_NOISE, TJunctionState


@attrs.frozen(eq=False)
class TJunctionBelief(Distribution):
    """The ego's exact state, the observed cars' ``ids`` (n,) and their IMM ``tracks`` (same order), at ``time`` s."""

    ego: EgoState
    ids: tuple = attrs.field(converter=tuple)
    tracks: IMMState
    time: float = attrs.field(converter=float, default=0.0)
    use_kernels: bool = True
    _header: np.ndarray = attrs.field(init=False, repr=False)
    _factors_value: np.ndarray | None = attrs.field(init=False, repr=False, default=None)
    _cumulative: np.ndarray = attrs.field(init=False, repr=False)

    def __attrs_post_init__(self):
        if len(self.ids) != self.tracks.n_tracks:
            raise ValueError(f"{len(self.ids)} ids but {self.tracks.n_tracks} tracks")
        set_ = object.__setattr__
        set_(self, "_header", np.array([self.ego.s, self.ego.v, self.ego.a, self.time, RUNNING], dtype=float))
        set_(self, "_cumulative", np.ascontiguousarray(np.cumsum(self.tracks.mode_probabilities, axis=1)))

    @property
    def _factors(self) -> np.ndarray:
        """S (n, M, 6, 6) with S S^T = each track's covariance per mode; computed on first use (only a sampling
        planner needs it, and the eigendecompositions are a fifth of an IMM update's cost)."""
        if self._factors_value is None:
            object.__setattr__(self, "_factors_value", np.ascontiguousarray(square_root(self.tracks.covariances)))
        return self._factors_value

    @property
    def _kernels(self):
        return compiled_kernels() if self.use_kernels else None

    @property
    def n_cars(self) -> int:
        """The number of tracked cars."""
        return len(self.ids)

    @property
    def phantoms(self) -> np.ndarray:
        """Which tracks are phantoms (``phantoms.py``), not cars the ego sees, (n,) bool."""
        return np.array([is_phantom(i) for i in self.ids], dtype=bool)

    @property
    def mode_probabilities(self) -> np.ndarray:
        """Pr(CV), Pr(CA) per car, shape (n, 2)."""
        return self.tracks.mode_probabilities

    def mean(self) -> np.ndarray:
        """The moment-matched mean physical state of each car, (n, 6): [x, vx, ax, y, vy, ay]."""
        return self.tracks.combined_mean()

    def mean_state(self) -> TJunctionState:
        """The state whose cars sit at their combined means, each in its most probable mode."""
        modes = self.mode_probabilities.argmax(axis=1)
        return TJunctionState(np.concatenate([self._header, np.column_stack([self.mean(), modes]).reshape(-1)]),
                              self.ids)

    def sample(self, rng: np.random.Generator) -> TJunctionState:
        """A planner state: per car a mode, then its physical state from that mode's Gaussian."""
        noise = rng.standard_normal((self.n_cars, TRANSITION_NOISE))
        means = self.tracks.means
        if self._kernels is not None:
            vector = self._kernels.sample_state(self._header, means, self._factors, self._cumulative, noise)
        else:
            vector = self._sample_numpy(noise)
        return TJunctionState(vector, self.ids)

    def sample_vectors(self, count: int, rng: np.random.Generator, keep: np.ndarray | None = None) -> np.ndarray:
        """``count`` state vectors drawn as by :meth:`sample`, shape (count, HEADER + CAR_FIELDS * n); with
        ``keep`` (track indices, increasing) only those tracks' cars, in that order."""
        if self._kernels is None:
            belief = self if keep is None else attrs.evolve(self, ids=[self.ids[k] for k in keep],
                                                             tracks=self.tracks.take(keep))
            return np.stack([belief.sample(rng).vector for _ in range(count)])
        means, factors, cumulative = self.tracks.means, self._factors, self._cumulative
        if keep is not None:
            means, factors, cumulative = means[keep], factors[keep], cumulative[keep]
        return self._kernels.sample_states(self._header, means, factors, cumulative, count, rng)

    def _sample_numpy(self, noise: np.ndarray) -> np.ndarray:
        """``kernels.sample_state`` in numpy: the mode inverts the cumulative probabilities at Phi(noise[:, 6])."""
        u = ndtr(noise[:, NOISE_MODE])
        modes = np.minimum((u[:, None] >= self._cumulative).sum(axis=1), self._cumulative.shape[1] - 1)
        rows = np.arange(self.n_cars)
        physical = self.tracks.means[rows, modes] + np.einsum("nij,nj->ni", self._factors[rows, modes],
                                                               noise[:, :PHYSICAL])
        return np.concatenate([self._header, np.column_stack([physical, modes]).reshape(-1)])


class TJunctionUpdater(Updater):
    """Exact ego, one IMM track per observed car id, for a ``TJunction`` ``problem``."""

    def __init__(self, problem):
        self.problem = problem
        self.imm = problem.imm()
        self.sensor = problem.sensor

    # --- initialization ---------------------------------------------------------------------------------
    def initialize(self, prior: Any) -> TJunctionBelief:
        """The belief from the first ``Observation`` (the SUMO world), the model's ``initial_state()``
        (an ``InitialScene``) or an existing belief (returned as is)."""
        if isinstance(prior, TJunctionBelief):
            return prior
        if isinstance(prior, Observation):
            z, R = self.sensor.linear_measurement(prior.cars)
            return self._with_phantoms(prior.ego, prior.ids, self.new_tracks(z, R), prior.time)
        if isinstance(prior, InitialScene):
            mean, cov = prior.track_moments()
            tracks = IMMState.from_gaussian(mean, cov, prior.mode_probabilities, n_models=2)
            ego = EgoState(self.problem.stop_line_s, 0.0, 0.0)
            return self._belief(ego, tuple(range(prior.problem.n_cars)), tracks, 0.0)
        raise TypeError(f"TJunctionUpdater.initialize needs an Observation, the problem's initial_state() or a "
                        f"TJunctionBelief, got {type(prior).__name__}")

    def _belief(self, ego, ids, tracks, time) -> TJunctionBelief:
        return TJunctionBelief(ego, ids, tracks, time, use_kernels=self.problem.use_kernels)

    def _with_phantoms(self, ego, ids, tracks, time) -> TJunctionBelief:
        """The belief of the observed cars' ``tracks``, plus the phantoms where buildings hide the road."""
        if self.problem.occlusion != "none":
            phantom_ids, z, R = phantom_measurements(self.problem, ego.s)
            if phantom_ids:
                ids, tracks = (*ids, *phantom_ids), tracks.concatenate(self.new_tracks(z, R))
        return self._belief(ego, ids, tracks, time)

    def new_tracks(self, z: np.ndarray, R: np.ndarray) -> IMMState:
        """Tracks started from single measurements [z_x, z_y, z_vx, z_vy] (m, 4) with covariances (m, 4, 4):
        position and velocity as measured, acceleration zero (exactly so under CV, with variance
        ``initial_acceleration_std``^2 under CA)."""
        m = z.shape[0]
        mean = np.zeros((m, 2, PHYSICAL))
        mean[:, :, [0, 3, 1, 4]] = z[:, None, :]
        cov = np.zeros((m, 2, PHYSICAL, PHYSICAL))
        measured = np.array([0, 3, 1, 4])
        cov[:, :, measured[:, None], measured[None, :]] = R[:, None]
        cov[:, 1, 2, 2] = cov[:, 1, 5, 5] = self.problem.initial_acceleration_std**2
        mu = self.problem.initial_state().mode_probabilities
        return IMMState.from_gaussian(mean, cov, mu, n_models=2)

    # --- one step -----------------------------------------------------------------------------------------
    def update(self, belief: TJunctionBelief, action: Any, observation: Observation) -> TJunctionBelief:
        """Predict every track to the observation's time, update the tracks whose id is observed, start tracks for
        new ids and drop the tracks of cars no longer observed (and the phantoms: placed anew where the ego cannot
        see). The ego's state is the observed one."""
        if not isinstance(observation, Observation):
            raise TypeError(f"TJunctionUpdater.update needs an Observation, got {type(observation).__name__}")
        steps = max(1, round((observation.time - belief.time) / self.problem.dt))
        predicted = belief.tracks
        for _ in range(steps if predicted.n_tracks else 0):
            predicted = self.imm.predict(predicted)
        z, R = self.sensor.linear_measurement(observation.cars)
        known = {car: k for k, car in enumerate(belief.ids)}
        seen = [j for j, car in enumerate(observation.ids) if car in known]
        new = [j for j, car in enumerate(observation.ids) if car not in known]
        tracks = IMMState.empty(2, PHYSICAL)
        if seen:
            rows = [known[observation.ids[j]] for j in seen]
            kept = predicted if rows == list(range(predicted.n_tracks)) else predicted.take(rows)  # most steps
            tracks = self.imm.update(kept, z if not new else z[seen], R if not new else R[seen])
        if new:
            tracks = tracks.concatenate(self.new_tracks(z[new], R[new]))
            order = np.argsort(np.array(seen + new, dtype=int), kind="stable")  # back to the observation's order
            tracks = tracks.take(order)
        return self._with_phantoms(observation.ego, observation.ids, tracks, observation.time)

