"""The compiled tabular model behind POMCP's numba backend: exact tables, clear refusals."""

import numpy as np
import pytest

from pomdpkit.problems.crying_baby import CryingBaby
from pomdpkit.problems.light_dark import LightDark1D
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import NotTabularError, compile_tabular


def row(start, values, cumulative, r):
    k = slice(start[r], start[r + 1])
    return values[k].tolist(), cumulative[k].tolist()


def test_tiger_tables_are_exact():
    m = compile_tabular(Tiger())
    assert m.states == ("tiger-left", "tiger-right") and m.actions == ("listen", "open-left", "open-right")
    assert set(m.observations) == {"hear-left", "hear-right"}
    n_a = len(m.actions)
    left, listen, open_left = 0, 0, 1
    assert row(m.t_start, m.t_next, m.t_cumulative, left * n_a + listen) == ([left], [np.inf])
    assert row(m.t_start, m.t_next, m.t_cumulative, left * n_a + open_left) == ([0, 1], [0.5, np.inf])
    k = m.t_start[left * n_a + open_left]
    assert m.t_reward[k:k + 2].tolist() == [-100.0, -100.0]  # opening the tiger's door, whatever comes next
    hear_left = m.observation_index["hear-left"]
    values, cumulative = row(m.o_start, m.o_value, m.o_cumulative, listen * len(m.states) + left)
    assert values[0] == hear_left and cumulative == [pytest.approx(0.85), np.inf]
    assert not m.terminal.any() and m.discount == 0.95


def test_zero_probability_outcomes_are_left_out():
    m = compile_tabular(CryingBaby())
    feed = m.actions.index("feed")
    for s in range(len(m.states)):
        values, _ = row(m.t_start, m.t_next, m.t_cumulative, s * len(m.actions) + feed)
        assert values == [m.state_index["sated"]]


def test_problems_without_finite_tables_are_refused():
    with pytest.raises(NotTabularError, match="has no finite states"):
        compile_tabular(LightDark1D())
    with pytest.raises(NotTabularError, match="more than max_rows=3"):
        compile_tabular(Tiger(), max_rows=3)


# --- the tables' random leaf: the engine's random rollout, the same numbers ------------------------------------------
numba = pytest.importorskip("numba")

from pomdpkit.compiled_random import seeded_stream  # noqa: E402
from pomdpkit.problems.rocksample import RockSample  # noqa: E402
from pomdpkit.solvers import POMCPSolver  # noqa: E402
from pomdpkit.solvers.compiled import engine  # noqa: E402
from pomdpkit.solvers.compiled.tabular import (  # noqa: E402
    compiled_tabular_model,
    tabular_is_terminal,
    tabular_random_leaf,
    tabular_transition,
)

LEAF_PROBLEMS = [Tiger(), CryingBaby(), RockSample(size=3, rocks=2)]  # RockSample: a terminal state (the exit)


@numba.njit
def _generic_rollout(state, steps, n_actions, gamma, stream, data):
    here, there = np.empty(1), np.empty(1)
    return engine.random_rollout(tabular_transition, tabular_is_terminal, data, state, steps, n_actions, gamma,
                                 stream, here, there)


@pytest.mark.parametrize("problem", LEAF_PROBLEMS, ids=lambda p: type(p).__name__)
def test_tables_random_leaf_is_the_generic_rollout_bit_for_bit(problem):
    model = compiled_tabular_model(compile_tabular(problem))
    gamma = float(problem.discount)
    n_states, n_actions = (int(v) for v in model.data[8])
    assert model.data[7].any() == isinstance(problem, RockSample)  # a rollout that can end early
    rng = np.random.default_rng(7)
    for _ in range(300):
        state = np.array([float(rng.integers(n_states))])
        steps, seed = int(rng.integers(0, 40)), int(rng.integers(2**62))
        mine, theirs = seeded_stream(seed), seeded_stream(seed)
        value = tabular_random_leaf(state, steps, mine, (model.data, np.array([gamma])))
        assert value == _generic_rollout(state, steps, n_actions, gamma, theirs, model.data)
        assert np.array_equal(mine, theirs)  # the same draws consumed: the search's next numbers agree too


@pytest.mark.parametrize("problem", LEAF_PROBLEMS[:2], ids=lambda p: type(p).__name__)
def test_search_with_the_tables_leaf_matches_the_generic_one(problem):
    import attrs

    from pomdpkit.solvers.backend import compiled_parts
    from pomdpkit.solvers.compiled.planner import CompiledPlanner

    solver = POMCPSolver(tree_queries=3000, depth=25, exploration_constant=20.0, backend="numba", seed=3)
    parts = compiled_parts(solver, problem)
    assert parts.model.random_leaf is tabular_random_leaf and parts.kind == "random"
    generic = attrs.evolve(parts, model=attrs.evolve(parts.model, random_leaf=None))
    fast, slow = CompiledPlanner(solver, problem, parts), CompiledPlanner(solver, problem, generic)
    belief = fast.updater.initialize(problem.initial_state())
    for _ in range(3):  # tree reuse follows observe: a second and third search from the same belief, fresh each
        fast.reset(), slow.reset()
        (a, info), (b, other) = fast.action_info(belief), slow.action_info(belief)
        assert a == b and info["actions"] == other["actions"] and info["max_depth"] == other["max_depth"]
