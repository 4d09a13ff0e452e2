"""A problem written once, as numba kernels: compiled searches and the Python path run the same model.

A robot on a line walks towards a door at x = 4 (reward +10, each step -1); its moves are noisy and it observes
its position with Gaussian noise, a continuous observation, so the solver is POMCP-DPW. The problem is a
``KernelPOMDP``: it writes the step, the observation and the end as kernels, and its Python ``step`` (which the
``backend="python"`` search and ``simulate`` use) comes from them. The rollout has a Python ``__call__`` and a
``compiled_leaf``. ``backend="auto"`` picks the compiled search; ``backend="python"`` forces the plain one.
"""

import time

import numpy as np
from numba import njit

import pomdpkit as pk
from pomdpkit.compiled import CONTINUOUS
from pomdpkit.compiled_random import standard_normal

DOOR, MOVE_NOISE, SENSOR_NOISE = 4.0, 0.2, 0.5


@njit(cache=True)
def walk_step(state, action_index, stream, data, out):
    """state = [x (m), 1 once through the door]; action 0 steps back, 1 forward (1 m, with noise); the next
    state goes into ``out``."""
    out[0] = state[0] + (1.0 if action_index == 1 else -1.0) + MOVE_NOISE * standard_normal(stream)
    out[1], reward = state[1], -1.0
    if out[0] >= DOOR:
        out[1], reward = 1.0, 9.0
    return reward, CONTINUOUS  # the observation (a noisy position) never repeats


@njit(cache=True)
def walk_observe(next_state, action_index, stream, data):
    """The observation after a step: the position with Gaussian noise."""
    return np.array([next_state[0] + SENSOR_NOISE * standard_normal(stream)])


@njit(cache=True)
def walk_is_terminal(state, data):
    return state[1] != 0.0


@njit(cache=True)
def distance_leaf(state, depth, stream, data):
    return data[0][0] * max(DOOR - state[0], 0.0)  # -1 per metre still to walk


class Start(pk.Normal):
    """Where the robot starts: x ~ N(0, 1), not through the door yet."""

    def sample(self, rng):
        return (super().sample(rng), 0.0)


class Walk(pk.KernelPOMDP):
    discount = 0.95

    def initial_state(self):
        return Start(0.0, 1.0)

    def compiled_model(self):
        return pk.CompiledModel(walk_step, walk_is_terminal, (), (-1.0, 1.0), root_states, tuple,
                                observe=walk_observe, to_vector=np.asarray)


def root_states(belief, count, rng):
    """(count, 2) state vectors drawn from a belief (any distribution over states (x, done))."""
    return np.array([belief.sample(rng) for _ in range(count)], dtype=float)


class DistanceLeaf:
    compiled_leaf = pk.CompiledLeaf(distance_leaf, (np.array([-1.0]),))

    def __call__(self, state, depth_remaining, rng):
        return -max(DOOR - float(state[0]), 0.0)


problem = Walk()
belief = problem.initial_state()
for backend in ("numba", "python"):
    planner = pk.make_solver("pomcp-dpw", tree_queries=2000, depth=20, exploration_constant=5.0,
                             rollout=DistanceLeaf(), seed=0, backend=backend).solve(problem)
    if backend == "numba":
        planner.action_info(belief)  # compile once (a few seconds), outside the timing
    start = time.perf_counter()
    action, info = planner.action_info(belief)
    print(f"{info['backend']:>6}: action {action:+.0f} in {1e3 * (time.perf_counter() - start):6.1f} ms, "
          f"Q {[round(a['q'], 2) for a in info['actions']]}")
    assert action == 1.0, "walking towards the door is better than away from it"
