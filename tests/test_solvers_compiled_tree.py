"""The compiled engine's tree: its record layout, and particles kept only where something reads them."""

import numpy as np
import pytest

import pomdpkit
from pomdpkit.problems.crying_baby import CryingBaby
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import POMCPSolver
from pomdpkit.solvers.compiled.tree import VectorTree


def test_a_nodes_hot_fields_share_one_block_and_survive_growth():
    tree = VectorTree(n_actions=3, state_size=1, histories=4, particles=8, init_n=1, init_q=0.5)
    for group in ((tree.a_value, tree.a_visits, tree.a_first_child), (tree.h_key, tree.h_visits, tree.h_sibling)):
        # interleaved fields: within each other's bounds, no element shared, one 16-byte record a node
        assert all(np.may_share_memory(group[0], x) and not np.shares_memory(group[0], x) for x in group[1:])
        assert all(x.strides == (16,) for x in group)
    assert list(tree.a_value[:3]) == [0.5, 0.5, 0.5] and list(tree.a_visits[:3]) == [1, 1, 1]
    assert list(tree.a_first_child) == [-1] * 12
    tree.a_value[4], tree.a_visits[4], tree.h_key[2], tree.h_sibling[2] = -2.25, 7, 5, 1
    assert tree.a_visits[3] == 0 and tree.a_value[5] == 0.0 and tree.h_visits[2] == 0  # no column leaks
    tree.grow(10, 10)
    assert tree.capacity[0] >= 1 + 10  # the root in use and room for 10 more
    assert (tree.a_value[4], tree.a_visits[4], tree.h_key[2], tree.h_sibling[2]) == (-2.25, 7, 5, 1)


@pytest.mark.parametrize("problem", [Tiger(), CryingBaby()], ids=["tiger", "crying-baby"])
def test_pomcp_keeps_no_particles_unless_read_and_searches_the_same(problem):
    """Root states from the belief and no tree in info: no state is stored below the root; the decisions and root
    statistics are those of the same search storing them (tree_in_info=True), to the bit."""
    infos = {}
    for shown in (False, True):
        planner = POMCPSolver(tree_queries=300, depth=10, exploration_constant=20.0, seed=4, tree_in_info=shown,
                              backend="numba").solve(problem)
        history = pomdpkit.simulate(problem, planner, max_steps=6, seed=2, keep_beliefs=False)
        infos[shown] = [(a["action"], a["n"], a["q"]) for info in history.action_infos for a in info["actions"]]
        infos[shown].append(history.discounted_return)
        assert (int(planner._tree.used[1]) > 0) == shown
    assert infos[False] == infos[True]


def test_table_root_draws_are_numpys_searchsorted():
    """The compiled inverse CDF picks what np.searchsorted(side="right") picks, boundaries included."""
    from pomdpkit.solvers.compiled.tabular import _inverse_cdf

    rng = np.random.default_rng(0)
    for size in (1, 2, 3, 17, 1000):
        cumulative = np.cumsum(rng.random(size))
        cumulative /= cumulative[-1]
        cumulative[-1] = np.inf
        values = rng.random(size)
        u = np.concatenate([rng.random(500), cumulative[:-1], [0.0]])  # exact boundaries go to the next entry
        out = np.empty((len(u), 1))
        _inverse_cdf(cumulative, values, u, out)
        assert (out[:, 0] == values[np.searchsorted(cumulative, u, side="right")]).all()
