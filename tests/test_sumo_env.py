"""The SUMO world, really run: reproducibility, exact ego control, termination, observations, metrics in info."""

import math
import pickle

import numpy as np
import pytest

import pomdpkit
from pomdpkit.problems.intersection.observation import Observation
from pomdpkit.problems.intersection.reward import ACCELERATIONS, Reward
from pomdpkit.problems.intersection.sumo.cars import sumo_rows
from pomdpkit.problems.intersection.sumo.env import DT, EGO_ID, SumoIntersectionConfig, SumoIntersectionEnv
from pomdpkit.problems.intersection.sumo.metrics import episode_metrics

libsumo = pytest.importorskip("libsumo")
pytestmark = pytest.mark.sumo

METRIC_KEYS = {"collision", "success", "timeout", "time_to_cross", "braking_time", "waiting_time"}
WAIT_THEN_GO = [-4.0] * 12 + [2.0] * 40


def run(env, seed, actions):
    """Reset and apply ``actions`` until the episode ends; returns the first observation and the step tuples."""
    first = env.reset(seed)
    steps = []
    for a in actions:
        steps.append(env.step(a))
        if steps[-1][2]:
            break
    return first, steps


def as_arrays(first, steps):
    observations = [first] + [s[0] for s in steps]
    return ([o.ids for o in observations], [o.cars for o in observations],
            [(o.ego.s, o.ego.v, o.ego.a, o.time) for o in observations], [s[1:] for s in steps])


def test_same_seed_same_episode_and_different_seeds_differ():
    env = SumoIntersectionEnv(turn="left", density=0.4)
    a = as_arrays(*run(env, 3, WAIT_THEN_GO))
    b = as_arrays(*run(env, 3, WAIT_THEN_GO))
    c = as_arrays(*run(env, 4, WAIT_THEN_GO))
    assert a[0] == b[0] and a[2] == b[2] and a[3] == b[3]
    assert all(np.array_equal(x, y) for x, y in zip(a[1], b[1], strict=True))
    assert a[0] != c[0]  # other traffic
    # A fresh environment (as a worker process would unpickle it) repeats the episode too.
    copy = pickle.loads(pickle.dumps(env))
    d = as_arrays(*run(copy, 3, WAIT_THEN_GO))
    assert a[0] == d[0] and all(np.array_equal(x, y) for x, y in zip(a[1], d[1], strict=True))


@pytest.mark.parametrize(("turn", "density"), [("left", 0.0), ("right", 0.0), ("left", 0.6)])
def test_the_ego_follows_the_commanded_accelerations_exactly(turn, density):
    env = SumoIntersectionEnv(turn=turn, density=density)
    path = env.config.geometry.ego_path(turn)
    actions = [2.0] * 6 + [0.0] * 2 + [-4.0] * 3 + [-2.0] * 2 + [2.0] * 30  # includes a stop clipped at v = 0
    first = env.reset(11)
    assert (first.ego.s, first.ego.v, first.ego.a, first.time) == (env.config.geometry.stop_line_s(), 0.0, 0.0, 0.0)
    previous, steps = first.ego, []
    for k, a in enumerate(actions):
        steps.append(env.step(a))
        observation, _, done, _ = steps[-1]
        ego = observation.ego
        v = min(max(previous.v + a * DT, 0.0), 13.88)
        assert ego.v == pytest.approx(v, abs=1e-9)
        assert ego.a == pytest.approx((v - previous.v) / DT, abs=1e-9)
        assert ego.s - previous.s == pytest.approx(DT * (previous.v + v) / 2, abs=1e-9)  # ballistic update
        assert observation.time == pytest.approx((k + 1) * DT)
        if ego.s <= path.length:  # SUMO's front bumper sits on the planner's path at arc length s
            x, y, _ = path.pose(ego.s)
            assert math.dist(libsumo.vehicle.getPosition(EGO_ID), (x, y)) < 0.01
        previous = ego
        if done:
            break
    if density == 0.0:  # empty road: it crosses, at the first step with s >= path length
        assert steps[-1][2] and steps[-1][3]["success"]
        assert steps[-1][0].ego.s >= path.length > steps[-2][0].ego.s
        assert steps[-1][3]["time_to_cross"] == len(steps) * DT


def footprint(x, y, theta, length=5.0, width=1.8):
    """Corners (4, 2) of a car's rectangle."""
    f = np.array([math.sin(theta), math.cos(theta)]) * length / 2
    r = np.array([math.cos(theta), -math.sin(theta)]) * width / 2
    return np.array([(x, y) + f + r, (x, y) + f - r, (x, y) - f - r, (x, y) - f + r])


def overlap(a, b):
    """Separating-axis test, written independently of the environment's."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            normal = (-edge[1], edge[0])
            if (a @ normal).max() < (b @ normal).min() or (b @ normal).max() < (a @ normal).min():
                return False
    return True


@pytest.mark.parametrize("turn", ["left", "right"])
def test_a_blind_full_throttle_ego_collides_in_some_seeds_and_the_collision_is_reported(turn):
    env = SumoIntersectionEnv(turn=turn, density=0.5)
    outcomes = []
    for seed in range(24):
        _, steps = run(env, seed, [2.0] * 100)
        _, reward, done, info = steps[-1]
        assert done and METRIC_KEYS <= set(info)
        reported_by_sumo = EGO_ID in libsumo.simulation.getCollidingVehiclesIDList()
        contacts = [any(overlap(footprint(*ego[3:6]), footprint(*car[:3])) for car in cars)
                    for _, ego, _, cars, _, _ in env.trace.frames]
        assert not any(contacts[:-1])  # no contact went unreported
        if info["collision"]:
            assert contacts[-1] or reported_by_sumo
            assert reward == Reward()(2.0, collided=True, crossed=False) == -2004.98
            assert not info["success"] and not info["timeout"]
        else:
            assert not contacts[-1] and not reported_by_sumo
            assert info["success"] and reward == Reward()(2.0, collided=False, crossed=True)
        assert all(not s[2] and not s[3]["collision"] for s in steps[:-1])
        outcomes.append(info["collision"])
    assert 0 < sum(outcomes) < len(outcomes)


def test_an_always_braking_ego_times_out():
    env = SumoIntersectionEnv(turn="right", density=0.2)
    assert env.max_steps == 240
    _, steps = run(env, 0, [-4.0] * 300)
    assert len(steps) == 240
    _, reward, done, info = steps[-1]
    assert done and reward == -5.02
    assert {k: info[k] for k in ("collision", "success", "timeout", "time_to_cross")} == {
        "collision": False, "success": False, "timeout": True, "time_to_cross": 60.0}
    assert all(s[0].ego.s == 10.0 and s[0].ego.v == 0.0 for s in steps)
    short = SumoIntersectionEnv(turn="right", density=0.2, timeout=5.0)
    assert len(run(short, 0, [-4.0] * 300)[1]) == 20


def test_observations_are_noisy_centres_of_the_cars_in_sensor_range():
    env = SumoIntersectionEnv(turn="left", density=0.6, sensor_range=80.0)
    first, steps = run(env, 5, [-4.0] * 240)
    assert isinstance(first, Observation) and env.prior() is first
    trace = env.trace
    residuals, unseen = [], 0
    for frame in trace.frames:
        _, _, car_ids, cars, observed_ids, measured = frame
        in_range = [i for i, c in zip(car_ids, cars, strict=True) if math.hypot(c[0], c[1]) <= 80.0]
        assert list(observed_ids) == in_range
        unseen += len(car_ids) - len(in_range)
        true = cars[[car_ids.index(i) for i in observed_ids]]
        np.testing.assert_array_equal(measured[:, 2], true[:, 2])  # heading exact
        residuals.extend(measured[:, [0, 1, 3]] - true[:, [0, 1, 3]])
        on_main_road = np.abs(cars[:, 0]) > env.config.geometry.junction_half + 2.5
        assert set(np.round(cars[on_main_road, 1], 6)) <= {-1.6, 1.6}  # centres on the lane lines
        assert set(np.round(cars[on_main_road, 2], 6)) <= {round(math.pi / 2, 6), round(-math.pi / 2, 6)}
    residuals = np.array(residuals)
    assert unseen > 0 and len(residuals) > 1000
    # Sample std of n > 1000 normals with sigma 0.1: standard error < 0.0023; allow 4 of them.
    np.testing.assert_allclose(residuals.std(axis=0), [0.1, 0.1, 0.1], atol=0.01)
    np.testing.assert_allclose(residuals.mean(axis=0), 0.0, atol=0.012)  # standard error of the mean < 0.0032
    # The centre is 2.5 m behind SUMO's front-bumper position along the heading.
    _, _, car_ids, cars, _, _ = trace.frames[-1]
    for car_id, (x, y, theta, v, _) in zip(car_ids, cars, strict=True):
        fx, fy = libsumo.vehicle.getPosition(car_id)
        assert (fx - x, fy - y) == pytest.approx((2.5 * math.sin(theta), 2.5 * math.cos(theta)), abs=1e-9)
        assert v == libsumo.vehicle.getSpeed(car_id)


def test_the_subscribed_rows_are_the_getters_values_at_every_step():
    """The observation reads every car by a subscription: at every step of a dense episode (cars arriving and
    leaving, the ego inserted and moving), and after a reload, its rows equal the four getters' values exactly."""
    env = SumoIntersectionEnv(turn="left", density=0.8)
    vehicle, seen = libsumo.vehicle, set()
    for seed in (1, 2):
        env.reset(seed)
        for a in [-4.0] * 30 + [2.0] * 60:
            ids = vehicle.getIDList()
            getters = np.array([(*vehicle.getPosition(i), vehicle.getAngle(i), vehicle.getSpeed(i),
                                 vehicle.getAcceleration(i)) for i in ids]).reshape(-1, 5)
            np.testing.assert_array_equal(sumo_rows(vehicle, ids), getters)
            seen.update(ids)
            if env.step(a)[2]:
                break
    assert len(seen) > 20 and EGO_ID in seen


def test_noise_free_sensor_reports_the_true_states():
    env = SumoIntersectionEnv(turn="right", density=0.4, sigma_position=0.0, sigma_speed=0.0)
    run(env, 2, [-4.0] * 10)
    for _, _, car_ids, cars, observed_ids, measured in env.trace.frames:
        np.testing.assert_array_equal(measured, cars[[car_ids.index(i) for i in observed_ids], :4])


def test_every_info_carries_the_metrics_so_far_and_the_last_one_the_episodes():
    env = SumoIntersectionEnv(turn="left", density=0.4)
    _, steps = run(env, 8, WAIT_THEN_GO)
    for k, (_, _, _, info) in enumerate(steps):
        assert METRIC_KEYS <= set(info) and info["time"] == pytest.approx((k + 1) * DT)
    # Recompute the final metrics from the recorded frames with the metric functions.
    scene = [cars[np.hypot(cars[:, 0], cars[:, 1]) <= 100.0] for _, _, _, cars, _, _ in env.trace.frames[1:]]
    final = steps[-1][3]
    expected = episode_metrics(DT, [c[:, 4] for c in scene], [c[:, 3] for c in scene],
                               final["collision"], steps[-1][0].ego.s >= env.path.length, final["timeout"])
    assert {k: final[k] for k in METRIC_KEYS} == expected.as_dict()
    assert env.export()["metrics"] == final


def test_simulate_and_make_env_run_an_episode():
    env = pomdpkit.make_env("tjunction-sumo", turn="right", density=0.2)
    assert isinstance(env, SumoIntersectionEnv) and env.config.turn == "right"

    class LastObservation(pomdpkit.updaters.Updater):
        def initialize(self, prior):
            return prior

        def update(self, belief, action, observation):
            return observation

    policy = pomdpkit.FunctionPolicy(lambda o: 2.0 if o.time >= 1.0 else -4.0, updater=LastObservation())
    history = pomdpkit.simulate(env, policy, max_steps=env.max_steps, seed=1)
    assert history.done and history.final_info["success"]
    assert history.final_info["time_to_cross"] == pytest.approx(history.steps * DT)
    assert history.actions[:4] == [-4.0] * 4 and set(history.actions[4:]) == {2.0}


def test_bad_actions_and_misuse_get_clear_errors():
    env = SumoIntersectionEnv(turn="left", density=0.2)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0.0)
    env.reset(0)
    for bad in (1.0, "fast", None, math.nan):
        with pytest.raises(ValueError, match=r"acceleration in \(-4.0, -2.0, 0.0, 2.0\)"):
            env.step(bad)
    for good in ACCELERATIONS:  # ints and numpy floats are fine
        env.step(np.float64(good))
    env.step(-4)
    other = SumoIntersectionEnv(turn="right", density=0.2)
    other.reset(1)
    with pytest.raises(RuntimeError, match="one simulation per process"):
        env.step(0.0)
    other.step(0.0)
    with pytest.raises(ValueError, match="non-negative integer"):
        other.reset(-1)


def test_configuration_is_validated():
    with pytest.raises(ValueError, match="turn"):
        SumoIntersectionConfig(turn="straight")
    with pytest.raises(ValueError, match="density"):
        SumoIntersectionConfig(density=2.5)
    with pytest.raises(ValueError, match="emergency_decel"):
        SumoIntersectionConfig(drivers={"decel": 5.0, "emergency_decel": 4.5})
    with pytest.raises(TypeError, match="no setting .densty.. Did you mean .density.. Its settings are: turn, density"):
        SumoIntersectionEnv(densty=0.3)
    config = SumoIntersectionConfig(turn="right", drivers={"tau": 1.5})
    assert SumoIntersectionEnv(config, density=0.3).config == SumoIntersectionConfig(
        turn="right", density=0.3, drivers={"tau": 1.5})
