"""The core Kalman/IMM tracker against a plain textbook implementation, plus its invariants."""

import attrs
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

from pomdpkit.imm import (
    IMM,
    IMMState,
    KalmanFilter,
    constant_acceleration_dynamics,
    constant_velocity_dynamics,
)

DT = 0.25
H_POS_VEL = np.zeros((4, 6))
H_POS_VEL[[0, 1, 2, 3], [0, 1, 3, 4]] = 1.0  # measure x, vx, y, vy of [x, vx, ax, y, vy, ay]


def textbook_imm_cycle(means, covs, mu, z, models, p, H, R):
    """One IMM cycle for ONE track, written out as in Bar-Shalom et al. (2001), section 11.6.6, with loops."""
    M = len(models)
    c = [sum(p[i, j] * mu[i] for i in range(M)) for j in range(M)]
    new_means, new_covs, likelihoods = [], [], []
    for j, (F, Q) in enumerate(models):
        x0 = sum(p[i, j] * mu[i] / c[j] * means[i] for i in range(M))
        P0 = sum(p[i, j] * mu[i] / c[j] * (covs[i] + np.outer(means[i] - x0, means[i] - x0)) for i in range(M))
        x_pred = F @ x0
        P_pred = F @ P0 @ F.T + Q
        S = H @ P_pred @ H.T + R
        K = P_pred @ H.T @ np.linalg.inv(S)
        y = z - H @ x_pred
        new_means.append(x_pred + K @ y)
        new_covs.append((np.eye(len(x0)) - K @ H) @ P_pred)
        likelihoods.append(np.exp(-0.5 * y @ np.linalg.inv(S) @ y) / np.sqrt(np.linalg.det(2 * np.pi * S)))
    unnormalized = [likelihoods[j] * c[j] for j in range(M)]
    new_mu = np.array(unnormalized) / sum(unnormalized)
    return new_means, new_covs, new_mu


def maneuvering_track(rng, steps=60, brake_from=20, brake_to=32):
    """Ground truth [x, vx, ax, y, vy, ay]: cruise east at 12 m/s, brake at -4 m/s^2, cruise again."""
    x = np.array([-80.0, 12.0, 0.0, -1.6, 0.0, 0.0])
    truth = []
    for t in range(steps):
        ax = -4.0 if brake_from <= t < brake_to else 0.0
        if x[1] + ax * DT < 0:
            ax = 0.0
        x = np.array([x[0] + x[1] * DT + ax * DT**2 / 2, x[1] + ax * DT, ax, x[3], 0.0, 0.0])
        truth.append(x)
    truth = np.array(truth)
    z = truth[:, [0, 1, 3, 4]] + rng.normal(0.0, [0.3, 0.2, 0.3, 0.2], size=(steps, 4))
    return truth, z


def intersection_like_imm(sigma_cv=0.5, sigma_ca=2.0, stay=0.9):
    R = np.diag([0.3, 0.2, 0.3, 0.2]) ** 2
    cv = KalmanFilter(*constant_velocity_dynamics(DT, sigma_cv**2), H_POS_VEL, R, name="CV")
    ca = KalmanFilter(*constant_acceleration_dynamics(DT, sigma_ca**2), H_POS_VEL, R, name="CA")
    return IMM([cv, ca], [[stay, 1 - stay], [1 - stay, stay]])


def initial_tracks(z0, n_tracks=1):
    mean = np.array([z0[0], z0[1], 0.0, z0[2], z0[3], 0.0])
    cov = np.diag([0.3, 0.2, 2.0, 0.3, 0.2, 2.0]) ** 2
    return IMMState.from_gaussian(np.tile(mean, (n_tracks, 1)), np.tile(cov, (n_tracks, 1, 1)), [0.5, 0.5])


def test_imm_matches_textbook_on_a_maneuvering_track_for_several_tracks_at_once():
    rng = np.random.default_rng(7)
    imm = intersection_like_imm()
    tracks = [maneuvering_track(rng)[1] for _ in range(3)]
    state = IMMState.from_gaussian(
        np.array([[z[0, 0], z[0, 1], 0.0, z[0, 2], z[0, 3], 0.0] for z in tracks]),
        np.tile(np.diag([0.3, 0.2, 2.0, 0.3, 0.2, 2.0]) ** 2, (3, 1, 1)), [0.5, 0.5])
    book = [([state.means[k, j] for j in range(2)], [state.covariances[k, j] for j in range(2)],
             state.mode_probabilities[k].copy()) for k in range(3)]
    models = [(f.F, f.Q) for f in imm.filters]
    for t in range(1, 60):
        z = np.array([tr[t] for tr in tracks])
        state = imm.step(state, z)
        for k in range(3):
            book[k] = textbook_imm_cycle(*book[k], z[k], models, imm.switching, H_POS_VEL, imm.filters[0].R)
            np.testing.assert_allclose(state.means[k], np.array(book[k][0]), rtol=0, atol=1e-9)
            np.testing.assert_allclose(state.covariances[k], np.array(book[k][1]), rtol=0, atol=1e-9)
            np.testing.assert_allclose(state.mode_probabilities[k], book[k][2], rtol=0, atol=1e-9)


def test_kalman_update_log_likelihood_is_the_innovation_density():
    rng = np.random.default_rng(1)
    F, Q = constant_acceleration_dynamics(DT, 1.0)
    R = np.diag([0.1, 0.2, 0.3, 0.4])
    kf = KalmanFilter(F, Q, H_POS_VEL, R)
    A = rng.normal(size=(6, 6))
    P = A @ A.T + np.eye(6)
    x = rng.normal(size=6)
    z = rng.normal(size=4)
    _, _, log_lik = kf.update(x, P, z)
    expected = multivariate_normal(H_POS_VEL @ x, H_POS_VEL @ P @ H_POS_VEL.T + R).logpdf(z)
    assert log_lik == pytest.approx(expected, abs=1e-10)


def test_predict_only_propagates_mode_probabilities_through_the_switching_matrix():
    imm = IMM(intersection_like_imm().filters, [[0.8, 0.2], [0.3, 0.7]])
    state = initial_tracks([0.0, 10.0, 0.0, 0.0], n_tracks=2)
    state = IMMState(state.means, state.covariances, np.array([[0.9, 0.1], [0.25, 0.75]]))
    expected = state.mode_probabilities.copy()
    for _ in range(5):
        state = imm.predict(state)
        expected = expected @ imm.switching
        np.testing.assert_allclose(state.mode_probabilities, expected, rtol=0, atol=1e-14)
    # the chain converges to its stationary distribution pi = pi p: (0.6, 0.4)
    for _ in range(200):
        state = imm.predict(state)
    np.testing.assert_allclose(state.mode_probabilities, [[0.6, 0.4]] * 2, atol=1e-9)


def test_constant_velocity_holds_acceleration_at_zero_and_moves_the_mean():
    F, Q = constant_velocity_dynamics(DT, 0.5, axes=2)
    kf = KalmanFilter(F, Q, H_POS_VEL, np.eye(4))
    mean, cov = kf.predict(np.array([0.0, 10.0, 3.0, 1.0, -2.0, 1.0]), np.eye(6))
    np.testing.assert_allclose(mean, [2.5, 10.0, 0.0, 0.5, -2.0, 0.0])
    assert cov[2, 2] == 0.0 and cov[5, 5] == 0.0
    F, Q = constant_acceleration_dynamics(DT, 0.5, axes=1)
    np.testing.assert_allclose(F @ [0.0, 10.0, -4.0], [2.5 - 0.125, 9.0, -4.0])
    assert Q[2, 2] == pytest.approx(0.5 * DT)


def test_hard_brake_raises_the_constant_acceleration_probability():
    rng = np.random.default_rng(3)
    truth, z = maneuvering_track(rng, steps=45, brake_from=20, brake_to=32)
    imm = intersection_like_imm(sigma_cv=0.3, sigma_ca=3.0, stay=0.95)
    state = initial_tracks(z[0])
    p_ca = [state.mode_probabilities[0, 1]]
    for t in range(1, len(z)):
        state = imm.step(state, z[t : t + 1])
        p_ca.append(state.mode_probabilities[0, 1])
    p_ca = np.array(p_ca)
    cruising, braking = p_ca[10:20].mean(), p_ca[24:32].mean()
    assert cruising < 0.3, p_ca[10:20]
    assert braking > 0.7, p_ca[24:32]
    # and the combined estimate tracks the deceleration
    mean, _ = state.combined()
    assert abs(mean[0, 0] - truth[-1, 0]) < 1.0


def test_bad_configurations_are_rejected_with_the_reason():
    F, Q = constant_velocity_dynamics(DT, 0.5)
    with pytest.raises(ValueError, match="must have shape"):
        KalmanFilter(F, Q, np.ones((2, 5)), np.eye(2))
    with pytest.raises(ValueError, match="symmetric"):
        KalmanFilter(F, Q, H_POS_VEL, np.triu(np.ones((4, 4))))
    kf = KalmanFilter(F, Q, H_POS_VEL, np.eye(4))
    with pytest.raises(ValueError, match="distribution"):
        IMM([kf, kf], [[0.5, 0.6], [0.5, 0.5]])
    with pytest.raises(ValueError, match="2 models"):
        IMM([kf, kf], np.eye(3))
    with pytest.raises(ValueError, match="one measurement per track"):
        IMM([kf, kf], np.eye(2)).update(initial_tracks([0, 0, 0, 0], n_tracks=2), np.zeros((1, 4)))


@st.composite
def random_imm_problem(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    M, d, m = draw(st.integers(1, 3)), draw(st.integers(1, 4)), draw(st.integers(1, 3))
    filters = []
    for _ in range(M):
        A = rng.normal(size=(d, d))
        B = rng.normal(size=(d, d)) * draw(st.floats(1e-3, 3.0))
        C = rng.normal(size=(m, m))
        filters.append(KalmanFilter(A / max(1.0, np.abs(np.linalg.eigvals(A)).max()), B @ B.T + 1e-6 * np.eye(d),
                                    rng.normal(size=(m, d)), C @ C.T + 1e-3 * np.eye(m)))
    p = rng.dirichlet(np.ones(M) * draw(st.floats(0.1, 5.0)), size=M)
    return IMM(filters, p), rng, d, m


@settings(max_examples=60, deadline=None)
@given(random_imm_problem(), st.integers(1, 4), st.integers(1, 25))
def test_covariances_stay_symmetric_positive_definite_and_mode_probabilities_sum_to_one(problem, n, steps):
    imm, rng, d, m = problem
    A = rng.normal(size=(n, d, d))
    state = IMMState.from_gaussian(rng.normal(size=(n, d)), A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(d),
                                   rng.dirichlet(np.ones(imm.n_models), size=n))
    for _ in range(steps):
        state = imm.step(state, rng.normal(scale=3.0, size=(n, m))) if rng.random() < 0.8 else imm.predict(state)
        assert np.all(np.isfinite(state.means))
        np.testing.assert_allclose(state.covariances, np.swapaxes(state.covariances, -1, -2), rtol=0, atol=0)
        assert np.linalg.eigvalsh(state.covariances).min() > 0.0
        np.testing.assert_allclose(state.mode_probabilities.sum(axis=1), 1.0, atol=1e-12)
        assert np.all(state.mode_probabilities >= 0.0)
        _, combined = state.combined()
        assert np.linalg.eigvalsh(combined).min() > 0.0


def _both_backends(imm):
    return imm, attrs.evolve(imm, backend="numpy")


def _assert_close_tracks(state, reference):
    for field in ("means", "covariances", "mode_probabilities"):
        np.testing.assert_allclose(getattr(state, field), getattr(reference, field), rtol=1e-9, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(random_imm_problem(), st.integers(1, 5), st.integers(1, 8), st.sampled_from(["own", "shared", "per track"]))
def test_compiled_and_numpy_cycles_agree_to_rounding(problem, n, steps, noise):
    """The compiled IMM (the default) and the numpy one step the same tracks to the same numbers, within 1e-9
    relative (they differ in how they sum and solve only), with the filters' own R or an override of either shape."""
    compiled, numpy_imm = _both_backends(problem[0])
    _, rng, d, m = problem
    A = rng.normal(size=(n, d, d))
    state = IMMState.from_gaussian(rng.normal(size=(n, d)), A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(d),
                                   rng.dirichlet(np.ones(compiled.n_models), size=n))
    C = rng.normal(size=(n, m, m))
    R = {"own": None, "shared": C[0] @ C[0].T + 0.01 * np.eye(m),
         "per track": C @ np.swapaxes(C, 1, 2) + 0.01 * np.eye(m)}[noise]
    for _ in range(steps):
        z = rng.normal(scale=3.0, size=(n, m))
        predicted, reference = compiled.predict(state), numpy_imm.predict(state)
        _assert_close_tracks(predicted, reference)
        (updated, score), (ref_updated, ref_score) = (compiled.update_and_score(reference, z, R),
                                                      numpy_imm.update_and_score(reference, z, R))
        _assert_close_tracks(updated, ref_updated)
        np.testing.assert_allclose(score, ref_score, rtol=1e-9, atol=1e-9)
        state = ref_updated


def test_compiled_update_falls_back_to_numpy_where_the_innovation_covariance_is_singular():
    """R = 0 with a state known exactly makes S singular: the compiled path hands over to numpy's, which raises
    as numpy does, rather than returning numbers from a failed factorisation."""
    kf = KalmanFilter(np.eye(2), np.zeros((2, 2)), np.eye(2), np.zeros((2, 2)))
    state = IMMState.from_gaussian(np.zeros((1, 2)), np.zeros((1, 2, 2)), [1.0])
    compiled, numpy_imm = _both_backends(IMM([kf], [[1.0]]))
    for imm in (compiled, numpy_imm):
        with pytest.raises(np.linalg.LinAlgError):
            imm.update(state, np.zeros((1, 2)))


def test_the_backend_is_checked():
    with pytest.raises(ValueError, match="backend"):
        attrs.evolve(intersection_like_imm(), backend="jax")


def test_shapes_the_kernel_does_not_take_go_to_numpys_path():
    """An R whose track axis is neither 1 nor n goes to numpy's path, which refuses it (the kernel does not check
    bounds: it would read past the array)."""
    imm = intersection_like_imm()
    state = initial_tracks([0.0, 10.0, -1.6, 0.0], n_tracks=3)
    with pytest.raises(ValueError):
        imm.update(imm.predict(state), np.zeros((3, 4)), np.tile(np.eye(4), (2, 1, 1)))
