"""Solver configurations: validated on construction, clear errors, reachable by name."""

import math

import numpy as np
import pytest

import pomdpkit
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import RAISE, UCB1, DPWSolver, NormalizedUCB, POMCPSolver, RolloutSolver

ALL = [RolloutSolver, POMCPSolver, DPWSolver]
TREES = [POMCPSolver, DPWSolver]


@pytest.mark.parametrize("name, cls", [("rollout", RolloutSolver), ("pomcp", POMCPSolver), ("pomcp-dpw", DPWSolver)])
def test_make_solver_builds_the_registered_config(name, cls):
    solver = pomdpkit.make_solver(name, depth=7, tree_queries=50, seed=3)
    assert type(solver) is cls
    assert (solver.depth, solver.tree_queries, solver.seed) == (7, 50, 3)
    assert isinstance(cls.description, str) and "\n" not in cls.description


def test_documented_defaults():
    s = POMCPSolver()
    assert (s.depth, s.exploration_constant, s.tree_queries, s.max_time) == (20, None, 1000, math.inf)
    assert s.selection() == NormalizedUCB(2.0) and POMCPSolver(exploration_constant=20).selection() == UCB1(20)
    assert (s.rollout, s.init_n, s.init_q, s.default_action, s.tree_in_info) == (None, 0, 0.0, RAISE, False)
    d = DPWSolver()
    assert (d.k_observation, d.alpha_observation, d.k_action, d.alpha_action, d.next_action) == (10.0, 0.5, 10.0,
                                                                                                  0.5, None)


@pytest.mark.parametrize("cls", TREES)
@pytest.mark.parametrize("params, fragment", [
    ({"exploration_constant": -1.0}, "exploration_constant must be a finite number >= 0"),
    ({"exploration_constant": math.inf}, "exploration_constant must be a finite number >= 0"),
    ({"exploration_constant": math.nan}, "exploration_constant must be a finite number >= 0"),
    ({"init_q": -math.inf}, "init_q must be a finite number"),
    ({"criterion": "ucb2"}, "criterion must be None"),
    ({"tree_queries": 0}, "tree_queries must be an integer >= 1"),
    ({"depth": 0}, "depth must be an integer >= 1"),
    ({"depth": 2.5}, "depth must be an integer >= 1"),
    ({"max_time": 0}, "max_time must be a time in seconds > 0"),
    ({"init_n": -1}, "init_n must be an integer >= 0"),
    ({"init_q": math.nan}, "init_q must be a finite number"),
    ({"seed": -2}, "seed must be a non-negative integer"),
    ({"rng": 5}, "rng must be a numpy.random.Generator"),
    ({"min_particles": 0}, "min_particles must be an integer >= 1"),
    ({"root_states": "tree"}, "root_states must be 'belief' or 'particles'"),
])
def test_bad_values_are_rejected_with_the_rule(cls, params, fragment):
    with pytest.raises(ValueError, match=fragment):
        cls(**params)


@pytest.mark.parametrize("name", ["alpha_observation", "alpha_action"])
@pytest.mark.parametrize("value", [-0.1, 1.5])
def test_alpha_outside_unit_interval_is_rejected(name, value):
    with pytest.raises(ValueError, match=f"{name} must be in \\[0, 1\\], got {value}"):
        DPWSolver(**{name: value})


@pytest.mark.parametrize("name", ["k_observation", "k_action"])
def test_widening_k_must_be_positive(name):
    for bad in (0.0, math.inf):
        with pytest.raises(ValueError, match=f"{name} must be a finite number > 0"):
            DPWSolver(**{name: bad})


@pytest.mark.parametrize("cls, typo, suggestion", [
    (POMCPSolver, "dpeth", "depth"),
    (POMCPSolver, "exploration_const", "exploration_constant"),
    (DPWSolver, "alpha_obs", "alpha_observation"),
    (RolloutSolver, "tree_querys", "tree_queries"),
])
def test_unknown_names_get_a_did_you_mean(cls, typo, suggestion):
    with pytest.raises(TypeError, match=f"no parameter '{typo}'. Did you mean '{suggestion}'"):
        cls(**{typo: 1})


def test_parameters_that_do_not_apply_are_unknown():
    with pytest.raises(TypeError, match="RolloutSolver has no parameter 'exploration_constant'"):
        RolloutSolver(exploration_constant=3.0)
    with pytest.raises(TypeError, match="POMCPSolver has no parameter 'k_observation'"):
        POMCPSolver(k_observation=3.0)


def test_seed_and_rng_together_are_rejected():
    with pytest.raises(ValueError, match="give seed or rng, not both"):
        POMCPSolver(seed=1, rng=np.random.default_rng(1))


@pytest.mark.parametrize("cls", ALL)
def test_rollout_must_be_one_of_the_four_kinds(cls):
    with pytest.raises(TypeError, match="rollout must be None"):
        cls(rollout="greedy")


@pytest.mark.parametrize("name", ["rollout", "pomcp", "pomcp-dpw", "pomcpow", "pft-dpw"])
@pytest.mark.parametrize("backend", ["python", "auto"])
def test_a_problem_default_rollout_fills_rollout_none_and_random_overrides_it(name, backend):
    from pomdpkit.problems.light_dark import LightDark1D, MDPValueLeaf

    problem = LightDark1D()
    planner = pomdpkit.make_solver(name, tree_queries=10, seed=0, backend=backend).solve(problem)
    chosen = planner.solver.rollout
    assert isinstance(chosen, MDPValueLeaf) and chosen.problem is problem
    explicit = pomdpkit.make_solver(name, tree_queries=10, seed=0, backend=backend, rollout="random")
    assert explicit.solve(problem).solver.rollout == "random"
    assert pomdpkit.make_solver(name, tree_queries=10, seed=0).solve(Tiger()).solver.rollout is None


def test_rollout_policy_acting_on_beliefs_is_rejected():
    policy = pomdpkit.RandomPolicy(Tiger(), rng=0)  # action(belief): not a rollout policy
    with pytest.raises(TypeError, match="must take \\(state, rng\\)"):
        POMCPSolver(rollout=policy)


def test_backend_is_validated():
    with pytest.raises(ValueError, match="backend must be one of 'auto', 'python', 'numba'"):
        POMCPSolver(backend="cython")


def test_configs_are_frozen():
    solver = POMCPSolver()
    with pytest.raises(AttributeError):
        solver.depth = 3


def test_solve_rejects_what_is_not_a_problem():
    with pytest.raises(TypeError, match="needs a pomdpkit.POMDP"):
        POMCPSolver(backend="python").solve(object())


def test_solve_rejects_a_problem_without_a_generative_model():
    class NoModel(pomdpkit.POMDP):
        def actions(self, state=None):
            return (0, 1)

    with pytest.raises(TypeError, match="implement step"):
        DPWSolver().solve(NoModel())


@pytest.mark.parametrize("criterion", [UCB1, NormalizedUCB])
@pytest.mark.parametrize("c", [math.inf, -math.inf, math.nan, -1.0])
def test_a_criterion_refuses_a_constant_that_is_not_finite_and_at_least_zero(criterion, c):
    with pytest.raises(ValueError, match=f"{criterion.__name__}.c must be a finite number >= 0, got {c}"):
        criterion(c=c)


def test_make_solver_refuses_an_infinite_exploration_constant_in_one_line():
    with pytest.raises(ValueError) as error:
        pomdpkit.make_solver("pomcp", exploration_constant=float("inf"))
    assert "\n" not in str(error.value) and "got inf" in str(error.value)
