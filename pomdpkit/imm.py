"""Kalman filter and interacting multiple model (IMM) tracker for linear-Gaussian motion models.

A :class:`KalmanFilter` holds one linear-Gaussian model: ``x' = F x + w`` with ``w ~ N(0, Q)`` and
``z = H x + v`` with ``v ~ N(0, R)``. Its ``predict`` and ``update`` work on any number of tracks at once: means
of shape (..., d) and covariances of shape (..., d, d).

An :class:`IMM` runs M such filters on a common state (Blom and Bar-Shalom 1988; Bar-Shalom, Li and
Kirubarajan, "Estimation with Applications to Tracking and Navigation", 2001, section 11.6). The behaviour mode
follows a Markov chain with switching matrix ``p[i, j]`` = Pr(mode j at t+1 | mode i at t). One IMM cycle is
``predict`` (mixing, then each model's prediction; mode probabilities become ``p.T @ mu``) followed by ``update``
(each model's Kalman update, mode probabilities reweighted by each model's measurement likelihood). An
:class:`IMMState` holds n tracks: per-model means (n, M, d), covariances (n, M, d, d) and mode probabilities (n, M).

``constant_velocity_dynamics`` and ``constant_acceleration_dynamics`` build the two classic kinematic models on
the common per-axis state [position, velocity, acceleration].
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence

import attrs
import numpy as np

_LOG_2PI = float(np.log(2.0 * np.pi))


def _matrix(x) -> np.ndarray:
    return np.atleast_2d(np.asarray(x, dtype=float))


def _check_symmetric_psd(name: str, m: np.ndarray) -> None:
    if m.shape[-1] != m.shape[-2]:
        raise ValueError(f"{name} must be square, got shape {m.shape}")
    if not np.allclose(m, np.swapaxes(m, -1, -2), rtol=1e-10, atol=1e-12):
        raise ValueError(f"{name} must be symmetric")
    if np.linalg.eigvalsh(m).min() < -1e-10 * max(1.0, float(np.abs(m).max())):
        raise ValueError(f"{name} must be positive semi-definite")


def _transpose(m: np.ndarray) -> np.ndarray:
    return np.swapaxes(m, -1, -2)


@attrs.frozen(eq=False)
class KalmanFilter:
    """One linear-Gaussian model: transition ``F`` (d, d), process noise ``Q`` (d, d), measurement ``H`` (m, d),
    measurement noise ``R`` (m, m). ``Q`` may be singular (a state component the model holds exactly)."""

    F: np.ndarray = attrs.field(converter=_matrix)
    Q: np.ndarray = attrs.field(converter=_matrix)
    H: np.ndarray = attrs.field(converter=_matrix)
    R: np.ndarray = attrs.field(converter=_matrix)
    name: str = ""

    def __attrs_post_init__(self):
        d, m = self.F.shape[0], self.H.shape[0]
        expected = {"F": (d, d), "Q": (d, d), "H": (m, d), "R": (m, m)}
        for key, shape in expected.items():
            if getattr(self, key).shape != shape:
                raise ValueError(f"{key} must have shape {shape} for a {d}-D state and {m}-D measurement, "
                                 f"got {getattr(self, key).shape}")
        _check_symmetric_psd("Q", self.Q)
        _check_symmetric_psd("R", self.R)

    @property
    def state_dim(self) -> int:
        """d, the length of the state vector."""
        return self.F.shape[0]

    @property
    def measurement_dim(self) -> int:
        """m, the length of the measurement vector."""
        return self.H.shape[0]

    def predict(self, mean: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One prediction step: mean (..., d) and covariance (..., d, d) of the next state."""
        mean = mean @ self.F.T
        cov = self.F @ cov @ self.F.T + self.Q
        return mean, 0.5 * (cov + _transpose(cov))

    def update(self, mean: np.ndarray, cov: np.ndarray, z: np.ndarray,
               R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Condition on measurement ``z`` (..., m); ``R`` overrides the noise, shape (m, m) or (..., m, m).

        Returns the posterior mean (..., d), covariance (..., d, d) (Joseph form, so it stays symmetric positive
        semi-definite) and the log-likelihood of ``z`` under the prediction, shape (...).
        """
        R = self.R if R is None else np.asarray(R, dtype=float)
        H = self.H
        innovation = np.asarray(z, dtype=float) - mean @ H.T
        S = H @ cov @ H.T + R
        PHt = cov @ H.T
        gain = _transpose(np.linalg.solve(S, _transpose(PHt)))  # P H^T S^-1, S symmetric
        mean = mean + (gain @ innovation[..., None])[..., 0]
        I_KH = np.eye(self.state_dim) - gain @ H
        cov = I_KH @ cov @ _transpose(I_KH) + gain @ R @ _transpose(gain)
        cov = 0.5 * (cov + _transpose(cov))
        mahalanobis = (innovation[..., None, :] @ np.linalg.solve(S, innovation[..., None]))[..., 0, 0]
        log_det = np.linalg.slogdet(S)[1]
        log_likelihood = -0.5 * (mahalanobis + log_det + self.measurement_dim * _LOG_2PI)
        return mean, cov, log_likelihood


@attrs.frozen(eq=False)
class IMMState:
    """n tracks of an M-model IMM: ``means`` (n, M, d), ``covariances`` (n, M, d, d), ``mode_probabilities``
    (n, M), each row summing to 1. Each model's Gaussian is the state estimate conditioned on that model."""

    means: np.ndarray = attrs.field(converter=lambda x: np.asarray(x, dtype=float))
    covariances: np.ndarray = attrs.field(converter=lambda x: np.asarray(x, dtype=float))
    mode_probabilities: np.ndarray = attrs.field(converter=lambda x: np.asarray(x, dtype=float))

    def __attrs_post_init__(self):
        if self.means.ndim != 3:
            raise ValueError(f"means must have shape (n_tracks, n_models, d), got {self.means.shape}")
        n, M, d = self.means.shape
        if self.covariances.shape != (n, M, d, d) or self.mode_probabilities.shape != (n, M):
            raise ValueError(f"for means of shape {(n, M, d)} need covariances {(n, M, d, d)} and mode "
                             f"probabilities {(n, M)}, got {self.covariances.shape} and "
                             f"{self.mode_probabilities.shape}")

    @classmethod
    def from_gaussian(cls, mean: np.ndarray, cov: np.ndarray, mode_probabilities: Sequence[float],
                      n_models: int | None = None) -> IMMState:
        """Tracks starting from Gaussians shared by all models (mean (n, d), cov (n, d, d)) or given per model
        (mean (n, M, d), cov (n, M, d, d)); ``mode_probabilities`` (M,) or (n, M)."""
        mean, cov = np.asarray(mean, dtype=float), np.asarray(cov, dtype=float)
        mu = np.asarray(mode_probabilities, dtype=float)
        M = mu.shape[-1] if n_models is None else n_models
        if mean.ndim == 2:
            mean = np.repeat(mean[:, None, :], M, axis=1)
            cov = np.repeat(cov[:, None, :, :], M, axis=1)
        mu = np.broadcast_to(mu, (mean.shape[0], M)).copy()
        return cls(mean, cov, mu)

    @classmethod
    def empty(cls, n_models: int, state_dim: int) -> IMMState:
        """No track: means (0, M, d), covariances (0, M, d, d), mode probabilities (0, M)."""
        return cls(np.zeros((0, n_models, state_dim)), np.zeros((0, n_models, state_dim, state_dim)),
                   np.zeros((0, n_models)))

    @property
    def n_tracks(self) -> int:
        """n, the number of tracks."""
        return self.means.shape[0]

    def __len__(self) -> int:
        return self.n_tracks

    def take(self, indices) -> IMMState:
        """The tracks at ``indices`` (an integer array or list), in that order."""
        i = np.asarray(indices, dtype=int)
        return IMMState(self.means[i], self.covariances[i], self.mode_probabilities[i])

    def concatenate(self, other: IMMState) -> IMMState:
        """These tracks followed by ``other``'s."""
        return IMMState(np.concatenate([self.means, other.means]),
                        np.concatenate([self.covariances, other.covariances]),
                        np.concatenate([self.mode_probabilities, other.mode_probabilities]))

    def combined_mean(self) -> np.ndarray:
        """The mean of :meth:`combined` alone, (n, d)."""
        return np.einsum("nm,nmd->nd", self.mode_probabilities, self.means)

    def combined(self) -> tuple[np.ndarray, np.ndarray]:
        """The moment-matched single Gaussian per track: mean (n, d) and covariance (n, d, d)."""
        mu = self.mode_probabilities
        mean = self.combined_mean()
        spread = self.means - mean[:, None, :]
        cov = np.einsum("nm,nmde->nde", mu, self.covariances + spread[..., :, None] * spread[..., None, :])
        return mean, 0.5 * (cov + _transpose(cov))


def _switching_matrix(x) -> np.ndarray:
    p = np.asarray(x, dtype=float)
    if p.ndim != 2 or p.shape[0] != p.shape[1]:
        raise ValueError(f"the switching matrix must be square (M, M), got shape {p.shape}")
    if np.any(p < 0) or not np.allclose(p.sum(axis=1), 1.0, atol=1e-9):
        raise ValueError(f"each row of the switching matrix p[i, j] = Pr(j | i) must be a distribution, got {p}")
    return p


@attrs.frozen(eq=False)
class IMM:
    """Interacting multiple model filter over ``filters`` (M Kalman filters on the same d-D state) with
    ``switching[i, j]`` = Pr(model j at t+1 | model i at t)."""

    filters: tuple = attrs.field(converter=tuple, validator=attrs.validators.min_len(1))
    switching: np.ndarray = attrs.field(converter=_switching_matrix)
    backend: str = attrs.field(default="auto", validator=attrs.validators.in_(("auto", "numba", "numpy")))
    """"numba": the compiled cycle of ``imm_kernels.py`` (the same equations, equal to rounding); "numpy": the
    vectorised numpy below, the readable definition and the tests' reference; "auto": numba when installed."""
    _stacked: tuple = attrs.field(init=False, repr=False)
    _compiled: bool = attrs.field(init=False, repr=False)

    def __attrs_post_init__(self):
        d = self.filters[0].state_dim
        if any(f.state_dim != d for f in self.filters):
            raise ValueError("all IMM models must share one state vector; pad the smaller models with zeros")
        if self.switching.shape[0] != len(self.filters):
            raise ValueError(f"{len(self.filters)} models but a {self.switching.shape} switching matrix")
        if any(f.measurement_dim != self.filters[0].measurement_dim for f in self.filters):
            raise ValueError("all IMM models must measure the same vector (one H row count)")
        stacked = tuple(np.ascontiguousarray(np.stack([getattr(f, key) for f in self.filters]))
                        for key in ("F", "Q", "H", "R"))
        object.__setattr__(self, "_stacked", stacked)
        has_numba = importlib.util.find_spec("numba") is not None
        if self.backend == "numba" and not has_numba:
            raise ValueError("IMM backend 'numba' needs numba: pip install 'pomdpkit[fast]', or use backend='auto'")
        object.__setattr__(self, "_compiled", self.backend == "numba" or (self.backend == "auto" and has_numba))

    @property
    def n_models(self) -> int:
        """M, the number of models."""
        return len(self.filters)

    def mix(self, state: IMMState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The mixing step: each model's initial condition (n, M, d), (n, M, d, d), and the predicted mode
        probabilities c[n, j] = sum_i p[i, j] mu[n, i]."""
        joint = state.mode_probabilities[:, :, None] * self.switching[None, :, :]  # [n, i, j] = mu_i p_ij
        predicted = joint.sum(axis=1)
        # weights mu_{i|j}; a model with zero predicted probability gets the plain average (it carries no weight)
        safe = np.where(predicted > 0.0, predicted, 1.0)
        weights = np.where(predicted[:, None, :] > 0.0, joint / safe[:, None, :], 1.0 / self.n_models)
        mean = np.einsum("nij,nid->njd", weights, state.means)
        spread = state.means[:, :, None, :] - mean[:, None, :, :]  # [n, i, j, d]
        cov = np.einsum("nij,nijde->njde", weights,
                        state.covariances[:, :, None] + spread[..., :, None] * spread[..., None, :])
        return mean, 0.5 * (cov + _transpose(cov)), predicted

    def predict(self, state: IMMState) -> IMMState:
        """Mixing followed by each model's prediction; mode probabilities propagate as ``p.T @ mu``."""
        if self._compiled and state.n_tracks and state.means.shape[1:] == self._stacked[0].shape[:2]:
            from . import imm_kernels  # here, not at import: the core imports numba only when it compiles

            F, Q, _, _ = self._stacked
            return IMMState(*imm_kernels.imm_predict(state.means, state.covariances, state.mode_probabilities,
                                                     self.switching, F, Q))
        mixed_mean, mixed_cov, predicted = self.mix(state)
        means = np.empty_like(mixed_mean)
        covs = np.empty_like(mixed_cov)
        for j, f in enumerate(self.filters):
            means[:, j], covs[:, j] = f.predict(mixed_mean[:, j], mixed_cov[:, j])
        return IMMState(means, covs, predicted)

    def update_and_score(self, predicted: IMMState, z: np.ndarray,
                         R: np.ndarray | None = None) -> tuple[IMMState, np.ndarray]:
        """Condition a predicted state on measurements ``z`` (n, m) (``R``: (m, m) or (n, m, m), overriding the
        filters' own noise). Returns the posterior and the log-likelihood of each track's measurement (n,)."""
        z = np.asarray(z, dtype=float)
        expected = (predicted.n_tracks, self.filters[0].measurement_dim)
        if z.shape != expected:
            raise ValueError(f"need one measurement per track, shape {expected}, got {z.shape}")
        R_all = self._kernel_noise(predicted, R) if self._compiled and predicted.n_tracks else None
        if R_all is not None:
            from . import imm_kernels

            ok, means, covs, mu, score = imm_kernels.imm_update(
                predicted.means, predicted.covariances, predicted.mode_probabilities, z, R_all, self._stacked[2])
            if ok:
                return IMMState(means, covs, mu), score
        means = np.empty_like(predicted.means)
        covs = np.empty_like(predicted.covariances)
        log_lik = np.empty_like(predicted.mode_probabilities)
        for j, f in enumerate(self.filters):
            means[:, j], covs[:, j], log_lik[:, j] = f.update(predicted.means[:, j], predicted.covariances[:, j],
                                                             z, R)
        with np.errstate(divide="ignore"):
            log_joint = np.log(predicted.mode_probabilities) + log_lik
        peak = log_joint.max(axis=1, keepdims=True)
        weights = np.exp(log_joint - peak)
        total = weights.sum(axis=1, keepdims=True)
        return IMMState(means, covs, weights / total), (peak + np.log(total))[:, 0]

    def _kernel_noise(self, predicted: IMMState, R) -> np.ndarray | None:
        """R as the kernel reads it, (n or 1, M or 1, m, m) (an axis of length 1 is shared), or None when the tracks
        or R have shapes it does not take (numpy's path then broadcasts them, or says what is wrong)."""
        _, _, H, own_R = self._stacked
        M, m, d = H.shape
        n = predicted.n_tracks
        R_all = own_R[None] if R is None else np.asarray(R, dtype=float)
        R_all = R_all[:, None] if R_all.ndim == 3 else (R_all[None, None] if R_all.ndim == 2 else None)
        fits = (R_all is not None and R_all.shape[0] in (1, n) and R_all.shape[1] in (1, M)
                and R_all.shape[2:] == (m, m) and predicted.means.shape[1:] == (M, d))
        return R_all if fits else None

    def update(self, predicted: IMMState, z: np.ndarray, R: np.ndarray | None = None) -> IMMState:
        """Condition a predicted state on measurements ``z`` (n, m); see :meth:`update_and_score`."""
        return self.update_and_score(predicted, z, R)[0]

    def step(self, state: IMMState, z: np.ndarray, R: np.ndarray | None = None) -> IMMState:
        """One full IMM cycle: predict, then update on ``z`` (n, m)."""
        return self.update(self.predict(state), z, R)


def _per_axis(spectral_density, axes: int) -> np.ndarray:
    q = np.broadcast_to(np.asarray(spectral_density, dtype=float), (axes,))
    if np.any(q < 0):
        raise ValueError(f"spectral densities must be >= 0, got {q}")
    return q


def _block_diagonal(blocks: list[np.ndarray]) -> np.ndarray:
    k = blocks[0].shape[0]
    out = np.zeros((k * len(blocks), k * len(blocks)))
    for i, b in enumerate(blocks):
        out[i * k:(i + 1) * k, i * k:(i + 1) * k] = b
    return out


def constant_velocity_dynamics(dt: float, spectral_density, axes: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Constant velocity with continuous white-noise acceleration, on the state [p, v, a] per axis (acceleration
    held at exactly zero). ``spectral_density`` q (m^2/s^3, one value or one per axis). Returns F and Q, each of
    shape (3 axes, 3 axes)."""
    F = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    base = np.array([[dt**3 / 3, dt**2 / 2, 0.0], [dt**2 / 2, dt, 0.0], [0.0, 0.0, 0.0]])
    q = _per_axis(spectral_density, axes)
    return _block_diagonal([F] * axes), _block_diagonal([qi * base for qi in q])


def constant_acceleration_dynamics(dt: float, spectral_density, axes: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Constant acceleration with a continuous Wiener-process acceleration (white-noise jerk) on [p, v, a] per axis.
    ``spectral_density`` q (m^2/s^5, one value or one per axis). Returns F and Q, each (3 axes, 3 axes)."""
    F = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    base = np.array([[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2],
                     [dt**3 / 6, dt**2 / 2, dt]])
    q = _per_axis(spectral_density, axes)
    return _block_diagonal([F] * axes), _block_diagonal([qi * base for qi in q])
