"""Drivers who react to the ego (``planning/reaction.py``) and the cost of the braking the ego imposes: the compiled
kernel against the plain reference, hand-made scenes, the default model untouched, the courteous planner row."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pomdpkit.problems.intersection import TJunction, TJunctionState
from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS, effective_settings
from pomdpkit.problems.intersection.experiments.rows import PLANNER_ROWS, ROWS, configured_row
from pomdpkit.problems.intersection.experiments.tables import PAIRED, POLICY_NAMES
from pomdpkit.problems.intersection.observation import EgoState
from pomdpkit.problems.intersection.planning import kernels as K
from pomdpkit.problems.intersection.planning import reference as ref
from pomdpkit.problems.intersection.planning.model import _ACTION_INDEX
from pomdpkit.problems.intersection.planning.reaction import DriverReaction
from pomdpkit.problems.intersection.planning.state import COLLIDED, RUNNING, STEP_NOISE, TRANSITION_NOISE
from pomdpkit.problems.intersection.policies.presets import COURTEOUS, CourteousRow, courteous_planner
from pomdpkit.problems.intersection.reward import Reward

COST = Reward(imposed_braking=10.0, comfortable_braking=1.0)
MODELS = {(turn, reacts, cost): TJunction(turn=turn, reaction=True if reacts else None,
                                          reward_model=COST if cost else Reward())
          for turn in ("left", "right") for reacts in (False, True) for cost in (False, True)}


def scene(ego_s, ego_v, cars, turn="right"):
    """A state from rows [x, vx, ax, y, vy, ay], every car CV."""
    cars = np.array(cars, dtype=float).reshape(-1, 6)
    return TJunctionState.build(EgoState(ego_s, ego_v, 0.0), cars, np.zeros(len(cars), dtype=int))


def still(n):
    """Noise of no motion noise and no mode switch (a CV car stays CV)."""
    return np.zeros((n, TRANSITION_NOISE))


def lane_state(rng, n, problem):
    """Cars on (or near) either lane, in and out of the ego's way, the ego anywhere on its path."""
    cars = np.column_stack([rng.uniform(-40, 40, n), rng.normal(0, 8, n), rng.normal(0, 2, n),
                            rng.choice([-1.6, 1.6], n) + rng.normal(0, 0.3, n), rng.normal(0, 0.3, n),
                            rng.normal(0, 0.3, n)])
    return TJunctionState.build(EgoState(rng.uniform(0, problem.path.length), rng.uniform(0, 13.88), 0.0), cars,
                                rng.integers(0, 2, n))


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 6), st.sampled_from(["left", "right"]), st.booleans(),
       st.sampled_from([-4.0, -2.0, 0.0, 2.0]))
def test_the_reactive_kernel_equals_the_reference_given_the_same_noise(seed, n, turn, reacts, action):
    problem = MODELS[turn, reacts, True]
    rng = np.random.default_rng(seed)
    state = lane_state(rng, n, problem)
    noise = rng.standard_normal((n, STEP_NOISE))
    nxt, rows, reward = K.step(state.vector, _ACTION_INDEX[action], noise, problem._model_vector)
    ref_next, ref_rows, in_range, ref_reward = ref.reference_step(problem, state.vector, action, noise)
    np.testing.assert_allclose(nxt, ref_next, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rows, ref_rows[in_range], rtol=0, atol=1e-9)
    assert reward == pytest.approx(ref_reward, rel=1e-12, abs=1e-9)
    assert problem.reward(state, action, TJunctionState(nxt, state.ids)) == pytest.approx(reward, rel=1e-12,
                                                                                          abs=1e-9)


def test_the_kernel_and_the_reference_both_see_reactions_often_on_random_lane_scenes():
    """The agreement above is not vacuous: a good share of random lane scenes has a car reacting."""
    rng = np.random.default_rng(5)
    reacted = 0
    for _ in range(400):
        state = lane_state(rng, 4, MODELS["left", True, True])
        noise = rng.standard_normal((4, STEP_NOISE))
        off = K.step(state.vector, 2, noise, MODELS["left", False, False]._model_vector)[0]
        on = ref.reference_step(MODELS["left", True, True], state.vector, 0.0, noise)[0]
        reacted += not np.array_equal(off, on)
    assert reacted > 40


def test_the_default_model_packs_no_reaction_and_ignores_an_ego_in_the_way():
    problem = TJunction(turn="right")
    assert problem.reaction is None and not np.any(problem._model_vector[K.REACTION:K.PATH])
    # the ego stopped on the exit lane, a car 25 m behind it at 13 m/s: the car drives on, unchanged
    state = scene(problem.path.length - 1.0, 0.0, [[-7.1, 13.0, 0.0, -1.6, 0.0, 0.0]])
    nxt, reward = K.transition(state.vector, _ACTION_INDEX[0.0], still(1), problem._model_vector)
    F = problem.motion_arrays[0][0]
    np.testing.assert_array_equal(nxt[5:11], F @ state.vector[5:11])
    assert reward == Reward().action_costs[0.0]


def test_a_car_brakes_for_an_ego_stopped_in_its_lane_by_the_idm_at_most_its_hardest_braking():
    problem = MODELS["right", True, True]
    g, dt = problem.geometry, problem.dt
    front_x = problem.path.pose(problem.path.length - 1.0)[0]
    ego_x = float(front_x) - g.car_length / 2  # the ego on the exit lane heading east, its centre
    car = [ego_x - 30.0, 13.0, 0.0, -1.6, 0.0, 0.0]  # 30 m behind centre to centre: a 25 m gap
    state = scene(problem.path.length - 1.0, 0.0, [car])
    nxt, reward = K.transition(state.vector, _ACTION_INDEX[0.0], still(1), problem._model_vector)
    d = DriverReaction()
    desired = d.min_gap + 13.0 * d.headway + 13.0 * 13.0 / (2 * math.sqrt(d.max_acceleration * d.deceleration))
    idm = d.max_acceleration * (1 - (13.0 / d.desired_speed) ** 4 - (desired / 25.0) ** 2)
    assert idm < -d.max_deceleration  # so the car brakes at its hardest
    a = -d.max_deceleration
    assert nxt[5 + 1] == pytest.approx(13.0 + a * dt, abs=1e-12)
    assert nxt[5] == pytest.approx(car[0] + 13.0 * dt + a * dt * dt / 2, abs=1e-12)
    assert nxt[5 + 2] == pytest.approx(a, abs=1e-12)
    assert nxt[5 + 3] == -1.6  # across its lane it moves as before
    cost = COST.imposed_braking * (d.max_deceleration - COST.comfortable_braking) * dt
    assert reward == pytest.approx(Reward().action_costs[0.0] - cost, abs=1e-12)


def test_a_reacting_car_stops_behind_the_stopped_ego_where_an_ignoring_one_runs_into_it():
    ego_s = MODELS["right", True, False].path.length - 1.0
    ego_rear = float(MODELS["right", True, False].path.pose(ego_s)[0]) - 5.0  # the ego heads east
    car = [ego_rear - 60.0, 13.88, 0.0, -1.6, 0.0, 0.0]
    final = {}
    for reacts in (True, False):
        problem, vector = MODELS["right", reacts, False], scene(ego_s, 0.0, [car]).vector
        for _ in range(80):
            vector, _ = K.transition(vector, _ACTION_INDEX[0.0], still(1), problem._model_vector)
            if vector[4] != RUNNING:
                break
        final[reacts] = vector
    assert final[False][4] == COLLIDED and final[False][5 + 1] == 13.88  # it hit the ego at full speed
    reacted = final[True]
    assert reacted[4] == RUNNING and reacted[5 + 1] == 0.0  # stopped, no collision
    assert 0.0 < ego_rear - (reacted[5] + 2.5) < DriverReaction().min_gap + 1.0  # its front bumper short of the ego


@pytest.mark.parametrize("turn, lane_y, direction, just_past, reacts", [
    ("left", 1.6, -1.0, True, True),  # the left turn crosses the far lane: its cars yield to an ego in the junction
    ("left", -1.6, 1.0, True, True),
    ("left", 1.6, -1.0, False, False),  # on the stop line the ego is not in the junction: nobody yields
    ("right", -1.6, 1.0, True, True),
    ("right", 1.6, -1.0, True, False),  # the right turn never reaches the far lane
])
def test_cars_yield_to_an_ego_inside_their_conflict_zone_only(turn, lane_y, direction, just_past, reacts):
    problem = MODELS[turn, True, False]
    s = problem.stop_line_s + (0.5 if just_past else 0.0)
    car = [-direction * 25.0, direction * 12.0, 0.0, lane_y, 0.0, 0.0]  # 25 m before the junction's centre
    nxt, _ = K.transition(scene(s, 0.0, [car], turn).vector, _ACTION_INDEX[0.0], still(1), problem._model_vector)
    assert bool(abs(nxt[5 + 1]) < 12.0) is reacts
    ref_next, _ = ref.reference_transition(problem, scene(s, 0.0, [car], turn).vector, 0.0, still(1))
    np.testing.assert_allclose(nxt, ref_next, rtol=0, atol=1e-12)


def test_a_car_that_has_passed_the_ego_does_not_react():
    problem = MODELS["right", True, True]
    ego_s = problem.path.length - 1.0
    front_x = float(problem.path.pose(ego_s)[0])
    car = [front_x + 10.0, 5.0, 0.0, -1.6, 0.0, 0.0]  # ahead of the ego on the same lane
    nxt, reward = K.transition(scene(ego_s, 0.0, [car]).vector, _ACTION_INDEX[0.0], still(1), problem._model_vector)
    assert nxt[5 + 1] == 5.0 and reward == Reward().action_costs[0.0]


def test_the_cost_alone_charges_the_braking_a_car_would_need_without_making_it_brake():
    problem = MODELS["right", False, True]
    ego_s = problem.path.length - 1.0
    front_x = float(problem.path.pose(ego_s)[0])
    state = scene(ego_s, 0.0, [[front_x - 2.5 - 30.0, 13.0, 0.0, -1.6, 0.0, 0.0]])
    nxt, reward = K.transition(state.vector, _ACTION_INDEX[0.0], still(1), problem._model_vector)
    assert nxt[5 + 1] == 13.0 and reward < Reward().action_costs[0.0]


def test_bad_reaction_and_cost_settings_are_refused_in_one_line():
    with pytest.raises(ValueError, match="reaction must be None, True, a DriverReaction or a mapping"):
        TJunction(reaction="yes")
    with pytest.raises(ValueError, match="imposed_braking"):
        Reward(imposed_braking=-1.0)
    with pytest.raises(ValueError, match="max_deceleration"):
        DriverReaction(max_deceleration=0.0)
    assert TJunction(reaction={"headway": 1.5}).reaction == DriverReaction(headway=1.5)


def test_the_courteous_row_is_a_planner_row_of_the_tables_and_the_density_sweep():
    assert ROWS["courteous"] is COURTEOUS and "courteous" in PLANNER_ROWS and "courteous" in POLICY_NAMES
    assert PAIRED["courteous"] == ("ttc", "pomcp-improved", "pomcp")
    for name in ("tables", "density"):
        cells = EXPERIMENTS[name].cells
        assert {c["turn"] for c in cells if c["policy"] == "courteous"} == {"left", "right"}
    assert {c["density"] for c in EXPERIMENTS["density"].cells if c["policy"] == "courteous"} >= {0.5, 0.7, 0.9}
    effective = effective_settings(EXPERIMENTS["tables"], {})
    assert effective["courteous"]["imposed_braking"] == COURTEOUS.imposed_braking
    assert effective["courteous"]["reaction"]["kind"] == "DriverReaction"


def test_the_courteous_planner_plans_with_reacting_drivers_and_the_cost_and_its_settings_set():
    row = configured_row({"policy": "courteous", "turn": "right", "density": 0.9},
                         {"courteous": {"imposed_braking": 7.0, "reaction": {"headway": 1.5}}})
    assert isinstance(row, CourteousRow) and row.imposed_braking == 7.0 and row.reaction.headway == 1.5
    planner = row.build(TJunction(turn="right"), seed=0)
    problem = planner.problem
    assert problem.reaction == DriverReaction(headway=1.5) and problem.reward_model.imposed_braking == 7.0
    assert row.stop_line_threshold is None
    other = courteous_planner(TJunction(turn="left"), seed=1, comfortable_braking=0.5)
    assert other.problem.reward_model.comfortable_braking == 0.5 and other.problem.reaction == COURTEOUS.reaction
    # the leaf estimator is bound to the reacting model too: its rollouts step reacting drivers
    assert np.array_equal(other.solver.rollout.compiled_leaf.data[0], other.problem._model_vector)


@pytest.mark.parametrize("turn", ["left", "right"])
def test_the_searchs_drawn_step_reacts_exactly_as_the_transition_on_drawn_noise(turn):
    """The reaction runs in the compiled search's step too (``search_kernels.search_step`` through
    ``transition_drawn``): the same state and reward bit for bit as ``transition_into`` on ``draw_noise``'s numbers
    from a stream of the same seed, and on many scenes not the step of drivers who ignore the ego."""
    from pomdpkit.compiled_random import seeded_stream
    from pomdpkit.problems.intersection.planning import search_kernels as S

    on, off = MODELS[turn, True, True]._model_vector, MODELS[turn, False, False]._model_vector
    rng = np.random.default_rng(17)
    reacted = 0
    for trial in range(300):
        state = lane_state(rng, 4, MODELS[turn, True, True]).vector
        action = int(rng.integers(4))
        expected = np.empty_like(state)
        reward = K.transition_into(state, action, K.draw_noise(state, 1, seeded_stream(trial), on)[0], on, expected)
        drawn, ignoring = np.empty_like(state), np.empty_like(state)
        assert S.search_step(state, action, seeded_stream(trial), (on,), drawn)[0] == reward
        np.testing.assert_array_equal(drawn, expected)
        S.search_step(state, action, seeded_stream(trial), (off,), ignoring)
        reacted += not np.array_equal(drawn, ignoring)
    assert reacted > 30


@pytest.mark.parametrize("turn", ["left", "right"])
def test_kernels_compiled_without_the_reaction_give_the_same_numbers_when_it_is_off(turn):
    """``search_step_ignoring``, ``ttc_leaf_ignoring`` and ``yielding_leaf_ignoring`` (picked for a model whose
    reaction block is off) are the general kernels with the reaction's code left out: on that model they return the
    same values and states bit for bit from streams of the same seed; the general ones are picked where the
    drivers react or their braking costs."""
    from pomdpkit.compiled_random import seeded_stream
    from pomdpkit.problems.intersection import TTCRolloutEstimator, YieldingRolloutEstimator
    from pomdpkit.problems.intersection.planning import search_kernels as S
    from pomdpkit.problems.intersection.policies import leaf_kernels as PL

    off, on = MODELS[turn, False, False], MODELS[turn, True, True]
    assert not K.reacts(off._model_vector) and K.reacts(on._model_vector)
    assert K.reacts(MODELS[turn, False, True]._model_vector)  # the cost alone needs the reaction's code too
    assert off.compiled_model().step is S.search_step_ignoring and on.compiled_model().step is S.search_step
    ttc, yielding = TTCRolloutEstimator(off).compiled_leaf, YieldingRolloutEstimator(off).compiled_leaf
    assert ttc.estimate is PL.ttc_leaf_ignoring and yielding.estimate is PL.yielding_leaf_ignoring
    assert TTCRolloutEstimator(on).compiled_leaf.estimate is PL.ttc_leaf
    assert YieldingRolloutEstimator(on).compiled_leaf.estimate is PL.yielding_leaf
    rng = np.random.default_rng(23)
    for trial in range(200):
        state = lane_state(rng, 4, off).vector
        action, depth = int(rng.integers(4)), int(rng.integers(1, 16))
        general, ignoring = np.empty_like(state), np.empty_like(state)
        assert (S.search_step(state, action, seeded_stream(trial), (off._model_vector,), general)
                == S.search_step_ignoring(state, action, seeded_stream(trial), (off._model_vector,), ignoring))
        np.testing.assert_array_equal(general, ignoring)
        for kernel, leaf in ((PL.ttc_leaf, ttc), (PL.yielding_leaf, yielding)):
            assert (kernel(state, depth, seeded_stream(trial), leaf.data)
                    == leaf.estimate(state, depth, seeded_stream(trial), leaf.data))
    with pytest.raises(ValueError, match="'ttc' or 'yielding'"):
        PL.leaf_kernel("random", off._model_vector)
