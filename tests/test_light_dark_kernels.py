"""Light Dark's compiled kernels compute what its Python step computes (moves, rewards, the end, the keys)."""

import numpy as np
import pytest

from pomdpkit.compiled import CONTINUOUS
from pomdpkit.problems.light_dark import TERMINAL, LightDark1D

pytest.importorskip("numba")

from pomdpkit.compiled_random import seeded_stream  # noqa: E402 (needs numba)


@pytest.mark.parametrize("position", [-30, -1, 0, 1, 10, 25])
def test_kernels_agree_with_the_python_step(position):
    problem = LightDark1D()
    model = problem.compiled_model()
    out = np.empty(2)
    for index, action in enumerate(problem.actions()):
        step = problem.step(position, action, np.random.default_rng(0))
        reward, key = model.step(np.array([float(position), 0.0]), index, seeded_stream(0), model.data, out)
        assert model.from_vector(out) == step.next_state and reward == step.reward
        assert key == (0 if step.next_state == TERMINAL else CONTINUOUS)
        rollout_reward, _ = model.rollout_step(np.array([float(position), 0.0]), index, None, model.data, out)
        assert rollout_reward == step.reward and model.from_vector(out) == step.next_state
    assert model.is_terminal(np.array([0.0, 1.0]), model.data) and not model.is_terminal(out * 0, model.data)


def test_root_states_follow_the_belief():
    problem = LightDark1D()
    states = problem.compiled_model().sample_states(problem.initial_state(), 61_000, np.random.default_rng(1))
    counts = np.bincount((states[:, 0] + 30).astype(int), minlength=61)
    assert states.shape == (61_000, 2) and not states[:, 1].any()
    assert counts.min() > 1000 - 4 * 32 and counts.max() < 1000 + 4 * 32  # uniform on -30..30, 4 sigma
