"""The compiled POMCP-DPW (``backend="numba"``): the same search as the Python backend.

- exactly the same root statistics on a deterministic problem (no randomness left to differ);
- the same decisions in distribution on the T-junction (root values and action frequencies, fixed seeds);
- progressive widening within ceil(k N^alpha), same seed same tree, and the backend choice explained.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numba import njit

import pomdpkit
from pomdpkit import Deterministic, KernelPOMDP
from pomdpkit.compiled import CompiledLeaf, CompiledModel
from pomdpkit.compiled_random import stream_from
from pomdpkit.problems.intersection import TJunction, paper_planner, pomcpow_planner
from pomdpkit.problems.intersection.policies.rollouts import TTCRolloutEstimator
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import DPWSolver, POMCPSolver

GOAL, STEP_COST, GOAL_REWARD = 4.0, -1.0, 10.0


@njit(cache=True)
def corridor_step(state, action_index, stream, data, out):
    """Walk along a line: action 0 steps back, action 1 forward; the goal at +4 ends the walk."""
    out[0], out[1] = state[0] + (1.0 if action_index == 1 else -1.0), state[1]
    reward = STEP_COST
    if out[0] >= GOAL:
        out[1] = 1.0
        reward += GOAL_REWARD
    return reward, int(out[0] + 100.0)  # the position, observed exactly: a discrete key


@njit(cache=True)
def corridor_observe(next_state, action_index, stream, data):
    return np.array([next_state[0]])  # the position, exactly


@njit(cache=True)
def corridor_log_likelihood(observation, action_index, next_state, data):
    return 0.0 if observation[0] == next_state[0] else -np.inf


@njit(cache=True)
def corridor_is_terminal(state, data):
    return state[1] != 0.0


@njit(cache=True)
def corridor_leaf(state, depth, stream, data):
    return data[0][0] * (GOAL - state[0])  # a deterministic heuristic: the same in both backends


class Corridor(KernelPOMDP):
    """A deterministic walk with exact observations, written once as kernels: the Python step (KernelPOMDP's)
    calls the same kernels the compiled engine does."""

    discount = 0.95

    def initial_state(self):
        return Deterministic((0.0, 0.0))

    def compiled_model(self):
        return CompiledModel(corridor_step, corridor_is_terminal, (), (-1.0, 1.0), _corridor_roots,
                             lambda v: (float(v[0]), float(v[1])), to_vector=np.asarray, observe=corridor_observe,
                             observation_log_likelihood=corridor_log_likelihood)


def _corridor_roots(belief, count, rng):
    return np.tile(np.array(belief.sample(rng), dtype=float), (count, 1))


class CorridorLeaf:
    """The leaf heuristic in Python and compiled: -0.5 per metre to the goal."""

    compiled_leaf = CompiledLeaf(corridor_leaf, (np.array([-0.5]),))

    def __call__(self, state, depth_remaining, rng):
        return -0.5 * (GOAL - state[0])


SOLVERS = {"pomcp-dpw": dict(exploration_constant=3.0, k_observation=2.0, alpha_observation=0.5),
           "pomcp": dict(exploration_constant=3.0), "pomcp-normalized": dict(criterion="normalized-ucb"),
           "rollout": {}, "pomcpow": dict(exploration_constant=3.0, k_observation=2.0, alpha_observation=0.5)}


@pytest.mark.parametrize("queries", [1, 7, 300])
@pytest.mark.parametrize("name", list(SOLVERS))
def test_deterministic_problem_gives_identical_root_statistics(queries, name):
    # One engine, two languages: on a deterministic problem with a deterministic leaf nothing random is left,
    # so the Python loop and the compiled engine must build the same tree, for every solver shape and criterion.
    problem = Corridor()
    belief = problem.initial_state()
    infos = {}
    for backend in ("python", "numba"):
        solver = pomdpkit.make_solver(name.replace("-normalized", ""), tree_queries=queries, depth=8,
                                      rollout=CorridorLeaf(), seed=0, backend=backend, **SOLVERS[name])
        planner = solver.solve(problem)
        assert planner.backend == backend
        infos[backend] = planner.action_info(belief)
    (a_py, info_py), (a_nb, info_nb) = infos["python"], infos["numba"]
    assert a_py == a_nb
    assert info_py["max_depth"] == info_nb["max_depth"]
    for x, y in zip(info_py["actions"], info_nb["actions"], strict=True):
        assert x["action"] == y["action"] and x["n"] == y["n"]
        assert x["q"] == pytest.approx(y["q"], abs=1e-12)


@pytest.fixture(scope="module")
def tjunction():
    problem = TJunction(turn="left", n_cars=4)
    return problem, problem.default_updater().initialize(problem.initial_state())


def test_tjunction_decisions_match_the_python_backend_in_distribution(tjunction):
    """100 decisions per backend (300 queries each, seeds 0..99) on one belief: the root value (visit-weighted
    mean return) agrees within 4 standard errors, and so do the frequencies of the chosen actions."""
    problem, belief = tjunction
    values, chosen = {}, {}
    for backend in ("python", "numba"):
        v, counts = [], np.zeros(4)
        for seed in range(100):
            planner = paper_planner(problem, seed=seed, tree_queries=300, backend=backend)
            action, info = planner.action_info(belief)
            n = np.array([x["n"] for x in info["actions"]])
            q = np.array([x["q"] for x in info["actions"]])
            v.append((n * q).sum() / n.sum())
            counts[problem.actions().index(action)] += 1
        values[backend], chosen[backend] = np.array(v), counts
    se = math.hypot(*(x.std(ddof=1) / math.sqrt(len(x)) for x in values.values()))
    assert abs(values["python"].mean() - values["numba"].mean()) < 4 * se
    p_py, p_nb = chosen["python"] / 100, chosen["numba"] / 100
    pooled = (p_py + p_nb) / 2
    assert np.all(np.abs(p_py - p_nb) <= 4 * np.sqrt(2 * pooled * (1 - pooled) / 100) + 1e-12)


def test_same_seed_same_decision_and_tree(tjunction):
    problem, belief = tjunction
    runs = [paper_planner(problem, seed=5, tree_queries=400, tree_in_info=True).action_info(belief) for _ in range(2)]
    assert runs[0][0] == runs[1][0]
    assert runs[0][1]["actions"] == runs[1][1]["actions"]
    assert runs[0][1]["tree"].to_dict() == runs[1][1]["tree"].to_dict()


@pytest.mark.parametrize("make", [paper_planner, pomcpow_planner], ids=["pomcp-dpw", "pomcpow"])
def test_a_reused_trees_memory_searches_as_a_new_tree(tjunction, make):
    # A fresh search clears the last search's tree and reuses its arrays: nothing of the old tree may leak into
    # the new one. Two planners with one seed search belief 1, then belief 2 (other cars, so other states): one
    # reusing the arrays, one on new arrays; the trees must be the same.
    problem, first = tjunction
    updater = problem.default_updater()
    step = problem.step(first.sample(np.random.default_rng(3)), 0.0, np.random.default_rng(4))
    second = updater.update(first, 0.0, step.observation)
    kwargs = dict(seed=7, tree_queries=300, tree_in_info=True)
    if make is pomcpow_planner:
        kwargs["stop_line_threshold"] = None
    runs = []
    for reuse_memory in (True, False):
        planner = make(problem, **kwargs)
        planner.action_info(first)
        old_arrays = planner._tree.h_visits
        if not reuse_memory:
            planner._tree = planner._spare = None
        action, info = planner.action_info(second)
        assert (planner._tree.h_visits is old_arrays) == reuse_memory
        runs.append((action, info["actions"], info["tree"].to_dict()))
    assert runs[0] == runs[1]


def test_a_kept_subtree_copied_into_the_spare_arrays_equals_a_new_copy():
    # observe() copies the kept subtree into the spare tree's arrays when they have the room: along five real
    # steps of Tiger the trees must be those of copies into new arrays.
    problem = Tiger()
    runs = []
    for into_spare in (True, False):
        planner = POMCPSolver(tree_queries=300, depth=10, exploration_constant=20.0, seed=2, tree_in_info=True,
                              min_particles=1, backend="numba").solve(problem)
        belief, trees, copied_into_spare = problem.initial_state(), [], 0
        for action_observation in [("listen", "hear-left")] * 2 + [("listen", "hear-right")] * 3:
            _, info = planner.action_info(belief)
            trees.append(info["tree"].to_dict())
            belief = planner.updater.update(belief, *action_observation)
            spare = planner._spare
            if not into_spare:
                planner._spare = None
            planner.observe(*action_observation, belief)
            copied_into_spare += planner._tree is spare and spare is not None
        runs.append(trees + [planner.action_info(belief)[1]["tree"].to_dict()])
        assert (copied_into_spare > 0) == into_spare
    assert runs[0] == runs[1]


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(k=st.floats(0.3, 12.0), alpha=st.floats(0.0, 1.0), queries=st.integers(1, 300), seed=st.integers(0, 10**6),
       init_n=st.integers(0, 2))
def test_compiled_widening_never_exceeds_ceil_k_n_alpha(tjunction, k, alpha, queries, seed, init_n):
    problem, belief = tjunction
    planner = paper_planner(problem, seed=seed, tree_queries=queries, k_observation=k, alpha_observation=alpha,
                            init_n=init_n)
    assert planner.backend == "numba"
    planner.action_info(belief)
    tree = planner._tree
    used = tree.n_histories * tree.n_actions
    children, visits = tree.a_children[:used], tree.a_visits[:used]
    assert np.all(children <= np.ceil(k * visits.astype(float) ** alpha))
    assert tree.n_histories == 1 + children.sum()


def test_backend_choice_is_explained(tjunction):
    problem, _ = tjunction
    assert paper_planner(problem, seed=0).backend == "numba"
    python_rollout = lambda state, depth, rng: 0.0  # noqa: E731 (a plain Python leaf value)
    assert DPWSolver(rollout=python_rollout, seed=0).solve(problem).backend == "python"
    with pytest.raises(ValueError, match="compiled_leaf"):
        DPWSolver(rollout=python_rollout, backend="numba").solve(problem)
    with pytest.raises(ValueError, match="compiled_model"):
        DPWSolver(rollout=TTCRolloutEstimator(problem), backend="numba").solve(TJunction(use_kernels=False))


def test_time_budget_stops_a_huge_query_budget(tjunction):
    """A time budget ends the search (roots are drawn a batch at a time, so 10^8 queries cost no memory)."""
    problem, belief = tjunction
    planner = paper_planner(problem, seed=0, tree_queries=10**8, max_time=0.05)
    action, info = planner.action_info(belief)
    assert info["backend"] == "numba"
    assert 256 <= info["queries"] < 10**6
    assert info["tree_size"] == 1 + sum(planner._tree.a_children[: planner._tree.n_histories * 4])
    assert action in problem.actions()


def test_tjunction_observation_kernels_agree_with_its_sensor(tjunction):
    # The observe kernel's noise has the sensor's spread; the log-likelihood peaks at the noiseless observation
    # and is -inf when a car's sensor range differs from the observation's.
    problem, belief = tjunction
    model = problem.compiled_model()
    state = model.sample_states(belief, 1, np.random.default_rng(0))[0]
    stream = stream_from(np.random.default_rng(1))
    draws = np.array([model.observe(state, 0, stream, model.data) for _ in range(4000)])
    seen = draws[0, 0::4] != 0
    assert seen.any()
    xs = draws[:, 1::4][:, seen]
    assert np.allclose(xs.std(axis=0), problem.sensor.sigma_position, rtol=0.1)
    exact = draws.mean(axis=0)
    loglik = model.observation_log_likelihood
    assert loglik(exact, 0, state, model.data) > max(loglik(d, 0, state, model.data) for d in draws[:50])
    flipped = exact.copy()
    flipped[4 * int(np.flatnonzero(seen)[0])] = 0.0
    assert loglik(flipped, 0, state, model.data) == -np.inf


@njit(cache=True)
def _old_step(state, action_index, rng, data, out):  # the contract before streams: a Generator named rng
    out[:] = state
    return 0.0, 0


@njit(cache=True)
def _old_leaf(state, depth, rng, data):
    return 0.0


def test_a_kernel_still_taking_rng_is_refused_in_one_line_naming_stream():
    fields = dict(is_terminal=corridor_is_terminal, data=(), actions=(0.0,), sample_states=_corridor_roots,
                  from_vector=tuple)
    for kernel, error in ((dict(step=_old_step), "CompiledModel.step"),
                          (dict(step=corridor_step, rollout_step=_old_step), "CompiledModel.rollout_step")):
        with pytest.raises(TypeError) as caught:
            CompiledModel(**fields, **kernel)
        message = str(caught.value)
        assert message.startswith(error) and "\n" not in message
        assert "rename rng to stream" in message and "pomdpkit.compiled_random" in message
    with pytest.raises(TypeError, match="CompiledLeaf.estimate: _old_leaf takes rng.*rename rng to stream"):
        CompiledLeaf(_old_leaf, ())
    CompiledModel(step=corridor_step, **fields)  # the same model with a stream kernel is accepted
    CompiledLeaf(corridor_leaf, ())


def test_a_search_takes_one_draw_of_the_planners_generator_for_its_stream_and_repeats_with_the_seed():
    problem = Tiger()
    planner = POMCPSolver(tree_queries=300, seed=7, backend="numba").solve(problem)
    belief = planner.updater.initialize(problem.initial_state())
    _, info = planner.action_info(belief)
    replica = np.random.default_rng(7)  # what the search drew: one integer for the stream, then the root states
    replica.integers(0, 2**63 - 1)
    planner.model.sample_states(belief, 300, replica)
    assert planner.rng.random() == replica.random()
    again = POMCPSolver(tree_queries=300, seed=7, backend="numba").solve(problem)
    assert again.action_info(belief)[1]["actions"] == info["actions"]  # same seed, same tree
    other = POMCPSolver(tree_queries=300, seed=8, backend="numba").solve(problem)
    assert other.action_info(belief)[1]["actions"] != info["actions"]
