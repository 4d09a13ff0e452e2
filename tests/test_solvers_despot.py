"""AR-DESPOT: same seed, same tree; lower <= upper at every node after backups (hypothesis, random small POMDPs);
Tiger's optimal first action and bounds around V*; one-line errors for what a problem or a parameter lacks."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pomdpkit
from pomdpkit.pomdp_format import ExplicitPOMDP
from pomdpkit.problems.light_dark import LightDark1D
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers.despot import ARDESPOTSolver
from pomdpkit.solvers.despot_tree import LOWER, Q_LOWER, Q_UTILITY, UPPER, UTILITY
from pomdpkit.solvers.value_iteration import ValueIterationSolver

TIGER_V = 19.3713683  # exact value iteration at discount 0.95 (benchmarks/exact_solvers.md)
SLACK = 1e-9


def _tree_arrays(planner):
    tree = planner.tree
    n_v, n_q = tree.size, int(tree.sizes[1])
    return [tree.vi[:n_v], tree.vf[:n_v], tree.qi[:n_q], tree.qf[:n_q], tree.particles[:int(tree.sizes[2])]]


def _assert_ordered(planner):
    tree = planner.tree
    n_v, n_q = tree.size, int(tree.sizes[1])
    vf, qf = tree.vf[:n_v], tree.qf[:n_q]
    assert np.all(vf[:, LOWER] <= vf[:, UPPER] + SLACK)
    assert np.all(vf[:, UPPER] <= vf[:, UTILITY] + SLACK)  # regularization only lowers the upper bound
    assert np.all(qf[:, Q_LOWER] <= qf[:, Q_UTILITY] + SLACK)


@pytest.mark.parametrize("backend", ["python", "numba"])
def test_same_seed_same_tree_and_action(backend):
    problem = Tiger()
    solver = ARDESPOTSolver(seed=3, tree_queries=200, scenarios=100, depth=30, backend=backend)
    first, second = solver.solve(problem), solver.solve(problem)
    a1, info1 = first.action_info(problem.initial_state())
    a2, info2 = second.action_info(problem.initial_state())
    assert info1["backend"] == backend and a1 == a2
    assert info1["actions"] == info2["actions"] and info1["tree_size"] == info2["tree_size"] > 1
    for x, y in zip(_tree_arrays(first), _tree_arrays(second), strict=True):
        np.testing.assert_array_equal(x, y)
    other = ARDESPOTSolver(seed=4, tree_queries=200, scenarios=100, depth=30, backend=backend).solve(problem)
    other.action_info(problem.initial_state())
    assert not all(np.array_equal(x, y) for x, y in zip(_tree_arrays(first), _tree_arrays(other), strict=False))


@st.composite
def small_problems(draw):
    n_s, n_a, n_o = draw(st.sampled_from([(2, 2, 2), (3, 2, 2), (2, 3, 3), (3, 3, 2), (4, 2, 3)]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    alpha = draw(st.sampled_from([0.3, 1.0]))  # 0.3: near-deterministic rows, many zero entries
    T = rng.dirichlet(np.full(n_s, alpha), (n_a, n_s))
    Z = rng.dirichlet(np.full(n_o, alpha), (n_a, n_s))
    R = np.repeat(np.round(rng.uniform(-10, 10, (n_a, n_s)), 1)[:, :, None], n_s, axis=2)
    discount = draw(st.sampled_from([0.5, 0.8, 0.95]))
    return ExplicitPOMDP(range(n_s), range(n_a), range(n_o), T, Z, R, rng.dirichlet(np.ones(n_s)), discount)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_problems(), st.sampled_from([0.0, 0.01, 0.2]), st.sampled_from(["blind", "rollout"]),
       st.integers(0, 1000))
def test_lower_below_upper_at_every_node(problem, regularization, lower_bound, seed):
    reward_bound = float(np.abs(problem.R).max()) / (1 - problem.discount)
    upper = "mdp" if lower_bound == "blind" else reward_bound
    solver = ARDESPOTSolver(seed=seed, tree_queries=40, scenarios=30, depth=8, regularization=regularization,
                            lower_bound=lower_bound, upper_bound=upper, backend="python")
    planner = solver.solve(problem)
    action, info = planner.action_info(problem.initial_state())
    _assert_ordered(planner)
    assert info["lower"] <= info["upper"] + SLACK
    assert info["bounds"]["lower"] == lower_bound
    best = max(info["actions"], key=lambda entry: entry["q"])
    assert action == best["action"] and best["q"] == best["lower"]


def test_tiger_large_budget_listens_and_brackets_the_optimal_value():
    # 2000 scenarios keep the tree from fitting their noise (with 500 and 10,000 trials the root's lower bound,
    # a value on the scenarios themselves, passes 100); the upper bound, the MDP's 200 per scenario at the start,
    # stays loose. Tolerance 1.0: the sampling error of the scenarios' empirical value.
    problem = Tiger()
    planner = ARDESPOTSolver(seed=0, tree_queries=10_000, scenarios=2000, backend="numba").solve(problem)
    action, info = planner.action_info(problem.initial_state())
    assert action == "listen" and info["backend"] == "numba" and info["trials"] == 10_000
    assert info["lower"] - 1.0 <= TIGER_V <= info["upper"] + 1.0
    assert info["upper"] < 200.0  # trials tightened the upper bound below its initial value
    _assert_ordered(planner)


def test_alpha_vector_lower_bound_starts_near_the_optimal_value():
    problem = Tiger()
    exact = ValueIterationSolver(tolerance=1e-4).solve(problem)
    planner = ARDESPOTSolver(seed=0, tree_queries=1, scenarios=2000, lower_bound=exact,
                             backend="python").solve(problem)
    action, info = planner.action_info(problem.initial_state())
    assert info["bounds"]["lower"] == "alpha vectors" and action == "listen"
    assert abs(planner.tree.vf[0, LOWER] - TIGER_V) < 3.0  # 2000 scenarios: the empirical belief is near 1/2


def test_the_budget_is_trials_or_time():
    problem = Tiger()
    _, info = ARDESPOTSolver(seed=0, tree_queries=7, backend="python").solve(problem).action_info(
        problem.initial_state())
    assert info["queries"] == info["trials"] == 7
    _, info = ARDESPOTSolver(seed=0, tree_queries=10**9, max_time=0.2, backend="python").solve(problem).action_info(
        problem.initial_state())
    assert 0 < info["trials"] < 10**9 and info["search_time"] < 5.0


def test_rollout_lower_bound_and_constant_upper_bound_on_a_continuous_problem():
    problem = LightDark1D()
    solver = ARDESPOTSolver(seed=0, tree_queries=20, scenarios=20, depth=10, upper_bound=100.0, backend="python")
    action, info = solver.solve(problem).action_info(problem.initial_state())
    assert action in problem.actions() and info["bounds"] == {"lower": "rollout", "upper": "constant 100"}


def test_errors_name_what_to_implement_or_pass():
    with pytest.raises(TypeError, match=r"needs an upper bound: LightDark1D is not finite and explicit .* "
                                        r"pass upper_bound="):
        ARDESPOTSolver().solve(LightDark1D())
    with pytest.raises(TypeError, match="needs a finite explicit problem"):
        ARDESPOTSolver(lower_bound="blind", upper_bound=10.0).solve(LightDark1D())
    with pytest.raises(ValueError, match="upper_bound must be one of 'auto', 'mdp' or a finite number"):
        ARDESPOTSolver(upper_bound="fib")
    with pytest.raises(ValueError, match=r"xi must be in \[0, 1\]"):
        ARDESPOTSolver(xi=1.5)
    with pytest.raises(ValueError, match="regularization must be >= 0"):
        ARDESPOTSolver(regularization=-1.0)
    with pytest.raises(ValueError, match="regularization must be a finite number"):
        ARDESPOTSolver(regularization=math.inf)

    class StatePolicy:
        def action(self, state, rng):
            return "listen"

    with pytest.raises(ValueError, match="backend='numba' does not apply to Tiger: the rollout has no compiled_leaf"):
        ARDESPOTSolver(lower_bound="rollout", upper_bound=200.0, rollout=StatePolicy(), backend="numba").solve(
            Tiger())


def test_registered_and_simulates_an_episode():
    problem = Tiger()
    planner = pomdpkit.make_solver("ar-despot", seed=0, tree_queries=50, scenarios=50,
                                   backend="python").solve(problem)
    history = pomdpkit.simulate(problem, planner, max_steps=5, seed=1)
    assert history.steps == 5 and math.isfinite(history.discounted_return)


def test_compiled_tables_random_leaf_gives_the_same_tree(monkeypatch):
    """The tables' own random rollout (``CompiledModel.random_leaf``) as the rollout lower bound's default policy:
    the same tree as the engine's generic random rollout, array for array."""
    import attrs

    import pomdpkit.solvers.despot as despot
    from pomdpkit.solvers.despot_tree import LEAF_ESTIMATE, LEAF_RANDOM

    problem = Tiger()
    solver = ARDESPOTSolver(seed=5, tree_queries=300, scenarios=200, depth=40, lower_bound="rollout",
                            backend="numba")
    fast = solver.solve(problem)
    real = despot.compiled_model

    def without_leaf(p):
        model, shown = real(p)
        return attrs.evolve(model, random_leaf=None), shown

    monkeypatch.setattr(despot, "compiled_model", without_leaf)
    slow = solver.solve(problem)
    assert (fast.scenarios.leaf_kind, slow.scenarios.leaf_kind) == (LEAF_ESTIMATE, LEAF_RANDOM)
    (a, info), (b, other) = fast.action_info(problem.initial_state()), slow.action_info(problem.initial_state())
    assert a == b and info["actions"] == other["actions"]
    for x, y in zip(_tree_arrays(fast), _tree_arrays(slow), strict=True):
        np.testing.assert_array_equal(x, y)
