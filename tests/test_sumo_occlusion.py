"""Buildings in the real SUMO world: hand-made scenes (a car behind a building is unseen, seen once the ego moves
up), the occluded belief on real traffic, and the open junction reproducing the records of before buildings."""

import math

import numpy as np
import pytest

from pomdpkit.experiment.runner import plan_tasks
from pomdpkit.problems.intersection.experiments import definitions
from pomdpkit.problems.intersection.experiments.render import sight_lines
from pomdpkit.problems.intersection.planning.model import TJunction
from pomdpkit.problems.intersection.planning.phantoms import RESOLUTION, lane_geometry
from pomdpkit.problems.intersection.sumo.env import SumoIntersectionEnv

libsumo = pytest.importorskip("libsumo")
pytestmark = pytest.mark.sumo


def park(car_id: str, route: str, front_x: float) -> None:
    """Insert a car standing still on ``route`` (eastbound or westbound) with its front bumper at x = front_x."""
    edge = "W2C" if route == "eastbound" else "E2C"
    length = libsumo.lane.getLength(f"{edge}_0")
    x0 = libsumo.lane.getShape(f"{edge}_0")[0][0]
    libsumo.vehicle.add(car_id, route, typeID="car", depart="now", departPos=str(abs(front_x - x0)),
                        departSpeed="0")
    libsumo.vehicle.setSpeedMode(car_id, 0)
    libsumo.vehicle.setSpeed(car_id, 0.0)
    assert 0 < abs(front_x - x0) < length


def creep_scene(layout: str, turn: str = "left"):
    """Two parked cars, 40 m up the near lane and 50 m up the far one; the ego creeps from the stop line at
    1 m/s. Returns [(ego front past the stop line (m), observed ids)] per step, and the environment."""
    env = SumoIntersectionEnv(turn=turn, density=0.0, occlusion=layout, sigma_position=0.0, sigma_speed=0.0)
    env.reset(0)
    park("near", "eastbound", -40.0 + 2.5)
    park("far", "westbound", 50.0 - 2.5)
    observation, *_ = env.step(0.0)
    stop = env.config.geometry.stop_line_s()
    seen = [(observation.ego.s - stop, observation.ids)]
    for a in [2.0, 2.0] + [0.0] * 6 + [-4.0] + [0.0] * 2:
        observation, *_ = env.step(a)
        seen.append((observation.ego.s - stop, observation.ids))
    return seen, env


def test_a_car_behind_a_building_is_unseen_from_the_stop_line_and_seen_once_the_ego_moves_up():
    seen, env = creep_scene("corners")
    centres = {i: c for i, c in zip(env.trace.frames[1][2], env.trace.frames[1][3], strict=True)}
    assert centres["near"][:2] == pytest.approx((-40.0, -1.6), abs=1e-6)  # parked where intended
    assert centres["far"][:2] == pytest.approx((50.0, 1.6), abs=1e-6)
    assert seen[0] == (0.0, ())  # neither from the stop line
    for ahead, ids in seen:
        # geometry: behind corners the near lane opens to 40 m between 0.5 and 1.0 m past the line, the far one
        # to 50 m between 0.5 and 1.0 m; all of it by 1.2 m (test_occlusion checks the edges themselves)
        if ahead <= 0.5:
            assert ids == ()
        if ahead >= 1.2:
            assert set(ids) == {"near", "far"}
    assert max(ahead for ahead, _ in seen) >= 1.2
    open_seen, open_env = creep_scene("none")
    assert all(set(ids) == {"near", "far"} for _, ids in open_seen)  # the open junction shows both throughout
    # The export carries the buildings; the sight lines past their corners fall away once the ego has moved up.
    data, open_data = env.export(), open_env.export()
    assert [np.array(b).shape for b in data["buildings"]] == [(4, 2), (4, 2)] and open_data["buildings"] == []
    assert len(sight_lines(data, 0)) == 2 and sight_lines(data, len(data["time"]) - 1) == []
    (sx, sy), (ex, ey) = sight_lines(data, 0)[0]
    assert (sx, sy) == pytest.approx((1.6, -6.4), abs=1e-3) and ex < sx  # from the front bumper, westwards
    assert sight_lines(open_data, 0) == []


def test_the_model_and_the_sumo_world_agree_on_what_is_hidden():
    """The planning model's noiseless observation of the SUMO scene's true states sees the same cars."""
    from pomdpkit.problems.intersection.observation import EgoState
    from pomdpkit.problems.intersection.planning.state import TJunctionState

    _, env = creep_scene("corners")
    problem = TJunction(turn="left", occlusion="corners")
    agreed = 0
    for frame in env.trace.frames[1:]:
        _, ego, car_ids, cars, observed, _ = frame
        speeds = np.zeros(len(cars))  # parked: heading from the velocity would be north; give them the lane's
        physical = np.column_stack([cars[:, 0], 1e-9 * np.sin(cars[:, 2]), speeds, cars[:, 1],
                                    1e-9 * np.cos(cars[:, 2]), speeds])
        state = TJunctionState.build(EgoState(ego[0], ego[1]), physical, [0] * len(cars), ids=car_ids)
        assert problem.noiseless_observation(state).ids == tuple(observed)
        agreed += 1
    assert agreed == len(env.trace.frames) - 1


def test_on_real_traffic_the_belief_holds_a_phantom_before_every_hidden_car():
    """TTC's belief (the limited view) through an occluded episode at density 0.6, the ego waiting then
    creeping: every approaching car within range that SUMO has and the ego cannot see is at least as far up its
    lane as the phantom there."""
    problem = TJunction(turn="left", occlusion="corners")
    env = SumoIntersectionEnv(turn="left", density=0.6, occlusion="corners")
    updater = problem.default_updater()
    belief = updater.initialize(env.reset(7))
    hidden_cars = 0
    for a in [0.0] * 40 + [2.0, 2.0] + [0.0] * 3 + [-4.0] + [0.0] * 20:
        frame = env.trace.frames[-1]
        _, _, car_ids, cars, observed, _ = frame
        phantoms = {i[1]: -lane_geometry(problem, i[1])[1] * m[0]
                    for i, m, phantom in zip(belief.ids, belief.mean(), belief.phantoms, strict=True) if phantom}
        for car_id, (x, y, *_rest) in zip(car_ids, cars, strict=True):
            lane = "eastbound" if y < 0 else "westbound"
            upstream = -lane_geometry(problem, lane)[1] * x
            if car_id in observed or upstream < 0 or math.hypot(x, y) > problem.sensor_range:
                continue
            hidden_cars += 1
            assert lane in phantoms and phantoms[lane] <= upstream + RESOLUTION
        observation, _, done, _ = env.step(a)
        if done:
            break
        belief = updater.update(belief, a, observation)
    assert hidden_cars > 20


# Records of main before buildings existed (commit fd227f1): the tables experiment's TTC and random cells at
# seed 0, three episodes per turn: (policy, turn, episode, success, time to cross, braking time, waiting time,
# steps, discounted return); none collided, every failure timed out.
BEFORE_BUILDINGS = [
    ("ttc", "right", 0, True, 5.5, 0.0, 0.0, 22, -33.32989629180705),
    ("ttc", "right", 1, True, 5.5, 0.0, 0.0, 22, -33.32989629180705),
    ("ttc", "right", 2, True, 6.25, 1.0, 0.0, 25, -42.81019483318806),
    ("random", "right", 0, False, 60.0, 20.75, 8.0, 240, -99.8895760099536),
    ("random", "right", 1, False, 60.0, 23.5, 12.0, 240, -99.94691490550824),
    ("random", "right", 2, False, 60.0, 23.75, 21.25, 240, -99.94879317778707),
    ("ttc", "left", 0, True, 8.5, 0.5, 0.0, 34, -63.871117331496876),
    ("ttc", "left", 1, True, 6.0, 0.0, 0.0, 24, -39.79220640335586),
    ("ttc", "left", 2, True, 9.25, 1.75, 0.0, 37, -68.99547422209213),
    ("random", "left", 0, False, 60.0, 48.25, 55.25, 240, -99.96306540185985),
    ("random", "left", 1, False, 60.0, 46.75, 24.5, 240, -99.94740930073262),
    ("random", "left", 2, False, 60.0, 48.5, 54.0, 240, -100.00976983396579),
]


@pytest.mark.parametrize("explicit", [False, True])
def test_the_open_junction_reproduces_the_records_of_before_buildings(explicit):
    experiment = definitions.EXPERIMENTS["tables"]
    cells = [c for c in experiment.cells if c["policy"] in ("ttc", "random")]
    overrides = {"problem": {"occlusion": "none"}, "env": {"occlusion": "none"}} if explicit else {}
    config = definitions.experiment_config(experiment, 0, overrides)
    if explicit:  # the open junction's settings are left out, so a results file of before still resumes
        assert config["effective"] == definitions.experiment_config(experiment, 0, {})["effective"]
    got = []
    for task in plan_tasks(cells, 3, 0, seed_by=experiment.seed_by):
        r = definitions.run_task(config, task)
        assert r["collision"] is False and r["timeout"] is (not r["success"])
        got.append((task.params["policy"], task.params["turn"], task.episode, r["success"], r["time_to_cross"],
                    r["braking_time"], r["waiting_time"], r["steps"], r["discounted_return"]))
    assert got == BEFORE_BUILDINGS
