"""Buildings, sight lines and phantom cars, without SUMO: the visibility test, the planning model's observation
behind buildings (compiled and reference alike), the phantoms of the belief and the rules that ignore them."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pomdpkit.compiled_random import stream_from
from pomdpkit.problems.intersection.geometry import OCCLUSION_LAYOUTS, TJunctionGeometry
from pomdpkit.problems.intersection.observation import EgoState, Observation
from pomdpkit.problems.intersection.planning import reference
from pomdpkit.problems.intersection.planning.model import TJunction
from pomdpkit.problems.intersection.planning.phantoms import RESOLUTION, hidden_edge, lane_geometry
from pomdpkit.problems.intersection.planning.state import HEADER, TJunctionState
from pomdpkit.problems.intersection.policies.baselines import StopLineYield, TTCPolicy, creep_limit
from pomdpkit.problems.intersection.visibility import SIGHT_BUILDINGS, car_in_sight, segment_blocked

G = TJunctionGeometry()
LANES = ("eastbound", "westbound")


def lane_car_hidden(problem, s, lane, d):
    """Whether a car on ``lane``'s centre line, ``d`` m upstream of the junction centre, is hidden from the ego."""
    sx, sy, _ = problem.path.pose(s)
    y, direction = lane_geometry(problem, lane)
    return not car_in_sight(float(sx), float(sy), -direction * d, y, direction, 0.0, 2.5, 0.9, problem.sight,
                            SIGHT_BUILDINGS)


def test_layouts_and_their_buildings():
    assert G.buildings("none") == () and G.packed_buildings("none").tolist() == [0.0]
    west, east = G.buildings("corners")
    assert west[:, 0].max() == -2.0 and east[:, 0].min() == G.lane_width + 2.0
    for b in (west, east):
        assert b[:, 1].max() == -G.lane_width - 2.0  # 2 m south of the near lane
        x, y = b[:, 0], b[:, 1]
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0  # counter-clockwise
    assert set(OCCLUSION_LAYOUTS) == {"none", "corners", "tight"}
    with pytest.raises(ValueError, match="occlusion must be one of none, corners, tight"):
        TJunction(occlusion="city")


def test_segments_through_grazing_and_beside_a_building():
    square = np.array([1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0])  # the unit square
    assert segment_blocked(-1.0, 0.5, 2.0, 0.5, square, 0)  # straight through
    assert segment_blocked(0.5, 0.5, 3.0, 3.0, square, 0)  # from inside
    assert not segment_blocked(-1.0, 1.0, 2.0, 1.0, square, 0)  # along the top edge: grazing
    assert not segment_blocked(0.0, 2.0, 2.0, 0.0, square, 0)  # touching the corner (1, 1) only
    assert segment_blocked(0.0, 1.9, 2.0, -0.1, square, 0)  # cutting that corner
    assert not segment_blocked(-1.0, 0.5, -0.1, 0.5, square, 0)  # ends before it
    assert not segment_blocked(-1.0, 0.5, 2.0, 0.5, np.array([0.0]), 0)  # no buildings


@pytest.mark.parametrize("layout", ["corners", "tight"])
@pytest.mark.parametrize("turn", ["left", "right"])
def test_the_view_opens_as_the_ego_moves_up_and_is_whole_before_the_creep_limit(layout, turn):
    problem = TJunction(turn=turn, occlusion=layout)
    stop, limit = problem.stop_line_s, creep_limit(problem)
    edges = [[hidden_edge(problem, stop + ds, lane) for lane in LANES] for ds in np.linspace(0.0, limit - stop, 12)]
    assert all(e is not None for e in edges[0])  # from the stop line both lanes are hidden somewhere
    assert edges[-1] == [None, None]  # from the creep limit it sees both to the sensor range
    for lane in range(2):  # the hidden stretch only recedes
        seen = [math.inf if e[lane] is None else e[lane] for e in edges]
        assert seen == sorted(seen)
    if layout == "corners":  # the numbers in geometry.OCCLUSION_LAYOUTS' docstring
        assert hidden_edge(problem, stop, "eastbound") == pytest.approx(18.0, abs=0.05)
        assert hidden_edge(problem, stop, "westbound") == pytest.approx(30.8, abs=0.05)


@settings(max_examples=150, deadline=None)
@given(turn=st.sampled_from(["left", "right"]), layout=st.sampled_from(["corners", "tight"]),
       ds=st.floats(0.0, 3.0), lane=st.sampled_from(LANES), d=st.floats(0.0, 99.0))
def test_the_belief_never_holds_the_road_free_where_the_ego_cannot_see(turn, layout, ds, lane, d):
    """Any car hidden on a lane is at least as far upstream as that lane's phantom (up to the bisection's
    resolution), and the phantom itself is hidden from the ego and heads for the junction."""
    problem = TJunction(turn=turn, occlusion=layout)
    s = problem.stop_line_s + ds
    belief = problem.default_updater().initialize(Observation(EgoState(s, 0.0), (), np.zeros((0, 4))))
    mean = belief.mean()
    y, direction = lane_geometry(problem, lane)
    phantoms = [m for m, i in zip(mean, belief.ids, strict=True) if i == ("phantom", lane)]
    assert belief.phantoms.sum() == len(belief.ids)  # nothing observed: only phantoms
    if lane_car_hidden(problem, s, lane, d) and d * d + y * y <= problem.sensor_range**2:
        assert len(phantoms) == 1
        assert -direction * phantoms[0][0] <= d + 1e-9
    if phantoms:
        x, vx = phantoms[0][0], phantoms[0][1]
        assert lane_car_hidden(problem, s, lane, -direction * x)
        assert not lane_car_hidden(problem, s, lane, max(-direction * x - RESOLUTION, 0.0))
        assert vx == pytest.approx(direction * problem.phantom_speed) and phantoms[0][3] == y


def test_the_model_does_not_observe_a_car_behind_a_building():
    """A car 40 m upstream on the near lane: hidden from the stop line behind ``corners``, seen in the open and
    once the ego's front is 1.2 m past the line; the compiled step, the reference and the compiled model's
    observation agree."""
    car = [-40.0, 12.0, 0.0, G.eastbound_y, 0.0, 0.0]
    for layout, ds, expected in (("corners", 0.0, False), ("none", 0.0, True), ("corners", 1.2, True)):
        for use_kernels in (True, False):
            problem = TJunction(occlusion=layout, use_kernels=use_kernels)
            state = TJunctionState.build(EgoState(problem.stop_line_s + ds, 0.0), np.array([car]), [0])
            assert (problem.noiseless_observation(state).ids == (0,)) is expected
            step = problem.step(state, 0.0, np.random.default_rng(1))
            assert (step.observation.ids == (0,)) is expected
        compiled = TJunction(occlusion=layout).compiled_model()
        observed = compiled.observe(state.vector, 2, stream_from(np.random.default_rng(2)), compiled.data)
        assert bool(observed[0]) is expected
        if not expected:
            rest = np.array([0.0, 0.0, 0.0, 0.0])
            assert compiled.observation_log_likelihood(rest, 2, state.vector, compiled.data) > -np.inf


def test_compiled_and_reference_observe_the_same_cars_behind_buildings():
    rng = np.random.default_rng(4)
    fast, plain = TJunction(occlusion="corners"), TJunction(occlusion="corners", use_kernels=False)
    agreed = hidden = 0
    for _ in range(300):
        n = 3
        cars = np.column_stack([rng.uniform(-90, 90, n), rng.choice([-13.0, 13.0], n), np.zeros(n),
                                rng.choice([G.eastbound_y, G.westbound_y], n), np.zeros(n), np.zeros(n)])
        s = fast.stop_line_s + rng.uniform(-1.0, 1.5)
        state = TJunctionState.build(EgoState(s, rng.uniform(0, 2)), cars, [0] * n)
        seed = int(rng.integers(2**32))
        a = fast.step(state, 0.0, np.random.default_rng(seed))
        b = plain.step(state, 0.0, np.random.default_rng(seed))
        np.testing.assert_allclose(a.next_state.vector[HEADER:], b.next_state.vector[HEADER:], atol=1e-9)
        agreed += a.observation.ids == b.observation.ids
        hidden += n - len(a.observation.ids)
    assert agreed == 300 and hidden > 100


def test_ttc_and_the_stop_line_rule_see_only_the_visible_cars_and_the_rule_creeps_to_look():
    problem = TJunction(turn="left", occlusion="corners")
    updater = problem.default_updater()
    belief = updater.initialize(Observation(EgoState(problem.stop_line_s, 0.0), (), np.zeros((0, 4))))
    assert belief.phantoms.tolist() == [True, True]
    assert TTCPolicy(problem).min_ttc(belief) == math.inf
    rule = StopLineYield(planner=None, problem=problem)
    assert rule.min_ttc(belief) == math.inf and rule.min_ttc(belief, phantoms=True) < 2.0
    s, v, limit = problem.stop_line_s, 0.0, creep_limit(problem)
    for _ in range(60):  # creep on the rule alone: at most creep_speed, stopping before the limit
        s, v = reference.advance_ego(s, v, rule.creep(s, v), problem.dt, problem.max_speed)
        assert v <= rule.creep_speed + 1e-9 and s <= limit
    assert v == 0.0 and s > limit - 0.5
    open_problem = TJunction(turn="left")
    assert open_problem.default_updater().initialize(
        Observation(EgoState(open_problem.stop_line_s, 0.0), (), np.zeros((0, 4)))).ids == ()
    assert reference.seen(open_problem, 10.0, np.zeros((2, 6)), np.array([True, False])).tolist() == [True, False]
