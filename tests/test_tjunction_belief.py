"""The T-junction belief: the speed/heading measurement, track bookkeeping, IMM tracking, sampling."""

import math

import numpy as np
import pytest

from pomdpkit.imm import IMMState
from pomdpkit.problems.intersection import SensorModel, TJunction, TJunctionBelief, TJunctionState
from pomdpkit.problems.intersection.observation import EgoState, Observation

PROBLEM = TJunction()


def observation(rows, ids=None, time=0.0, ego=None):
    rows = np.array(rows, dtype=float).reshape(-1, 4)
    return Observation(ego or EgoState(10.0, 0.0), tuple(range(len(rows))) if ids is None else ids, rows, time)


def test_speed_and_heading_become_a_velocity_measurement_with_a_rank_one_speed_error():
    sensor = SensorModel(sigma_position=0.2, sigma_speed=0.3, sigma_cross=0.01)
    theta = math.radians(60)  # clockwise from north: heading east-north-east
    z, R = sensor.linear_measurement([[5.0, -2.0, theta, 10.0]])
    np.testing.assert_allclose(z[0], [5.0, -2.0, 10 * math.sin(theta), 10 * math.cos(theta)], atol=1e-12)
    u = np.array([math.sin(theta), math.cos(theta)])
    across = np.array([u[1], -u[0]])
    np.testing.assert_allclose(R[0, :2, :2], np.eye(2) * 0.04, atol=1e-15)
    np.testing.assert_allclose(R[0, :2, 2:], 0.0)
    assert u @ R[0, 2:, 2:] @ u == pytest.approx(0.09)  # speed error along the heading
    assert across @ R[0, 2:, 2:] @ across == pytest.approx(1e-4)  # (almost) none across it
    assert np.linalg.eigvalsh(R[0]).min() > 0


def test_tracks_start_at_first_sight_follow_their_ids_and_end_when_the_car_leaves():
    u = PROBLEM.default_updater()
    b = u.initialize(observation([[-40, -1.6, math.pi / 2, 10], [40, 1.6, -math.pi / 2, 12]], ids=("a", "b")))
    assert b.ids == ("a", "b") and b.n_cars == 2
    np.testing.assert_allclose(b.mean()[:, [0, 1, 3, 4]], [[-40, 10, -1.6, 0], [40, -12, 1.6, 0]], atol=1e-9)
    np.testing.assert_allclose(b.tracks.mode_probabilities, [PROBLEM.motion.stationary_mode_probabilities()] * 2)
    # next step: "a" moved on, "b" left, "c" appeared; the belief follows the observation's order
    b2 = u.update(b, 0.0, observation([[-30, -1.6, math.pi / 2, 12], [-37.5, -1.6, math.pi / 2, 10]],
                                      ids=("c", "a"), time=0.25, ego=EgoState(10.0, 0.0)))
    assert b2.ids == ("c", "a") and b2.time == 0.25
    np.testing.assert_allclose(b2.mean()[0, [0, 1]], [-30, 12], atol=1e-9)  # a new track is its measurement
    assert abs(b2.mean()[1, 0] - (-37.5)) < 0.1  # the kept track updated on its own measurement
    b3 = u.update(b2, 0.0, observation(np.zeros((0, 4)), ids=(), time=0.5))
    assert b3.n_cars == 0 and b3.sample(np.random.default_rng(0)).n_cars == 0


def test_initialize_from_the_model_prior_matches_its_moments():
    scene = PROBLEM.initial_state()
    b = PROBLEM.default_updater().initialize(scene)
    rng = np.random.default_rng(0)
    truth = np.array([scene.sample(rng).cars for _ in range(20000)])  # (draws, n, 6)
    samples = np.array([b.sample(rng).cars for _ in range(20000)])
    np.testing.assert_allclose(samples.mean(axis=0), truth.mean(axis=0), atol=1.5)  # x std 46 m: 4.6 sigma
    # stds within 6% (the acceleration, a 20 % mixture with heavy tails, has a relative error of ~2 % here)
    np.testing.assert_allclose(samples.std(axis=0), truth.std(axis=0), rtol=0.06, atol=1e-9)
    assert b.ego.s == PROBLEM.stop_line_s and b.ids == tuple(range(PROBLEM.n_cars))
    with pytest.raises(TypeError, match="needs an Observation"):
        PROBLEM.default_updater().initialize([1, 2, 3])


def test_samples_draw_modes_by_probability_and_states_from_the_mode_gaussians():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(2, 6, 6))
    covs = A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(6)
    covs[0, 2, :] = covs[0, :, 2] = covs[0, 5, :] = covs[0, :, 5] = 0.0  # CV: acceleration exactly zero
    means = rng.normal(scale=5.0, size=(2, 6))
    means[0, [2, 5]] = 0.0
    b = TJunctionBelief(EgoState(10.0, 0.0), ("car",), IMMState(means[None], covs[None], [[0.35, 0.65]]), 1.0)
    draws = [b.sample(rng) for _ in range(20000)]
    modes = np.array([d.modes[0] for d in draws])
    cars = np.array([d.cars[0] for d in draws])
    p_ca = b.mode_probabilities[0, 1]
    assert abs(modes.mean() - p_ca) < 4 * math.sqrt(p_ca * (1 - p_ca) / len(draws))
    assert np.all(np.abs(cars[modes == 0][:, [2, 5]]) < 1e-12)
    for m in (0, 1):
        mine = cars[modes == m]
        standard_error = np.sqrt(np.diag(b.tracks.covariances[0, m]) / len(mine))
        assert np.all(np.abs(mine.mean(axis=0) - b.tracks.means[0, m]) <= 4 * standard_error + 1e-12)
        np.testing.assert_allclose(np.cov(mine.T), b.tracks.covariances[0, m], atol=0.08 * np.abs(
            b.tracks.covariances[0, m]).max())
    # the compiled and numpy samplers agree given the same Generator
    plain = TJunctionBelief(b.ego, b.ids, b.tracks, b.time, use_kernels=False)
    for seed in range(5):
        x, y = b.sample(np.random.default_rng(seed)), plain.sample(np.random.default_rng(seed))
        np.testing.assert_allclose(x.vector, y.vector, atol=1e-10, rtol=0)
        assert x.ids == y.ids
    assert isinstance(draws[0], TJunctionState) and draws[0].ego.s == 10.0


def test_tracking_a_braking_car_simulated_by_the_model_raises_ca_and_stays_accurate():
    """A car cruising, then braking hard at -4 m/s^2 (a CA car), measured by the model's own sensor."""
    problem = TJunction(sigma_cv=(0.3, 0.01), sigma_ca=(3.0, 0.01), switching=[[0.95, 0.05], [0.05, 0.95]])
    u = problem.default_updater()
    rng = np.random.default_rng(8)
    x, v = -60.0, 12.0
    b = None
    p_ca, errors = [], []
    for t in range(30):
        a = -4.0 if 12 <= t < 24 else 0.0
        if t > 0:
            x, v = x + v * 0.25 + a * 0.25**2 / 2, v + a * 0.25
        z = [x + 0.1 * rng.standard_normal(), -1.6 + 0.1 * rng.standard_normal(), math.pi / 2,
             v + 0.1 * rng.standard_normal()]
        obs = observation([z], time=0.25 * t)
        b = u.initialize(obs) if b is None else u.update(b, 0.0, obs)
        p_ca.append(b.mode_probabilities[0, 1])
        errors.append(abs(b.mean()[0, 0] - x))
    assert max(p_ca[5:12]) < 0.3 and min(p_ca[16:24]) > 0.8, np.round(p_ca, 2)
    assert max(errors) < 0.3
    assert b.mean()[0, 1] == pytest.approx(v, abs=0.3)


def test_sample_vectors_draw_the_same_distribution_as_sample():
    """``sample_vectors`` (the compiled search's roots: a uniform for the mode, normals from a stream) against the
    mode probabilities and the mode Gaussians, at fixed seeds, 4 standard errors."""
    rng = np.random.default_rng(2)
    A = rng.normal(size=(2, 6, 6))
    covs = A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(6)
    means = rng.normal(scale=5.0, size=(2, 6))
    tracks = IMMState(np.stack([means, means + 1.0]), np.stack([covs, covs]), [[0.35, 0.65], [0.9, 0.1]])
    b = TJunctionBelief(EgoState(10.0, 1.5), ("a", "b"), tracks, 1.0)
    vectors = b.sample_vectors(40000, np.random.default_rng(3))
    assert vectors.shape == (40000, 5 + 2 * 7) and np.all(vectors[:, :5] == vectors[0, :5])
    for i in range(2):
        car = vectors[:, 5 + 7 * i:12 + 7 * i]
        modes, p_ca = car[:, 6], b.mode_probabilities[i, 1]
        assert set(np.unique(modes)) == {0.0, 1.0}
        assert abs(modes.mean() - p_ca) < 4 * math.sqrt(p_ca * (1 - p_ca) / len(modes))
        for m in (0, 1):
            mine = car[modes == m, :6]
            standard_error = np.sqrt(np.diag(tracks.covariances[i, m]) / len(mine))
            assert np.all(np.abs(mine.mean(axis=0) - tracks.means[i, m]) <= 4 * standard_error)
            np.testing.assert_allclose(np.cov(mine.T), tracks.covariances[i, m],
                                       atol=0.08 * np.abs(tracks.covariances[i, m]).max())
    again = b.sample_vectors(10, np.random.default_rng(3))
    np.testing.assert_array_equal(again, vectors[:10])  # one stream from the Generator: reproducible


def test_the_tracker_runs_compiled_unless_the_model_runs_without_kernels():
    """``use_kernels=False`` is the numpy reference throughout, the IMM included; the model's IMM is built once."""
    assert TJunction(use_kernels=False).imm().backend == "numpy"
    problem = TJunction()
    assert problem.imm().backend == "auto" and problem.imm() is problem.imm()
