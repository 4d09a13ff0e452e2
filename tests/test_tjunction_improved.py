"""The planner beyond the paper: the yielding rollout rule, its estimator with the free-road tail, the stop-line
yield rule and ``improved_planner`` on hand-made scenes in the planning model."""

import math

import numpy as np
import pytest

from pomdpkit.problems.intersection import (
    TJunction,
    TJunctionState,
    TTCRolloutEstimator,
    YieldingParameters,
    YieldingRolloutEstimator,
    YieldingRolloutPolicy,
    improved_planner,
)
from pomdpkit.problems.intersection.planning import reference as ref
from pomdpkit.problems.intersection.planning.scenes import scene_belief
from pomdpkit.problems.intersection.planning.scenes import scene_state as state
from pomdpkit.problems.intersection.planning.state import COLLIDED, CROSSED, TRANSITION_NOISE
from pomdpkit.problems.intersection.policies import kernels as PK
from pomdpkit.problems.intersection.policies.baselines import IDMParameters, conflicting_lanes, nearest_action

LEFT, RIGHT = TJunction(turn="left"), TJunction(turn="right")
NEAR, FAR = -1.6, 1.6  # lane centre lines: eastbound (near), westbound (far)


def exit_front_x(problem, s):
    return float(problem.path.pose(s)[0])


def test_lanes_in_conflict_with_each_turn():
    assert conflicting_lanes(LEFT) == (True, True)  # crosses the near lane, joins the far one
    assert conflicting_lanes(RIGHT) == (True, False)  # joins the near lane only


def test_path_obstacle_finds_a_stopped_car_on_the_exit_lane_and_ignores_other_lanes():
    rule = YieldingRolloutPolicy(LEFT)
    front = exit_front_x(LEFT, 30.0)  # on the straight exit, heading west along y = 1.6
    assert LEFT.path.pose(30.0)[1] == pytest.approx(FAR)
    rear_bumper = front - 8.67  # the stopped car's rear bumper 8.67 m ahead of the ego's front
    scene = state(30.0, 8.0, [[rear_bumper - 2.5, 0.0, 0, FAR, 0, 0]])
    gap, speed = PK.path_obstacle(scene.vector, rule._model, rule._policy)
    # path points every 1 m; blocked once within the 2 m clearance of the car's centre line: 6.67 -> 7
    assert gap == 7.0 and speed == 0.0
    moving = state(30.0, 8.0, [[rear_bumper - 2.5, -6.0, 0, FAR, 0, 0]])  # heading west too, at 6 m/s
    assert PK.path_obstacle(moving.vector, rule._model, rule._policy) == (7.0, pytest.approx(6.0))
    other_lane = state(30.0, 8.0, [[rear_bumper - 2.5, 0.0, 0, NEAR, 0, 0]])
    assert PK.path_obstacle(other_lane.vector, rule._model, rule._policy) == (math.inf, 0.0)


def test_yielding_rule_waits_on_the_stop_line_commits_past_it_and_follows_a_leader():
    rule = YieldingRolloutPolicy(LEFT)
    close = [[1.6 - 26.0, 12.0, 0, NEAR, 0, 0]]  # TTC (26 - 2.5) / 12 = 2.0 s
    far = [[1.6 - 100.0, 12.0, 0, NEAR, 0, 0]]  # TTC 8.1 s
    assert rule.action(state(cars=close)) == 0.0  # waits at rest on the line
    assert rule.action(state(cars=far)) == 2.0
    assert rule.action(state()) == 2.0  # empty road
    assert rule.action(state(10.3, 1.0, close)) == 2.0  # past the line: committed (the drivers yield to it)
    # behind a stopped car on the exit lane: the IDM brakes, hard when close
    front = exit_front_x(LEFT, 30.0)
    assert rule.action(state(30.0, 8.0, [[front - 10.0 - 2.5, 0.0, 0, FAR, 0, 0]])) == -4.0
    assert rule.action(state(30.0, 8.0, [[front - 60.0, 0.0, 0, FAR, 0, 0]])) == 2.0  # beyond the lookahead


def test_right_turn_rule_ignores_the_far_lane():
    westbound = [[1.6 + 26.0, -12.0, 0, FAR, 0, 0]]  # TTC 2.0 s, on the lane the right turn never touches
    assert YieldingRolloutPolicy(RIGHT).action(state(cars=westbound)) == 2.0
    assert YieldingRolloutPolicy(LEFT).action(state(cars=westbound)) == 0.0


def plain_yielding_return(problem, start, steps, noise):
    """The estimator's definition, spelled out: the rule for ``steps`` steps through the numpy reference model,
    then the quantized free-road IDM alone until the ego crosses."""
    parameters = YieldingParameters()
    rule = YieldingRolloutPolicy(problem, parameters)
    plain = TJunction(turn=problem.turn, use_kernels=False)
    total, weight, s = 0.0, 1.0, start
    for t in range(steps):
        if problem.is_terminal(s):
            return total
        vector, reward = ref.reference_transition(plain, s.vector, rule.action(s), noise[t])
        s = TJunctionState(vector, s.ids)
        total += weight * reward
        weight *= problem.discount
    if problem.is_terminal(s):
        return total
    idm = IDMParameters(parameters.max_acceleration, parameters.desired_speed, parameters.delta)
    ego_s, v, rewards = s.vector[0], s.vector[1], problem.reward_model
    while True:
        a = nearest_action(idm.acceleration(v))
        ego_s, v = ref.advance_ego(ego_s, v, a, problem.dt, problem.max_speed)
        if ego_s >= problem.path.length:
            return total + weight * rewards(a, False, True)
        total += weight * rewards(a, False, False)
        weight *= problem.discount


def test_the_estimator_is_the_rule_rollout_plus_the_free_road_tail():
    rng = np.random.default_rng(0)
    for problem in (LEFT, RIGHT):
        estimator = YieldingRolloutEstimator(problem, rollout_steps=12)
        for trial in range(20):
            start = problem.initial_state().sample(rng)
            depth = int(rng.integers(1, 30))
            value = estimator(start, depth, np.random.default_rng(trial))
            steps = min(depth, 12)
            noise = np.random.default_rng(trial).standard_normal((steps, start.n_cars, TRANSITION_NOISE))
            assert value == pytest.approx(plain_yielding_return(problem, start, steps, noise), abs=1e-9)
    # from rest on an empty road the tail reaches the goal (+100 after 22 more steps)
    empty = YieldingRolloutEstimator(LEFT)(state(), 5, rng)
    assert empty == pytest.approx(plain_yielding_return(LEFT, state(), 5, np.zeros((5, 0, TRANSITION_NOISE))))
    # the paper's estimator, cut at the depth, never sees the goal from here: 15 action costs, no goal
    paper = TTCRolloutEstimator(LEFT)(state(), 15, rng)
    assert paper == pytest.approx(sum(-4.98 * 0.95**k for k in range(15)))
    assert empty > paper + 15.0
    assert YieldingRolloutEstimator(LEFT)(state(), 0, rng) == 0.0


def run(problem, start, planner, steps, seed=0):
    """Plan and act in the model world from ``start`` (beliefs from the model's own observations)."""
    rng = np.random.default_rng(seed)
    updater = problem.default_updater()
    belief, s, actions, infos = scene_belief(problem, start), start, [], []
    planner.reset()
    for _ in range(steps):
        action, info = planner.action_info(belief)
        step = problem.step(s, action, rng)
        s = step.next_state
        actions.append(action)
        infos.append(info)
        if problem.is_terminal(s):
            break
        belief = updater.update(belief, action, step.observation)
        planner.observe(action, step.observation, belief)
    return s, actions, infos


def test_improved_planner_crosses_an_empty_road_at_once():
    final, actions, _ = run(LEFT, state(), improved_planner(LEFT, seed=1), steps=40)
    assert final.vector[4] == CROSSED
    assert actions[0] == 2.0 and min(actions) >= 0.0, actions
    assert len(actions) <= 25  # accelerating all the way takes 23 steps on the left turn


def test_improved_planner_waits_on_the_line_for_a_car_that_would_hit_it_then_crosses():
    scene = state(cars=[[1.6 - 25.0, 12.0, 0, NEAR, 0, 0]])  # 1.9 s from the ego's line
    final, actions, infos = run(LEFT, scene, improved_planner(LEFT, seed=2), steps=50, seed=2)
    assert final.vector[4] == CROSSED, (final, actions)  # and did not collide
    assert actions[0] == 0.0 and infos[0]["held"], (actions, infos[0])  # held by the stop-line rule
    started = actions.index(2.0)
    assert all(a == 0.0 for a in actions[:started])  # waited at rest: never crept over the line


def test_improved_planner_brakes_for_a_stopped_car_in_its_path():
    front = exit_front_x(LEFT, 24.0)  # on the exit, 18.6 m before the path's end ("crossed")
    scene = state(24.0, 8.0, [[front - 12.0 - 2.5, 0.0, 0, FAR, 0, 0]])  # 12 m ahead, stopped on the exit
    planner = improved_planner(LEFT, seed=3)
    assert planner.action(scene_belief(LEFT, scene)) < 0.0
    final, actions, _ = run(LEFT, scene, planner, steps=16, seed=3)
    assert final.vector[4] != COLLIDED, actions
    assert final.vector[1] < 1.0  # it stopped (or nearly) behind the car
