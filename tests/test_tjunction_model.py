"""The T-junction generative model: compiled kernels against the numpy reference, kinematics, collisions, noise."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pomdpkit
from pomdpkit.problems.intersection import TJunction, TJunctionState
from pomdpkit.problems.intersection.geometry import footprint, rectangles_overlap
from pomdpkit.problems.intersection.observation import EgoState, Observation
from pomdpkit.problems.intersection.planning import footprint_kernels as FK
from pomdpkit.problems.intersection.planning import kernels as K
from pomdpkit.problems.intersection.planning import reference as ref
from pomdpkit.problems.intersection.planning.state import COLLIDED, CROSSED, RUNNING, STEP_NOISE

PROBLEMS = {turn: TJunction(turn=turn) for turn in ("left", "right")}
REFERENCE = {turn: TJunction(turn=turn, use_kernels=False) for turn in ("left", "right")}


def scene(ego_s=10.0, ego_v=0.0, cars=(), modes=None, turn="left") -> TJunctionState:
    """A state from rows [x, vx, ax, y, vy, ay]."""
    cars = np.array(cars, dtype=float).reshape(-1, 6)
    modes = np.zeros(len(cars), dtype=int) if modes is None else modes
    return TJunctionState.build(EgoState(ego_s, ego_v, 0.0), cars, modes)


def random_state(rng, n, turn):
    """Cars anywhere near the junction (including in the ego's way) with any velocity, the ego anywhere."""
    p = PROBLEMS[turn]
    cars = np.column_stack([rng.uniform(-30, 30, n), rng.normal(0, 8, n), rng.normal(0, 2, n),
                            rng.uniform(-12, 12, n), rng.normal(0, 3, n), rng.normal(0, 1, n)])
    modes = rng.integers(0, 2, n)
    return TJunctionState.build(EgoState(rng.uniform(0, p.path.length), rng.uniform(0, 13.88), 0.0), cars, modes)


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 7), st.sampled_from(["left", "right"]),
       st.sampled_from([-4.0, -2.0, 0.0, 2.0]))
def test_compiled_step_equals_the_numpy_reference_given_the_same_noise(seed, n, turn, action):
    rng = np.random.default_rng(seed)
    state = random_state(rng, n, turn)
    noise = rng.standard_normal((n, STEP_NOISE))
    p = PROBLEMS[turn]
    nxt, rows, reward = K.step(state.vector, pomdpkit.problems.intersection.planning.model._ACTION_INDEX[action], noise,
                               p._model_vector)
    ref_next, ref_rows, in_range, ref_reward = ref.reference_step(p, state.vector, action, noise)
    np.testing.assert_allclose(nxt, ref_next, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rows, ref_rows[in_range], rtol=0, atol=1e-9)
    assert reward == ref_reward


def test_problem_step_is_the_same_with_and_without_kernels_and_reproducible():
    rng = np.random.default_rng(0)
    for turn in ("left", "right"):
        state = PROBLEMS[turn].initial_state().sample(rng)
        for action in (-4.0, -2.0, 0.0, 2.0):
            a = PROBLEMS[turn].step(state, action, np.random.default_rng(11))
            b = REFERENCE[turn].step(state, action, np.random.default_rng(11))
            c = PROBLEMS[turn].step(state, action, np.random.default_rng(11))
            np.testing.assert_allclose(a.next_state.vector, b.next_state.vector, atol=1e-9, rtol=0)
            np.testing.assert_allclose(a.observation.cars, b.observation.cars, atol=1e-9, rtol=0)
            assert a.next_state == c.next_state and a.observation.ids == b.observation.ids
            assert a.reward == b.reward == c.reward


def test_path_pose_kernel_matches_the_geometry():
    for p in PROBLEMS.values():
        for s in np.concatenate([np.linspace(-1, p.path.length + 1, 301), p.path.s]):
            x, y, theta = p.path.pose(s)
            assert K.path_pose(p._model_vector, s) == pytest.approx((float(x), float(y), float(theta)), abs=1e-12)


@given(st.sampled_from(["left", "right"]), st.floats(-2.0, 60.0), st.lists(st.floats(0.0, 5.0), max_size=30),
       st.integers(0, 40))
@settings(max_examples=200, deadline=None)
def test_the_forward_walk_along_the_path_finds_what_bisection_finds(turn, first, steps, behind):
    """``path_frame_from`` (``path_obstacle``'s 1 m steps) gives exactly ``path_frame``'s values from any vertex
    at or before s, walking on as s grows: the same segment, so the same numbers."""
    model = PROBLEMS[turn]._model_vector
    vertex = max(K.path_vertex(model, first) - behind, 0)  # any vertex at or before the first arc length
    for s in np.cumsum([first, *steps]):
        x, y, sin_theta, cos_theta, vertex = K.path_frame_from(model, s, vertex)
        assert (x, y, sin_theta, cos_theta) == K.path_frame(model, s)
        assert vertex == K.path_vertex(model, s)


def test_the_forward_walk_agrees_at_the_vertices_and_beyond_the_ends():
    for p in PROBLEMS.values():
        model = p._model_vector
        for s in [*p.path.s, -1.0, p.path.length + 1.0]:
            assert K.path_frame_from(model, s, 0)[:4] == K.path_frame(model, s)


@pytest.mark.parametrize("s, v, a, expected", [
    (10.0, 0.0, 2.0, (10.0625, 0.5)),  # s + v dt + a dt^2 / 2
    (10.0, 4.0, -4.0, (10.875, 3.0)),
    (10.0, 0.5, -4.0, (10.0 + 0.25 / 8, 0.0)),  # stops after 0.125 s, 0.03125 m on
    (10.0, 0.0, -4.0, (10.0, 0.0)),
    (10.0, 13.5, 2.0, (10.0 + 0.25 * (13.5 + 13.88) / 2, 13.88)),  # capped at the speed limit
])
def test_ego_kinematics(s, v, a, expected):
    assert ref.advance_ego(s, v, a, 0.25, 13.88) == pytest.approx(expected, abs=1e-12)
    assert K.advance_ego(s, v, a, 0.25, 13.88) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("b_centre, b_theta, overlap", [
    ((0.0, 5.01), 0.0, False),  # nose to tail, 1 cm apart
    ((0.0, 4.99), 0.0, True),
    ((1.81, 0.0), 0.0, False),  # side by side
    ((1.79, 0.0), 0.0, True),
    ((3.41, 0.0), math.pi / 2, False),  # a crossing car: 2.5 + 0.9 apart along x
    ((3.39, 0.0), math.pi / 2, True),
    ((3.5, 3.5), math.pi / 4, False),  # diagonal: separated along the other car's long axis (4.95 > 4.904)
    ((3.2, 3.2), math.pi / 4, True),  # a corner inside
])
def test_hand_made_footprint_overlaps(b_centre, b_theta, overlap):
    assert rectangles_overlap((0.0, 0.0), 0.0, b_centre, b_theta, 2.5, 0.9) is overlap
    assert FK.rectangles_overlap(0.0, 0.0, 0.0, b_centre[0], b_centre[1], b_theta, 2.5, 0.9) is overlap


def corners_overlap(a, b):
    """Separating-axis test on two corner lists (4, 2): the SUMO world's test before the one in ``geometry``."""
    for corners in (a, b):
        for edge in (corners[1] - corners[0], corners[3] - corners[0]):
            normal = np.array([-edge[1], edge[0]])
            pa, pb = a @ normal, b @ normal
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


@settings(max_examples=500, deadline=None)
@given(st.tuples(*[st.floats(-6, 6)] * 4), st.tuples(*[st.floats(-math.pi, math.pi)] * 2),
       st.floats(1.0, 6.0), st.floats(0.5, 2.5))
def test_the_overlap_agrees_with_the_footprints_corners(centres, headings, length, width):
    ax, ay, bx, by = centres
    a, b = footprint(ax, ay, headings[0], length, width), footprint(bx, by, headings[1], length, width)
    assert np.allclose(a.mean(axis=0), (ax, ay)) and math.isclose(np.linalg.norm(a[0] - a[3]), length)
    assert math.isclose(np.linalg.norm(a[0] - a[1]), width)
    expected = corners_overlap(a, b)
    if expected != rectangles_overlap((ax, ay), headings[0], (bx, by), headings[1], length / 2, width / 2):
        # equal in exact arithmetic: they may differ only on a contact within rounding of the boundary, where the
        # least margin over the separating axes (overlap: all >= 0) is zero
        axes = [(math.sin(t), math.cos(t)) for t in headings] + [(math.cos(t), -math.sin(t)) for t in headings]
        margins = [min((a @ axis).max() - (b @ axis).min(), (b @ axis).max() - (a @ axis).min()) for axis in axes]
        assert abs(min(margins)) < 1e-9


def test_overlap_kernel_matches_reference_and_is_symmetric():
    rng = np.random.default_rng(5)
    for _ in range(3000):
        a, b = rng.uniform(-4, 4, 2), rng.uniform(-4, 4, 2)
        ta, tb = rng.uniform(-math.pi, math.pi, 2)
        expected = rectangles_overlap(a, ta, b, tb, 2.5, 0.9)
        assert FK.rectangles_overlap(a[0], a[1], ta, b[0], b[1], tb, 2.5, 0.9) is expected
        assert rectangles_overlap(b, tb, a, ta, 2.5, 0.9) is expected


def noiseless_step(problem, state, action):
    """A step with all noise zero (mode switches decided by a zero normal: stays CV when p[CV, CV] > 0.5)."""
    return ref.reference_step(problem, state.vector, action, np.zeros((state.n_cars, STEP_NOISE)))


def test_a_car_in_the_ego_footprint_collides_and_costs_the_collision_penalty():
    p = PROBLEMS["left"]
    # the ego waits with its front bumper on the stop line (0, -6.4): its centre is at (1.6, -8.9)
    # (the cars of these scenes drive north at 0.5 m/s: a stopped car's footprint lies along the main road)
    state = scene(cars=[[1.6, 0.0, 0.0, -8.9 + 4.0, 0.5, 0.0]])
    nxt, _, _, reward = noiseless_step(p, state, 0.0)
    assert nxt[4] == COLLIDED and reward == pytest.approx(-4.99 - 2000.0)
    # an eastbound car in its lane passing in front is clear of the waiting ego
    state = scene(cars=[[1.6, 10.0, 0.0, -1.6, 0.0, 0.0]])
    nxt, _, _, reward = noiseless_step(p, state, 0.0)
    assert nxt[4] == RUNNING and reward == pytest.approx(-4.99)
    # the margin counts: 0.5 m margin, bumpers 0.3 m apart (0.425 m after the step) -> collision; without -> none
    gap_state = scene(cars=[[1.6, 0.0, 0.0, -6.4 + 0.3 + 2.5, 0.5, 0.0]])
    assert noiseless_step(p, gap_state, 0.0)[0][4] == COLLIDED
    assert noiseless_step(TJunction(collision_margin=0.0, use_kernels=False), gap_state, 0.0)[0][4] == RUNNING


def test_reaching_the_end_of_the_path_crosses_with_the_goal_reward():
    p = PROBLEMS["right"]
    state = scene(ego_s=p.path.length - 1.0, ego_v=10.0)
    nxt, _, _, reward = noiseless_step(p, state, 2.0)
    assert nxt[4] == CROSSED and reward == pytest.approx(-4.98 + 100.0)
    step = p.step(TJunctionState(nxt, ()), 2.0, np.random.default_rng(0))  # a terminal state is absorbing
    assert step.next_state.vector[4] == CROSSED and step.reward == 0.0
    assert p.is_terminal(step.next_state) and not p.is_terminal(state)


def test_noise_free_cars_follow_the_mode_dynamics_exactly():
    p = REFERENCE["left"]
    cv = [[-40.0, 10.0, 0.0, -1.6, 0.0, 0.0]]
    nxt, rows, in_range, _ = noiseless_step(p, scene(cars=cv, modes=[0]), 0.0)
    np.testing.assert_allclose(nxt[5:11], [-37.5, 10.0, 0.0, -1.6, 0.0, 0.0], atol=1e-12)
    ca = [[-40.0, 10.0, -4.0, -1.6, 0.0, 0.0]]
    nxt, _, _, _ = noiseless_step(p, scene(cars=ca, modes=[1]), 0.0)
    np.testing.assert_allclose(nxt[5:11], [-37.625, 9.0, -4.0, -1.6, 0.0, 0.0], atol=1e-12)
    # heading is exact (atan2(vx, vy)) and the speed is measured
    assert rows[0, 2] == pytest.approx(math.pi / 2) and rows[0, 3] == pytest.approx(10.0)


def test_process_noise_has_the_model_covariance_and_modes_switch_with_p():
    p = TJunction(switching=[[0.8, 0.2], [0.3, 0.7]])
    rng = np.random.default_rng(2)
    n = 4000
    cars = np.tile([0.0, 10.0, 0.0, -1.6, 0.0, 0.0], (n, 1))
    for mode, name in ((0, "CV"), (1, "CA")):
        state = scene(ego_s=0.0, cars=cars, modes=np.full(n, mode))
        nxt = p.step(state, 0.0, rng).next_state
        moved, new_modes = nxt.cars, nxt.modes
        # the switching probability, +-4 standard errors
        expected = p.motion.switching[mode, 0]
        assert abs(np.mean(new_modes == 0) - expected) < 4 * math.sqrt(expected * (1 - expected) / n), name
        F, Q = p.motion.matrices()
        for m in (0, 1):
            keep = new_modes == m
            residual = moved[keep] - cars[keep] @ F[m].T
            emp = np.cov(residual.T)
            # each variance within 15% (about 4 standard errors for >= 800 samples)
            nonzero = np.diag(Q[m]) > 0
            np.testing.assert_allclose(np.diag(emp)[nonzero], np.diag(Q[m])[nonzero], rtol=0.15)
            assert np.all(np.diag(emp)[~nonzero] < 1e-20)


@pytest.mark.parametrize("switching", [[[0.8, 0.2], [0.3, 0.7]], [[1.0, 0.0], [0.0, 1.0]]])
def test_compiled_step_noise_has_the_model_covariance_and_modes_switch_with_p(switching):
    """The compiled model's step (its noise from ``pomdpkit.compiled_random``) against the same model as above:
    mode switching within 4 standard errors, the full process-noise covariance of each mode within 10 % of
    sqrt(Q_ii Q_jj) per entry (about 4.5 standard errors at the smallest sample, 4000 cars)."""
    from pomdpkit.compiled_random import stream_from

    p = TJunction(switching=switching)
    model = p.compiled_model()
    rng = np.random.default_rng(3)
    n = 20000
    cars = np.tile([0.0, 10.0, 0.0, -1.6, 0.0, 0.0], (n, 1))
    F, Q = p.motion.matrices()
    for mode, name in ((0, "CV"), (1, "CA")):
        state = scene(ego_s=0.0, cars=cars, modes=np.full(n, mode))
        out = np.empty_like(state.vector)
        model.step(state.vector, 2, stream_from(rng), model.data, out)
        nxt = TJunctionState(out, state.ids)
        expected = p.motion.switching[mode, 0]
        assert abs(np.mean(nxt.modes == 0) - expected) <= 4 * math.sqrt(expected * (1 - expected) / n), name
        for m in np.unique(nxt.modes):
            keep = nxt.modes == m
            residual = nxt.cars[keep] - cars[keep] @ F[m].T
            emp = np.cov(residual.T)
            scale = np.sqrt(np.outer(np.diag(Q[m]), np.diag(Q[m])))
            assert np.all(np.abs(emp - Q[m]) <= 0.1 * scale + 1e-20), (name, m)


def test_draw_noise_fills_exactly_the_next_modes_columns_and_marks_the_mode():
    from pomdpkit.compiled_random import seeded_stream

    p = TJunction(switching=[[0.8, 0.2], [0.3, 0.7]])
    _, S, thresholds = p.motion_arrays
    used = np.any(S != 0.0, axis=1)  # (2, 6): the columns each mode's S reads
    modes = np.arange(40) % 2
    state = scene(cars=np.tile([0.0, 10.0, 0.0, -1.6, 0.0, 0.0], (40, 1)), modes=modes)
    noise = K.draw_noise(state.vector, 50, seeded_stream(1), p._model_vector)
    switches = 0
    for i, mode in enumerate(modes):
        for t in range(50):
            column = noise[t, i, K.NOISE_MODE]
            assert column in (-np.inf, np.inf)
            next_mode = 0 if column < thresholds[mode] else 1  # the transition's reading
            assert next_mode == (0 if column == -np.inf else 1)
            np.testing.assert_array_equal(noise[t, i, :6] != 0.0, used[next_mode])
            switches += next_mode != mode
            mode = next_mode
    assert 0 < switches < 40 * 50  # both kinds of step occur


def test_observation_keeps_the_cars_in_sensor_range_with_their_ids():
    p = PROBLEMS["left"]
    state = TJunctionState.build(EgoState(10.0, 0.0), np.array([[-50.0, 10.0, 0, -1.6, 0, 0],
                                                                 [150.0, -10.0, 0, 1.6, 0, 0],
                                                                 [99.0, 5.0, 0, -1.6, 0, 0]]), [0, 0, 0],
                                 ids=("a", "b", "c"))
    obs = p.step(state, 0.0, np.random.default_rng(3)).observation
    assert isinstance(obs, Observation) and obs.ids == ("a",)  # "c" drove out of range (99 + 1.25 > 100)
    assert obs.cars.shape == (1, 4) and obs.time == 0.25
    assert obs.ego.s == pytest.approx(10.0) and obs.ego.v == 0.0


def test_observation_noise_has_the_sensor_standard_deviations():
    p = PROBLEMS["left"]
    n = 3000
    cars = np.tile([-30.0, 10.0, 0.0, -1.6, 0.0, 0.0], (n, 1))
    state = scene(cars=cars)
    rng = np.random.default_rng(4)
    obs = p.step(state, 0.0, rng)
    truth = obs.next_state.cars
    errors = obs.observation.cars - np.column_stack([truth[:, 0], truth[:, 3], np.arctan2(truth[:, 1], truth[:, 4]),
                                                     np.hypot(truth[:, 1], truth[:, 4])])
    np.testing.assert_allclose(errors.std(axis=0), [0.1, 0.1, 0.0, 0.1], atol=0.01)
    np.testing.assert_allclose(errors.mean(axis=0), 0.0, atol=0.01)


def test_the_model_passes_the_problem_checker_and_is_registered():
    report = pomdpkit.check(PROBLEMS["left"])
    assert report.ok
    assert pomdpkit.check(REFERENCE["right"]).ok
    problem = pomdpkit.make_problem("tjunction", turn="right", n_cars=2)
    assert isinstance(problem, TJunction) and problem.turn == "right"
    s = problem.initial_state().sample(np.random.default_rng(0))
    assert s.n_cars == 2 and not problem.is_terminal(s)


def test_initial_scene_places_cars_on_both_lanes_moving_along_them():
    p = TJunction(n_cars=6)
    s = p.initial_state().sample(np.random.default_rng(9))
    cars = s.cars
    np.testing.assert_array_equal(cars[:, 3], [-1.6, 1.6] * 3)
    assert np.all(cars[::2, 1] >= 8.0) and np.all(cars[1::2, 1] <= -8.0)
    assert np.all(np.abs(cars[:, 0]) <= p.spawn_range)
    assert s.ego.s == p.stop_line_s and s.ego.v == 0.0


def test_bad_configuration_and_actions_are_rejected_with_the_fix():
    with pytest.raises(ValueError, match="turn must be"):
        TJunction(turn="straight")
    with pytest.raises(ValueError, match="rows sum to 1"):
        TJunction(switching=[[0.9, 0.2], [0.1, 0.9]])
    with pytest.raises(ValueError, match="noise density"):
        TJunction(sigma_cv=-1.0)
    p = PROBLEMS["left"]
    state = p.initial_state().sample(np.random.default_rng(0))
    with pytest.raises(ValueError, match="action must be one of"):
        p.step(state, 1.0, np.random.default_rng(0))


def test_explicit_reward_equals_the_reward_of_the_step():
    rng = np.random.default_rng(12)
    p = PROBLEMS["left"]
    seen = set()
    for _ in range(400):
        state = random_state(rng, 3, "left")
        action = float(rng.choice(p.actions()))
        step = p.step(state, action, rng)
        assert p.reward(state, action, step.next_state) == step.reward
        seen.add(step.next_state.status)
    assert seen == {RUNNING, COLLIDED, CROSSED}


def test_problem_pickles_for_worker_processes_and_steps_the_same_after():
    import pickle

    p = PROBLEMS["right"]
    q = pickle.loads(pickle.dumps(p))
    state = p.initial_state().sample(np.random.default_rng(0))
    a, b = p.step(state, 2.0, np.random.default_rng(1)), q.step(state, 2.0, np.random.default_rng(1))
    assert a.next_state == b.next_state and a.reward == b.reward


@pytest.mark.parametrize("n", [0, 1, 6])
def test_transition_drawn_equals_draw_noise_then_transition_into_bit_for_bit(n):
    """The search's fused step draws exactly ``draw_noise``'s numbers in its order, so both give the same states."""
    from pomdpkit.compiled_random import seeded_stream

    p = PROBLEMS["left"]
    rng = np.random.default_rng(n)
    for trial in range(20):
        state = random_state(rng, n, "left").vector
        noise = K.draw_noise(state, 8, seeded_stream(trial), p._model_vector)
        stream = seeded_stream(trial)
        a, b = state.copy(), state.copy()
        for t in range(8):
            action = int(rng.integers(4))
            next_a, next_b = np.empty_like(a), np.empty_like(b)
            reward_a = K.transition_into(a, action, noise[t], p._model_vector, next_a)
            reward_b = K.transition_drawn(b, action, stream, p._model_vector, next_b)
            np.testing.assert_array_equal(next_a, next_b)
            assert reward_a == reward_b
            a, b = next_a, next_b
