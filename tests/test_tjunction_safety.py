"""The safety check of the T-junction planner's action (``policies/safety.py``): the compiled doomed test against a
plain enumeration on the reference model, what it finds on hand-made scenes, and how ``SafetyCheck`` replaces an
action."""

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pomdpkit.problems.intersection import TJunction
from pomdpkit.problems.intersection.planning.kernels import pack_model
from pomdpkit.problems.intersection.planning.scenes import collides_on_every_continuation, scene_belief
from pomdpkit.problems.intersection.planning.scenes import scene_state as state
from pomdpkit.problems.intersection.policies.safety import SafetyCheck, doomed
from pomdpkit.problems.intersection.reward import ACCELERATIONS

PROBLEM = TJunction(turn="left")
MODEL = pack_model(PROBLEM)


def belief_of(scene):
    return scene_belief(PROBLEM, scene)


def plain_doomed(scene, first, free_steps, horizon):
    """The definition, enumerated on the reference model: every (free steps, then one action held) continuation
    of ``first`` collides within ``horizon`` steps after it."""
    continuations = ((*free, *[held] * (horizon - free_steps))
                     for free in itertools.product(ACCELERATIONS, repeat=free_steps) for held in ACCELERATIONS)
    return collides_on_every_continuation(PROBLEM, scene.vector, ACCELERATIONS[first], continuations)


car = st.tuples(st.floats(-60.0, 60.0), st.floats(0.0, 14.0), st.sampled_from([-1.6, 1.6]))


@settings(max_examples=40, deadline=None)
@given(ego_s=st.floats(8.0, 20.0), ego_v=st.floats(0.0, 6.0), cars=st.lists(car, min_size=1, max_size=3),
       first=st.integers(0, 3))
def test_the_compiled_doomed_test_is_the_plain_enumeration(ego_s, ego_v, cars, first):
    # cars head for the junction: eastbound (y < 0) from the west, westbound from the east
    rows = [[x if y < 0 else -x, v if y < 0 else -v, 0.0, y, 0.0, 0.0] for x, v, y in cars]
    scene = state(ego_s, ego_v, rows)
    assert doomed(scene.vector, first, 2, 10, 4, MODEL) == plain_doomed(scene, first, 2, 10)


@settings(max_examples=40, deadline=None)
@given(cars=st.lists(car, min_size=0, max_size=4))
def test_waiting_on_the_stop_line_is_never_doomed(cars):
    rows = [[x if y < 0 else -x, v if y < 0 else -v, 0.0, y, 0.0, 0.0] for x, v, y in cars]
    scene = state(PROBLEM.stop_line_s, 0.0, rows)
    for hold in (0, 2):  # braking and holding at rest
        assert not doomed(scene.vector, hold, 3, 16, 4, MODEL)


@pytest.mark.parametrize("ego_s, ego_v, car_x", [(13.0, 4.0, -22.0), (14.0, 5.0, -18.0), (15.0, 4.0, -18.0)])
def test_in_the_lane_of_a_coming_car_only_accelerating_escapes(ego_s, ego_v, car_x):
    check = SafetyCheck(None, PROBLEM)
    assert check.doomed_actions(belief_of(state(ego_s, ego_v, [[car_x, 12.0, 0, -1.6, 0, 0]]))) == {-4.0, -2.0, 0.0}


def test_short_of_the_lane_only_accelerating_is_doomed_and_deep_in_it_all_are():
    check = SafetyCheck(None, PROBLEM)
    assert check.doomed_actions(belief_of(state(12.0, 2.0, [[-10.0, 12.0, 0, -1.6, 0, 0]]))) == {2.0}
    assert check.doomed_actions(belief_of(state(13.0, 4.0, [[-8.0, 12.0, 0, -1.6, 0, 0]]))) == set(ACCELERATIONS)


class FixedPlanner:
    """A planner whose search found ``values`` (root action -> (visits, q)) and picked ``action``."""

    solver = None
    updater = None

    def __init__(self, action, values):
        self._action, self._values = action, values

    def action_info(self, belief):
        rows = [{"action": a, "n": n, "q": q} for a, (n, q) in self._values.items()]
        return self._action, {"actions": rows, "queries": 1}


def test_a_doomed_pick_is_replaced_by_the_best_valued_action_that_is_not():
    short_of_the_lane = belief_of(state(12.0, 2.0, [[-10.0, 12.0, 0, -1.6, 0, 0]]))  # only 2.0 is doomed
    values = {-4.0: (1, -300.0), -2.0: (1, -100.0), 0.0: (0, 0.0), 2.0: (5, -50.0)}
    action, info = SafetyCheck(FixedPlanner(2.0, values), PROBLEM).action_info(short_of_the_lane)
    assert (action, info["overridden"], info["queries"]) == (-2.0, 2.0, 1)  # 0.0, unvisited, has no value
    unvisited = {-4.0: (0, 0.0), -2.0: (0, 0.0), 0.0: (0, 0.0), 2.0: (5, -50.0)}
    assert SafetyCheck(FixedPlanner(2.0, unvisited), PROBLEM).action(short_of_the_lane) == 0.0  # the closest
    # an action that is not doomed, or a scene where every action is, keeps the planner's pick
    action, info = SafetyCheck(FixedPlanner(-4.0, values), PROBLEM).action_info(short_of_the_lane)
    assert action == -4.0 and "overridden" not in info
    deep = belief_of(state(13.0, 4.0, [[-8.0, 12.0, 0, -1.6, 0, 0]]))
    assert SafetyCheck(FixedPlanner(0.0, values), PROBLEM).action(deep) == 0.0


def test_bad_continuations_are_refused():
    with pytest.raises(ValueError, match="free_steps"):
        SafetyCheck(None, PROBLEM, free_steps=16, horizon=16)
