"""The TTC baseline (hand-made scenes, the compiled rule against the plain one) and the POMCP-DPW planner."""

import math

import numpy as np
import pytest

from pomdpkit.problems.intersection import (
    IDMParameters,
    TJunction,
    TJunctionState,
    TTCPolicy,
    TTCRolloutEstimator,
    TTCRolloutPolicy,
    YieldingRolloutEstimator,
    improved_planner,
    paper_planner,
)
from pomdpkit.problems.intersection.planning import kernels as K
from pomdpkit.problems.intersection.planning import reference as ref
from pomdpkit.problems.intersection.planning.scenes import certain_collision, scene_belief
from pomdpkit.problems.intersection.planning.scenes import scene_state as state
from pomdpkit.problems.intersection.planning.state import (
    CROSSED,
    RUNNING,
    STATUS,
    TRANSITION_NOISE,
)
from pomdpkit.problems.intersection.policies import kernels as PK
from pomdpkit.problems.intersection.policies import leaf_kernels as PL
from pomdpkit.problems.intersection.policies.baselines import (
    nearest_action,
    same_episode_thresholds,
    time_to_collision,
)

PROBLEM = TJunction(turn="left")
EAST, WEST = math.pi / 2, -math.pi / 2


def test_time_to_collision_on_hand_made_scenes():
    # the ego waits at x = 1.6; the front bumper of a car is half a car (2.5 m) ahead of its centre
    ttc = time_to_collision(1.6, 0.0, [-28.4, 31.6, 30.0, -30.0, 1.6 - 2.0], [10.0, -15.0, 12.0, 0.0, 5.0], 5.0)
    np.testing.assert_allclose(ttc[:2], [27.5 / 10.0, 27.5 / 15.0])  # approaching from the west / east
    assert ttc[2] == math.inf and ttc[3] == math.inf  # receding, stopped
    assert ttc[4] == 0.0  # already across the line and closing
    # relative to a moving ego: closing speed is the difference of the x velocities
    assert time_to_collision(0.0, 2.0, [20.0], [-8.0], 5.0)[0] == pytest.approx(17.5 / 10.0)


def test_compiled_ttc_matches_the_plain_rule_on_random_scenes():
    rule = TTCRolloutPolicy(PROBLEM)
    model = PROBLEM._model_vector
    policy = PK.pack_policy(4.5, PROBLEM.stop_line_s, 2.0, 13.88, 4.0)
    rng = np.random.default_rng(3)
    for _ in range(500):
        n = int(rng.integers(0, 6))
        cars = np.column_stack([rng.uniform(-120, 120, n), rng.normal(0, 10, n), np.zeros(n),
                                rng.choice([-1.6, 1.6], n), np.zeros(n), np.zeros(n)])
        s = state(ego_s=float(rng.choice([10.0, rng.uniform(0, 40)])), ego_v=float(rng.choice([0.0, 3.0])),
                  cars=cars)
        assert PK.min_time_to_collision(s.vector, model) == pytest.approx(rule.min_ttc(s), abs=1e-12)
        assert K.ACCELERATION_VALUES == 16
        assert model[K.ACCELERATION_VALUES + PK.ttc_action(s.vector, model, policy)] == rule.action(s, rng)


def test_idm_crossing_phase_is_quantized_to_the_nearest_action():
    idm = IDMParameters()
    assert idm.acceleration(0.0) == 2.0
    assert nearest_action(idm.acceleration(10.0)) == 2.0  # 2 (1 - (10 / 13.88)^4) = 1.46
    assert nearest_action(idm.acceleration(12.0)) == 0.0  # 0.88
    assert nearest_action(-3.0) == -4.0 and nearest_action(-1.0) == -2.0  # ties go to the lower action


def test_the_estimator_is_the_discounted_return_of_the_plain_ttc_rollout():
    estimator = TTCRolloutEstimator(PROBLEM)
    rule = TTCRolloutPolicy(PROBLEM)
    reference_problem = TJunction(turn="left", use_kernels=False)
    rng = np.random.default_rng(0)
    for trial in range(30):
        start = PROBLEM.initial_state().sample(rng)
        depth = int(rng.integers(1, 16))
        value = estimator(start, depth, np.random.default_rng(trial))
        noise = np.random.default_rng(trial).standard_normal((depth, start.n_cars, TRANSITION_NOISE))
        total, weight, s = 0.0, 1.0, start
        for t in range(depth):
            if PROBLEM.is_terminal(s):
                break
            vector, reward = ref.reference_transition(reference_problem, s.vector, rule.action(s), noise[t])
            s = TJunctionState(vector, s.ids)
            total += weight * reward
            weight *= PROBLEM.discount
        assert value == pytest.approx(total, abs=1e-9)
    assert estimator(start, 0, rng) == 0.0


def test_ttc_policy_waits_for_two_consecutive_clear_checks_then_keeps_crossing():
    policy = TTCPolicy(PROBLEM)
    clear = scene_belief(PROBLEM, state(cars=[[-80.0, 10.0, 0, -1.6, 0, 0]]))  # TTC = 7.9 s
    busy = scene_belief(PROBLEM, state(cars=[[-30.0, 10.0, 0, -1.6, 0, 0]]))  # TTC = 2.9 s
    assert policy.action(clear) == 0.0 and not policy.crossing  # one check is not enough
    assert policy.action(busy) == 0.0  # the count restarts
    assert policy.action(clear) == 0.0
    action, info = policy.action_info(clear)
    assert action == 2.0 and info["crossing"] and info["ttc"] == pytest.approx((81.6 - 2.5) / 10)
    assert policy.action(busy) == 2.0  # once crossing, it goes on
    policy.reset()
    assert policy.action(busy) == 0.0 and not policy.crossing


def test_ttc_rule_on_states_holds_while_a_car_is_close_and_crosses_once_moving():
    rule = TTCRolloutPolicy(PROBLEM, threshold=4.5)
    rng = np.random.default_rng(0)
    assert rule.action(state(cars=[[-30.0, 10.0, 0, -1.6, 0, 0]]), rng) == 0.0
    assert rule.action(state(cars=[[-80.0, 10.0, 0, -1.6, 0, 0]]), rng) == 2.0
    assert rule.action(state(ego_s=10.5, ego_v=1.0, cars=[[-30.0, 10.0, 0, -1.6, 0, 0]]), rng) == 2.0


# --- the planner ------------------------------------------------------------------------------------------------
def run(problem, start, planner, steps, seed=0):
    """Plan and act in the model world from ``start`` (beliefs from the model's own observations)."""
    rng = np.random.default_rng(seed)
    updater = problem.default_updater()
    belief, s, actions = scene_belief(problem, start), start, []
    planner.reset()
    for _ in range(steps):
        action = planner.action(belief)
        step = problem.step(s, action, rng)
        s = step.next_state
        actions.append(action)
        if problem.is_terminal(s):
            break
        belief = updater.update(belief, action, step.observation)
        planner.observe(action, step.observation, belief)
    return s, actions


def test_planner_crosses_an_empty_road_without_waiting():
    problem = TJunction(turn="right")
    final, actions = run(problem, state(), paper_planner(problem, seed=1), steps=40)
    assert final.vector[4] == CROSSED
    assert actions[0] == 2.0 and min(actions) >= 0.0, actions
    assert len(actions) <= 24  # accelerating all the way takes 21 steps on the right turn


def test_planner_waits_for_a_car_that_would_hit_it_then_crosses_behind_it():
    scene = state(cars=[[1.6 - 25.0, 12.0, 0, -1.6, 0, 0]])  # on the near lane, 2.1 s from the ego's line
    planner = paper_planner(PROBLEM, seed=2)
    assert planner.action(scene_belief(PROBLEM, scene)) != 2.0
    final, actions = run(PROBLEM, scene, planner, steps=60, seed=2)
    assert final.vector[4] == CROSSED, (final, actions)  # and did not collide
    assert actions[0] != 2.0, actions


@pytest.mark.parametrize("ego_s, ego_v, car_x", [(13.0, 4.0, -22.0), (14.0, 5.0, -18.0), (15.0, 4.0, -18.0)])
def test_planner_never_picks_an_action_that_collides_with_certainty(ego_s, ego_v, car_x):
    """The ego is entering the near lane with a car coming: braking or holding the speed cannot avoid it.

    Checked on ``improved_planner`` over 150 seeds: none may pick a doomed action. Its search alone does (with c = 20
    against a collision cost of 2000 each alternative is visited about once, and one noisy simulation decides it):
    with ``safety_check=False``, 21, 20 and 23 of seeds 0-149 on the three scenes (1, 4 and 5 of seeds 0-29;
    ``python benchmarks/doomed_picks.py --set safety_check=False``); the safety check (``policies/safety.py``)
    replaces those picks."""
    scene = state(ego_s=ego_s, ego_v=ego_v, cars=[[car_x, 12.0, 0, -1.6, 0, 0]])
    doomed = {a for a in PROBLEM.actions() if certain_collision(PROBLEM, scene, a)}
    assert doomed == {-4.0, -2.0, 0.0}  # the scene is what it claims: only accelerating can escape
    picks = [improved_planner(PROBLEM, seed=seed).action(scene_belief(PROBLEM, scene)) for seed in range(150)]
    assert not any(action in doomed for action in picks), picks



def test_same_episode_thresholds_is_the_interval_where_every_check_comes_out_the_same():
    infos = [{"ttc": 1.5, "checked": True}, {"ttc": 3.2, "checked": True}, {"ttc": 0.4, "checked": False},
             {"ttc": math.nan, "checked": True}, {"ttc": math.inf, "checked": True}]
    assert same_episode_thresholds(infos, 2.0) == (1.5, 3.2)  # 0.4 was not compared; nan > t is False for every t
    assert same_episode_thresholds(infos, 1.5) == (1.5, 3.2)  # ttc > t is False at t = ttc: the low end is in
    assert same_episode_thresholds(infos, 0.1) == (-math.inf, 1.5)
    assert same_episode_thresholds(infos, 4.0) == (3.2, math.inf)
    assert same_episode_thresholds([], 4.5) == (-math.inf, math.inf)
    policy = TTCPolicy(PROBLEM, consecutive_checks=1)
    clear = scene_belief(PROBLEM, state(cars=[[-80.0, 10.0, 0, -1.6, 0, 0]]))  # TTC = 7.9 s
    busy = scene_belief(PROBLEM, state(cars=[[-30.0, 10.0, 0, -1.6, 0, 0]]))  # TTC = 2.9 s
    checked = [policy.action_info(belief)[1]["checked"] for belief in (busy, clear, busy)]
    assert checked == [True, True, False]  # crossing after the clear check: no check, so no threshold, after it


def test_the_compiled_leaves_are_their_rollouts_on_draw_noise_bit_for_bit():
    """``ttc_leaf`` and ``yielding_leaf`` draw their noise as the steps read it: the same numbers as
    ``draw_noise`` from a stream of the same seed, so the same returns as the rollouts on that noise."""
    from pomdpkit.compiled_random import seeded_stream

    ttc = TTCRolloutEstimator(PROBLEM).compiled_leaf
    yielding = YieldingRolloutEstimator(PROBLEM).compiled_leaf
    model = ttc.data[0]
    rng = np.random.default_rng(5)
    returns, full_length = set(), 0
    for trial in range(40):
        state = PROBLEM.initial_state().sample(rng).vector
        depth = int(rng.integers(1, 16))
        drawn = seeded_stream(trial)
        noise = K.draw_noise(state, depth, drawn, model)
        leaf_stream = seeded_stream(trial)
        value = PL.ttc_leaf(state, depth, leaf_stream, ttc.data)
        assert value == PK.ttc_rollout(state, depth, noise, model, ttc.data[1])
        if _ttc_steps(state, noise, model, ttc.data[1]) == depth:  # no terminal before depth: every step drew
            np.testing.assert_array_equal(leaf_stream, drawn)  # the leaf leaves the search's stream as it drew
            full_length += 1
        steps = min(depth, int(yielding.data[2][0]))
        value = PL.yielding_leaf(state, depth, seeded_stream(trial), yielding.data)
        assert value == PK.yielding_rollout(state, steps, noise[:steps], model, yielding.data[1])
        returns.add(value)
    assert len(returns) > 10  # the scenes and depths differ: not a constant
    assert full_length > 10  # the stream's state was checked



def test_a_leaf_whose_scratch_is_too_short_steps_in_buffers_of_its_own():
    """A state longer than the leaf's scratch (more cars than ``LEAF_SCRATCH_CARS``) gets new buffers: the same
    returns as with the scratch, and the scratch's contents never reach a return (a leaf overwrites it)."""
    from pomdpkit.compiled_random import seeded_stream

    ttc = TTCRolloutEstimator(PROBLEM).compiled_leaf
    yielding = YieldingRolloutEstimator(PROBLEM).compiled_leaf
    short = np.zeros((2, 1))
    rng = np.random.default_rng(11)
    for trial in range(10):
        state = PROBLEM.initial_state().sample(rng).vector
        ttc.data[2][:] = np.nan  # left over from nothing: a leaf reads only what it wrote
        value = PL.ttc_leaf(state, 12, seeded_stream(trial), ttc.data)
        assert value == PL.ttc_leaf(state, 12, seeded_stream(trial), (*ttc.data[:2], short))
        value = PL.yielding_leaf(state, 12, seeded_stream(trial), yielding.data)
        assert value == PL.yielding_leaf(state, 12, seeded_stream(trial), (*yielding.data[:3], short))


def _ttc_steps(state, noise, model, policy) -> int:
    """Steps the TTC rollout on ``noise`` takes before a terminal state or the end of the noise."""
    here = state.copy()
    for t in range(noise.shape[0]):
        if here[STATUS] != RUNNING:
            return t
        here = K.transition(here, PK.ttc_action(here, model, policy), noise[t], model)[0]
    return noise.shape[0]
