"""UniformBlock (uniforms drawn from the caller's Generator a block at a time) and the teaching problems' steps
that use it: exact numbers where they exist, frequencies against the explicit model within 4 standard errors."""

import copy
import pickle

import numpy as np
import pytest
from scipy import stats

from pomdpkit.problems.crying_baby import CryingBaby
from pomdpkit.problems.rocksample import RockSample
from pomdpkit.problems.tiger import Tiger
from pomdpkit.uniforms import UniformBlock


def test_the_numbers_are_the_generators_own_block():
    block, rng = UniformBlock(size=8), np.random.default_rng(5)
    drawn = [block.draw(rng) for _ in range(12)]
    expected = np.random.default_rng(5).random(16).tolist()
    assert drawn == expected[7::-1] + expected[15:11:-1]  # each block used from its end


def test_another_generator_drops_the_rest_of_the_block():
    block, a, b = UniformBlock(size=4), np.random.default_rng(1), np.random.default_rng(2)
    assert block.draw(a) == np.random.default_rng(1).random(4)[-1]
    assert block.draw(b) == np.random.default_rng(2).random(4)[-1]
    assert block.draw(a) == np.random.default_rng(1).random(8)[-1]  # a's first block was dropped


@pytest.mark.parametrize("duplicate", [pickle.loads, copy.deepcopy, copy.copy], ids=["pickle", "deepcopy", "copy"])
def test_a_duplicated_block_starts_empty(duplicate):
    block, rng = UniformBlock(size=4), np.random.default_rng(3)
    block.draw(rng)
    twin = duplicate(pickle.dumps(block)) if duplicate is pickle.loads else duplicate(block)
    assert twin.size == 4
    assert twin.draw(rng) == np.random.default_rng(3).random(8)[-1]


def test_draws_are_uniform_and_uncorrelated():
    block, rng = UniformBlock(size=100), np.random.default_rng(0)
    u = np.array([block.draw(rng) for _ in range(20_000)])
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 4 / np.sqrt(len(u))


@pytest.mark.parametrize("size", [0, -3, 2.5, True])
def test_a_bad_size_is_refused_with_the_rule(size):
    with pytest.raises(ValueError, match="UniformBlock size must be an integer >= 1"):
        UniformBlock(size)


def joint(problem, state, action) -> dict:
    """P(next state, observation) of the explicit model."""
    out = {}
    t = problem.transition(state, action)
    for s2, p in zip(t.support(), (t.pdf(v) for v in t.support()), strict=True):
        o = problem.observation(action, s2)
        for obs in o.support():
            out[(s2, obs)] = out.get((s2, obs), 0.0) + p * o.pdf(obs)
    return out


PAIRS = [(Tiger(), s, a) for s in Tiger().states() for a in Tiger().actions()]
PAIRS += [(CryingBaby(), s, a) for s in CryingBaby().states() for a in CryingBaby().actions()]
ROCKS = RockSample()
PAIRS += [(ROCKS, s, a) for s in ((2, 0, (True,) * 8), (0, 3, (False, True) * 4), (6, 3, (True,) * 8))
          for a in ("north", "east", "sample", "check-0", "check-3", "check-7")]


@pytest.mark.parametrize("problem, state, action", PAIRS, ids=lambda v: str(v)[:20])
def test_step_follows_the_explicit_model(problem, state, action):
    rng, n = np.random.default_rng(11), 4000
    counts: dict = {}
    for _ in range(n):
        s2, o, r = problem.step(state, action, rng)
        assert r == problem.reward(state, action, s2)
        counts[(s2, o)] = counts.get((s2, o), 0) + 1
    p = joint(problem, state, action)
    assert set(counts) <= {k for k, v in p.items() if v > 0}
    for key, prob in p.items():
        assert abs(counts.get(key, 0) / n - prob) <= 4 * np.sqrt(prob * (1 - prob) / n) + 1e-12, (key, counts)
