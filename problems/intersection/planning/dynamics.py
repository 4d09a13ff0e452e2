"""The other cars' motion model (CV / CA with Markov mode switching) and the sensor model, as numbers.

Both the generative model (``model.py``, ``kernels.py``, ``reference.py``) and the IMM belief (``belief.py``) are
built from these two classes, so the planner simulates exactly the dynamics its belief assumes.

Motion: the common IMM state per car is [x, vx, ax, y, vy, ay] (m, m/s, m/s^2). CV is constant velocity driven by
continuous white-noise acceleration of spectral density ``sigma_cv**2`` (m^2/s^3), acceleration held at zero; CA is
constant acceleration driven by white-noise jerk of spectral density ``sigma_ca**2`` (m^2/s^5) (Bar-Shalom, Li and
Kirubarajan 2001, sections 6.2.2-6.2.3). Each can differ per axis: x runs along the main road, so for main-road
cars the x value is the longitudinal noise and the y value the lateral one.

Default values: the maximum-likelihood fit of ``benchmarks/fit_motion_model.py`` to SUMO traffic (IDM drivers,
density 0.2): sigma_cv = 0.05 and p[CV -> CA] = 0.01 sit on the lower bounds of the fit's search range (undisturbed
SUMO cars cruise at exactly constant speed, so the likelihood keeps rising as they shrink; the floors keep some
spread in the planner's futures), sigma_ca = 0.6, p[CA -> CV] = 0.04 (a CA phase lasts ~6 s on average). The
lateral densities are 0.01: the main-road cars never leave their lane's centre line, and a larger lateral noise
lets the very precise across-heading velocity measurement (below) decide the mode instead of the longitudinal
motion. The fitted model's prediction error on held-out SUMO traffic is in the README (The SUMO world).

Sensor: position measured with white noise ``sigma_position`` per axis, speed with ``sigma_speed``, heading exact.
For the Kalman filter the pair (heading theta, speed z_v) becomes a velocity measurement ``z_v * u`` with
``u = (sin theta, cos theta)`` and covariance ``sigma_speed**2 u u^T + sigma_cross**2 u_perp u_perp^T``. This is
exact, not an approximation: with theta exact, z_v = u . (vx, vy) + noise is *linear* in the state and the
velocity across the heading is known to be zero. ``sigma_cross`` (a small value, default 0.01 m/s) stands in for
that zero so the measurement covariance stays positive definite.
"""

from __future__ import annotations

import attrs
import numpy as np
from scipy.special import ndtri

from pomdpkit.imm import IMM, KalmanFilter, constant_acceleration_dynamics, constant_velocity_dynamics

MEASUREMENT_MATRIX = np.zeros((4, 6))
MEASUREMENT_MATRIX[[0, 1, 2, 3], [0, 3, 1, 4]] = 1.0
"""H: the measurement [z_x, z_y, z_vx, z_vy] of the state [x, vx, ax, y, vy, ay]."""


def _axis_pair(value) -> tuple[float, float]:
    pair = np.broadcast_to(np.asarray(value, dtype=float), (2,))
    if np.any(pair < 0) or not np.all(np.isfinite(pair)):
        raise ValueError(f"a noise density must be >= 0 (one value, or one per axis (x, y)), got {value!r}")
    return float(pair[0]), float(pair[1])


def _switching(value) -> np.ndarray:
    p = np.asarray(value, dtype=float)
    if p.shape != (2, 2) or np.any(p < 0) or not np.allclose(p.sum(axis=1), 1.0):
        raise ValueError(f"switching must be a 2x2 matrix p[i, j] = Pr(mode j next | mode i now) (rows CV, CA) "
                         f"whose rows sum to 1, got {value!r}")
    return p


def square_root(cov: np.ndarray) -> np.ndarray:
    """A matrix S with S S^T = cov for symmetric positive semi-definite ``cov`` (..., d, d); works when ``cov``
    is singular (CV's acceleration), where a Cholesky factor would not exist."""
    w, v = np.linalg.eigh(cov)
    return v * np.sqrt(np.clip(w, 0.0, None))[..., None, :]


@attrs.frozen
class MotionModel:
    """CV / CA dynamics of the other cars over one step of ``dt`` seconds; ``switching[i, j]`` = Pr(mode j at
    t+1 | mode i at t), modes ordered (CV, CA)."""

    dt: float = attrs.field(default=0.25, validator=attrs.validators.gt(0))
    sigma_cv: tuple = attrs.field(default=(0.05, 0.01), converter=_axis_pair)
    sigma_ca: tuple = attrs.field(default=(0.6, 0.01), converter=_axis_pair)
    switching: np.ndarray = attrs.field(default=((0.99, 0.01), (0.04, 0.96)), converter=_switching,
                                        eq=attrs.cmp_using(eq=np.array_equal))

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Transition matrices F (2, 6, 6) and process noise covariances Q (2, 6, 6), indexed by mode (CV, CA)."""
        cv = constant_velocity_dynamics(self.dt, np.square(self.sigma_cv))
        ca = constant_acceleration_dynamics(self.dt, np.square(self.sigma_ca))
        return np.stack([cv[0], ca[0]]), np.stack([cv[1], ca[1]])

    def noise_factors(self) -> np.ndarray:
        """S (2, 6, 6) with S[m] S[m]^T = Q[m]: process noise of mode m is S[m] @ standard normals (6,). The axes'
        noises are independent (Q is block-diagonal), so is S: per axis, the square root of that axis's block."""
        Q = self.matrices()[1]
        S = np.zeros_like(Q)
        for axis in (slice(0, 3), slice(3, 6)):
            S[:, axis, axis] = square_root(Q[:, axis, axis])
        return S

    def switch_thresholds(self) -> np.ndarray:
        """Per current mode (2,): the next mode is CV exactly when a standard normal draw falls below this value
        (Phi^-1(p[m, CV])), so one normal decides the switch with probability p[m, CV]."""
        return ndtri(self.switching[:, 0])

    def stationary_mode_probabilities(self) -> np.ndarray:
        """The switching chain's long-run mode distribution (2,): pi = pi p."""
        p = self.switching
        leave_cv, leave_ca = p[0, 1], p[1, 0]
        if leave_cv + leave_ca == 0.0:
            return np.array([0.5, 0.5])
        return np.array([leave_ca, leave_cv]) / (leave_cv + leave_ca)


@attrs.frozen
class SensorModel:
    """What the ego measures of each car within ``sensor_range`` (m) of the junction centre."""

    sigma_position: float = attrs.field(default=0.1, validator=attrs.validators.ge(0))  # m, per axis
    sigma_speed: float = attrs.field(default=0.1, validator=attrs.validators.ge(0))  # m/s
    sigma_cross: float = attrs.field(default=0.01, validator=attrs.validators.gt(0))  # m/s, see module docstring
    sensor_range: float = attrs.field(default=100.0, validator=attrs.validators.gt(0))  # m

    def linear_measurement(self, cars: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Observation rows ``[z_x, z_y, theta, z_v]`` (n, 4) -> Kalman measurements ``[z_x, z_y, z_vx, z_vy]``
        (n, 4) and their covariances (n, 4, 4) (see the module docstring)."""
        cars = np.asarray(cars, dtype=float).reshape(-1, 4)
        sin, cos = np.sin(cars[:, 2]), np.cos(cars[:, 2])  # u = (sin, cos) along the heading, (cos, -sin) across
        z = np.empty((len(cars), 4))
        z[:, :2], z[:, 2], z[:, 3] = cars[:, :2], cars[:, 3] * sin, cars[:, 3] * cos
        R = np.zeros((len(cars), 4, 4))
        R[:, 0, 0] = R[:, 1, 1] = max(self.sigma_position, 1e-6) ** 2
        along, cross = max(self.sigma_speed, 1e-6) ** 2, self.sigma_cross**2
        # along u u^T + cross w w^T (variances), element by element in that order (w = (cos, -sin))
        R[:, 2, 2] = along * sin * sin + cross * cos * cos
        R[:, 2, 3] = along * sin * cos + cross * cos * -sin
        R[:, 3, 2] = along * cos * sin + cross * -sin * cos
        R[:, 3, 3] = along * cos * cos + cross * -sin * -sin
        return z, R


def car_imm(motion: MotionModel, sensor: SensorModel, backend: str = "auto") -> IMM:
    """The IMM of one car's (or many cars') [x, vx, ax, y, vy, ay] under ``motion`` and ``sensor`` (``backend``:
    ``pomdpkit.imm.IMM``'s)."""
    F, Q = motion.matrices()
    R = np.diag([sensor.sigma_position, sensor.sigma_position, sensor.sigma_speed, sensor.sigma_speed]) ** 2
    R = np.maximum(R, np.diag([1e-12] * 4))  # the default noise; updates pass each car's own R
    filters = [KalmanFilter(F[m], Q[m], MEASUREMENT_MATRIX, R, name=name) for m, name in enumerate(("CV", "CA"))]
    return IMM(filters, motion.switching, backend=backend)
