"""Departed cars (``planning/departed.py``): which cars they are, that a step does not depend on them, and that the
compiled search's root states leave them out."""

import attrs
import numpy as np
import pytest

from pomdpkit.imm import IMMState
from pomdpkit.problems.intersection import TJunction, TJunctionState
from pomdpkit.problems.intersection.observation import EgoState
from pomdpkit.problems.intersection.planning import kernels as K
from pomdpkit.problems.intersection.planning.belief import TJunctionBelief
from pomdpkit.problems.intersection.planning.departed import MIN_SPEED, departed_cars, reach
from pomdpkit.problems.intersection.planning.reaction import DriverReaction
from pomdpkit.problems.intersection.planning.state import CAR_FIELDS, HEADER, STEP_NOISE
from pomdpkit.problems.intersection.policies import kernels as PK
from pomdpkit.problems.intersection.policies.rollouts import YieldingParameters

PROBLEMS = {turn: TJunction(turn=turn) for turn in ("left", "right")}
REACTING = {turn: attrs.evolve(p, reaction=DriverReaction(), reward_model=attrs.evolve(p.reward_model,
                                                                                           imposed_braking=100.0))
            for turn, p in PROBLEMS.items()}


def test_the_departure_side_is_where_the_ego_does_not_go():
    """The right turn ends heading east, so departed cars drive west, beyond the ego's westmost centre; the left
    turn the other way."""
    direction, line = PROBLEMS["right"].departure
    assert direction == -1.0 and -8.0 < line < -5.0
    direction, line = PROBLEMS["left"].departure
    assert direction == 1.0 and 7.0 < line < 10.0
    assert 6.5 < reach(PROBLEMS["left"]) < 7.5  # > half a car + 4 m: beyond the yielding rule's 2 m clearance


@pytest.mark.parametrize("turn", ["right", "left"])
def test_departed_cars_are_beyond_the_line_driving_away_in_their_lane(turn):
    p = PROBLEMS[turn]
    direction, line = p.departure
    lane_y = 1.6 if direction < 0 else -1.6
    rows = [  # [x, vx, ax, y, vy, ay], departed?
        ([line + direction * 10, direction * 10, 0, lane_y, 0, 0], True),
        ([line + direction * 0.2, direction * 10, 0, lane_y, 0, 0], False),  # within 3 sigma (0.3 m) of the line
        ([line + direction * 10, direction * (MIN_SPEED - 0.1), 0, lane_y, 0, 0], False),  # too slow
        ([line + direction * 10, -direction * 10, 0, lane_y, 0, 0], False),  # driving towards the junction
        ([line + direction * 10, direction * 10, 0, -lane_y, 0, 0], False),  # the other lane: the ego's exit lane
        ([-line, -direction * 10, 0, -lane_y, 0, 0], False),  # approaching on the other side
    ]
    mean = np.array([r for r, _ in rows], dtype=float)
    covariance = np.tile(np.diag([0.01, 0.01, 1, 0.01, 0.01, 1]), (len(rows), 1, 1))
    np.testing.assert_array_equal(departed_cars(p, mean, covariance), [d for _, d in rows])


@pytest.mark.parametrize("turn", ["right", "left"])
def test_an_uncertain_speed_or_lane_keeps_a_car(turn):
    """Three standard deviations of the speed along x and of y must clear the thresholds too."""
    p = PROBLEMS[turn]
    direction, line = p.departure
    lane_y = 1.6 if direction < 0 else -1.6
    mean = np.array([[line + direction * 10, direction * 4, 0, lane_y, 0, 0]] * 3, dtype=float)
    variances = [[0.01, 0.25, 1, 0.01, 0.01, 1],  # speed 4 >= 2 + 3 * 0.5: departed
                 [0.01, 1.0, 1, 0.01, 0.01, 1],  # speed 4 < 2 + 3 * 1: kept
                 [0.01, 0.01, 1, 0.36, 0.01, 1]]  # |y| 1.6 < 3 * 0.6: perhaps across the centre line, kept
    covariance = np.array([np.diag(v) for v in variances])
    np.testing.assert_array_equal(departed_cars(p, mean, covariance), [True, False, False])


def _scene(rng, turn, n_kept, n_departed):
    """A state with ``n_kept`` cars anywhere near the junction (any velocity, in the ego's way too) and then
    ``n_departed`` departed ones, the ego anywhere on its path."""
    p = PROBLEMS[turn]
    direction, line = p.departure
    kept = np.column_stack([rng.uniform(-30, 30, n_kept), rng.normal(0, 8, n_kept), rng.normal(0, 2, n_kept),
                            rng.choice([-1.6, 1.6], n_kept) + rng.normal(0, 0.3, n_kept), rng.normal(0, 0.5, n_kept),
                            rng.normal(0, 0.5, n_kept)])
    gone = np.column_stack([line + direction * rng.uniform(0.01, 80, n_departed),
                            direction * rng.uniform(MIN_SPEED, 15, n_departed), rng.normal(0, 2, n_departed),
                            -direction * 1.6 + rng.normal(0, 0.3, n_departed), rng.normal(0, 0.5, n_departed),
                            rng.normal(0, 0.5, n_departed)])
    cars, modes = np.vstack([kept, gone]), rng.integers(0, 2, n_kept + n_departed)
    ego = EgoState(rng.uniform(0, p.path.length), rng.uniform(0, 13.88), 0.0)
    return TJunctionState.build(ego, cars, modes).vector


@pytest.mark.parametrize("turn", ["right", "left"])
@pytest.mark.parametrize("reacting", [False, True])
def test_a_step_and_the_rules_do_not_depend_on_departed_cars(turn, reacting):
    """On 3000 random states: a transition without the departed cars (the same noise for the others) gives the
    same ego, time, status, reward and other cars bit for bit, and the TTC and yielding rules the same action."""
    p = (REACTING if reacting else PROBLEMS)[turn]
    model = p._model_vector
    ttc = PK.pack_policy(4.5, p.stop_line_s, 2.0, 13.88, 4.0)
    yielding = YieldingParameters().pack(p)
    rng = np.random.default_rng(7 + reacting)
    hits = 0
    for _ in range(3000):
        n_kept, n_departed = int(rng.integers(0, 5)), int(rng.integers(1, 5))
        state = _scene(rng, turn, n_kept, n_departed)
        kept = state[:HEADER + CAR_FIELDS * n_kept].copy()
        mean = state[HEADER:].reshape(-1, CAR_FIELDS)[:, :6]
        assert departed_cars(p, mean, np.zeros((len(mean), 6, 6)))[n_kept:].all()
        noise = rng.standard_normal((n_kept + n_departed, STEP_NOISE))
        action = int(rng.integers(4))
        full_next, kept_next = np.empty_like(state), np.empty_like(kept)
        full_reward = K.transition_into(state, action, noise, model, full_next)
        kept_reward = K.transition_into(kept, action, noise[:n_kept], model, kept_next)
        assert full_reward == kept_reward
        np.testing.assert_array_equal(full_next[:len(kept)], kept_next)
        hits += full_next[4] == 1  # collided: the kept cars can still hit the ego
        assert PK.ttc_action(state, model, ttc) == PK.ttc_action(kept, model, ttc)
        assert PK.yielding_action(state, model, yielding) == PK.yielding_action(kept, model, yielding)
    assert hits > 0  # the check includes steps where the ego is hit


def _belief(turn):
    """A belief with two approaching cars and two departed ones (tracks 1 and 3)."""
    direction, line = PROBLEMS[turn].departure
    lane = -direction * 1.6
    mean = np.array([[-40.0, 10, 0, -1.6, 0, 0], [line + direction * 20, direction * 12, 0, lane, 0, 0],
                     [40.0, -10, 0, 1.6, 0, 0], [line + direction * 50, direction * 12, 0, lane, 0, 0]])
    covariance = np.tile(np.diag([0.04, 0.04, 0.5, 0.04, 0.04, 0.5]), (4, 1, 1))
    tracks = IMMState.from_gaussian(mean, covariance, (0.6, 0.4), n_models=2)
    return TJunctionBelief(EgoState(PROBLEMS[turn].stop_line_s, 0.0, 0.0), ("a", "b", "c", "d"), tracks)


@pytest.mark.parametrize("turn", ["right", "left"])
def test_the_compiled_search_draws_its_root_states_without_departed_cars(turn):
    belief = _belief(turn)
    dropping = attrs.evolve(PROBLEMS[turn], drop_departed_cars=True)
    roots = dropping.compiled_model().sample_states(belief, 500, np.random.default_rng(0))
    assert roots.shape == (500, HEADER + 2 * CAR_FIELDS)
    expected = belief.sample_vectors(500, np.random.default_rng(0), keep=np.array([0, 2]))
    np.testing.assert_array_equal(roots, expected)
    cars = roots[:, HEADER:].reshape(500, 2, CAR_FIELDS)
    np.testing.assert_allclose(cars[:, :, 0].mean(axis=0), [-40, 40], atol=0.1)  # tracks 0 and 2, in order
    everything = PROBLEMS[turn].compiled_model()  # off by default: every car
    assert everything.sample_states(belief, 10, np.random.default_rng(0)).shape == (10, HEADER + 4 * CAR_FIELDS)


def test_drop_departed_cars_must_be_a_bool():
    with pytest.raises(TypeError, match="drop_departed_cars"):
        TJunction(drop_departed_cars="yes")
