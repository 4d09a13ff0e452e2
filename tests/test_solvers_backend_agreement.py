"""The two POMCP backends search alike in distribution at the peer's Tiger settings, fresh and on a kept subtree.

Same algorithm, different random streams: over 150 seeds, the root's visit count and Q of every action, at the
first decision from the uniform belief and at the second (after listening and hearing left, on the kept subtree),
are compared with a two-sample Kolmogorov-Smirnov test per statistic (12 in all). Tolerance: every p-value
>= 0.001 (under agreement a spurious failure for a seed set has probability about 1.2 %; the seeds are fixed, so
the outcome is too). The same check must reject a Python backend that ignores ``init_n`` (visit counts and Q
values both move), so the comparison is not vacuous; the issue-12 note has the other mutations it catches.
"""

import attrs
import numpy as np
import pytest
from scipy import stats

from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import POMCPSolver

pytest.importorskip("numba")

SEEDS = 150
SETTINGS = dict(tree_queries=500, depth=20, exploration_constant=50.0, init_n=1)  # the peer's, at 500 queries
TOLERANCE = 1e-3


def root_statistics(backend: str, ignore_init_n: bool = False) -> np.ndarray:
    """(SEEDS, 12): visits of each action at decisions 1 and 2, then Q of each action at decisions 1 and 2."""
    problem = Tiger()
    rows = []
    for seed in range(SEEDS):
        planner = POMCPSolver(backend=backend, seed=seed, **SETTINGS).solve(problem)
        if ignore_init_n:  # the mutation the check must catch: new action nodes at 0 visits
            planner.shape = attrs.evolve(planner.shape, init_n=0)
        belief = planner.updater.initialize(problem.initial_state())
        _, first = planner.action_info(belief)
        belief = planner.updater.update(belief, "listen", "hear-left")
        planner.observe("listen", "hear-left", belief)
        _, second = planner.action_info(belief)
        rows.append([a["n"] for a in first["actions"]] + [a["n"] for a in second["actions"]]
                    + [a["q"] for a in first["actions"]] + [a["q"] for a in second["actions"]])
    return np.array(rows, float)


def p_values(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([stats.ks_2samp(a[:, j], b[:, j]).pvalue for j in range(a.shape[1])])


@pytest.fixture(scope="module")
def compiled() -> np.ndarray:
    return root_statistics("numba")


def test_backends_agree_in_distribution_on_root_visits_and_values(compiled):
    p = p_values(compiled, root_statistics("python"))
    assert np.all(p >= TOLERANCE), p


def test_the_comparison_rejects_a_backend_that_ignores_init_n(compiled):
    p = p_values(compiled, root_statistics("python", ignore_init_n=True))
    assert np.all(p[:6] < TOLERANCE) and np.all(p[6:] < TOLERANCE), p  # visit counts and Q values alike
