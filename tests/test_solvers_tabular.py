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
