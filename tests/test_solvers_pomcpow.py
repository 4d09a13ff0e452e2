"""POMCPOW: weighted observation nodes in the one search loop.

- a node's draws follow its weights (hypothesis over weights; a fixed seed, 4 standard errors);
- with discrete observations its root value approaches the exact finite-horizon optimum, as POMCP's does;
- same seed, same tree; a problem without an observation density gets an error naming what to implement.
"""

import statistics
from bisect import bisect_right

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_solvers_returns import tiger_q

import pomdpkit
from pomdpkit import POMDP, Deterministic, Step
from pomdpkit.problems.light_dark import LightDark1D, MDPValueLeaf
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import POMCPOWSolver
from pomdpkit.solvers.search import _push_and_draw


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 10.0), min_size=1, max_size=6).filter(lambda w: sum(w) > 0.1))
def test_draws_follow_the_weights(weights):
    particles, rewards, cumulative = [], [], []
    for i, w in enumerate(weights[:-1]):
        particles.append(i)
        _push_and_draw(particles, rewards, cumulative, i, float(i), w, np.random.default_rng(0), bisect_right)
    rng, draws = np.random.default_rng(1), 4000
    counts = np.zeros(len(weights))
    particles.append(len(weights) - 1)
    state, reward = _push_and_draw(particles, rewards, cumulative, len(weights) - 1, len(weights) - 1.0,
                                   weights[-1], rng, bisect_right)
    assert state == reward  # a state comes with its own reward
    total = cumulative[-1]
    assert total == pytest.approx(sum(weights))
    for _ in range(draws):
        i = min(bisect_right(cumulative, rng.random() * total), len(cumulative) - 1)
        counts[i] += 1
    p = np.array(weights) / sum(weights)
    assert np.all(np.abs(counts / draws - p) <= 4 * np.sqrt(p * (1 - p) / draws) + 1e-12)


def test_discrete_observations_give_the_exact_finite_horizon_value():
    # Tiger at depth 3 with leaf 0 and observation widening that never limits (k 100, alpha 1): the weighted
    # nodes hold posterior-weighted states, so the root's listen value approaches the exact optimum 2.31 as
    # POMCP's does (tests/test_solvers_returns.py). One search's value has a heavy lower tail (seeds 0-11 gave
    # 2.89, 0.09, 1.89, 2.27, 2.48, 2.40, 2.12, 2.06, 2.51, 1.46, 2.47, -1.23, with Tiger's step drawing from a
    # block of uniforms; 2.44 ... 1.96 and once -0.18 before), so the test takes the median of seeds 0-4: within
    # 0.35 either side (before the states that produced the node's own observation were weighted 1, they were
    # weighted twice by it and the value was 5.2).
    tiger = Tiger()
    values = []
    for seed in range(5):
        planner = POMCPOWSolver(depth=3, tree_queries=20_000, rollout=0.0, exploration_constant=30.0,
                                k_observation=100.0, alpha_observation=1.0, seed=seed).solve(tiger)
        action, info = planner.action_info(planner.updater.initialize(tiger.initial_state()))
        assert action == "listen"
        values.append(info["actions"][0]["q"])
    exact = tiger_q(0.5, 3)
    assert abs(statistics.median(values) - exact[0]) <= 0.35, (values, exact)


def test_same_seed_same_tree_and_a_weighted_belief_below_the_root():
    problem = LightDark1D()

    def tree(seed):
        planner = POMCPOWSolver(tree_queries=300, depth=10, seed=seed, rollout=MDPValueLeaf(problem),
                                tree_in_info=True, backend="python").solve(problem)  # the Python tree's weights
        return planner, planner.action_info(problem.initial_state())[1]["tree"]

    (_, first), (_, again), (_, other) = tree(3), tree(3), tree(4)
    assert first.to_dict() == again.to_dict() and first.to_dict() != other.to_dict()
    search = first.tree
    weighted = [h for h in range(1, search.n_histories) if len(search.h_particles[h]) > 1]
    assert weighted, "observation nodes gather more than one state"
    for h in weighted:
        assert len(search.h_rewards[h]) == len(search.h_cumulative[h]) == len(search.h_particles[h])
        assert all(b >= a for a, b in zip(search.h_cumulative[h], search.h_cumulative[h][1:], strict=False))


class OnlyStep(POMDP):
    discount = 0.9

    def actions(self, state=None):
        return (0, 1)

    def initial_state(self):
        return Deterministic(0)

    def step(self, state, action, rng):
        return Step(state, float(rng.standard_normal()), 1.0)


def test_a_problem_without_an_observation_density_is_told_what_to_implement():
    with pytest.raises(TypeError, match=r"implement OnlyStep.observation\(action, next_state\), returning a "
                                        r"distribution with pdf\(observation\)"):
        pomdpkit.make_solver("pomcpow", tree_queries=10).solve(OnlyStep())


def test_compiled_and_python_backends_agree_in_distribution():
    # Light Dark from its initial belief, 300 queries, MDP-value leaves: the root Q of every action averaged over
    # 24 searches per backend (different random streams) agree within 4 standard errors of their difference.
    problem = LightDark1D()
    q = {}
    for backend in ("python", "numba"):
        planner = POMCPOWSolver(tree_queries=300, depth=10, seed=5, rollout=MDPValueLeaf(problem),
                                backend=backend).solve(problem)
        assert planner.backend == backend
        q[backend] = np.array([[a["q"] for a in planner.action_info(problem.initial_state())[1]["actions"]]
                               for _ in range(24)])
    difference = q["python"].mean(axis=0) - q["numba"].mean(axis=0)
    se = np.sqrt(q["python"].var(axis=0, ddof=1) / 24 + q["numba"].var(axis=0, ddof=1) / 24)
    assert np.all(np.abs(difference) <= 4 * se + 1e-9), (difference, se)
