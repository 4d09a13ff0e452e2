"""Light Dark 1-D (as in Sunberg & Kochenderfer, ICAPS 2018): localize in the light, then stop at the origin.

The state is an integer position; actions move by -10, -1, +1, +10 (cost 1 each) or stop (0), which ends the episode
with +100 at position 0 and -100 elsewhere. Observations are continuous, ``N(s, |s - 10| + 1e-4)`` (the second
argument is the standard deviation): precise near the light at 10, vague far from it. The start is uniform on
-30..30; discount 0.95.
"""

from __future__ import annotations

import attrs
import numpy as np

from pomdpkit import POMDP, Deterministic, DiscreteBayesUpdater, Distribution, Normal, Step, Uniform
from pomdpkit.compiled import CompiledLeaf, CompiledModel

TERMINAL = "terminal"


def _fewest_moves(moves: tuple, start: int, limit: int = 10_000) -> int:
    """The fewest non-zero moves from ``start`` to 0 (breadth-first over integer positions)."""
    steps = [m for m in moves if m != 0]
    frontier, seen, depth = {start}, {start}, 0
    while 0 not in frontier:
        frontier = {x + m for x in frontier for m in steps if abs(x + m) <= abs(start) + 2 * max(map(abs, steps))}
        frontier -= seen
        seen |= frontier
        depth += 1
        if depth > limit or not frontier:
            raise ValueError(f"0 cannot be reached from {start} with moves {moves}")
    return depth


class MDPValueLeaf:
    """A leaf estimator: ``problem.mdp_value(state)`` (Python) and the same values from a table (compiled), for
    ``make_solver(..., rollout=MDPValueLeaf(problem))``."""

    def __init__(self, problem: LightDark1D, reach: int = 200):
        self.problem = problem
        self.reach = reach
        values = np.array([problem.mdp_value(x) for x in range(-reach, reach + 1)])
        try:
            from .light_dark_kernels import table_leaf
        except ImportError:
            self.compiled_leaf = None
        else:
            self.compiled_leaf = CompiledLeaf(table_leaf, (values, np.array([float(reach)])))

    def __call__(self, state, depth_remaining: int, rng) -> float:
        return self.problem.mdp_value(state)


class _AnyObservation(Distribution):
    """The observation after the episode ended: uninformative (density 1 everywhere, sample 0.0)."""

    def sample(self, rng):
        return 0.0

    def pdf(self, value):
        return 1.0


@attrs.frozen
class LightDark1D(POMDP):
    """Localize with position-dependent observation noise, then stop at the origin."""

    light: float = 10.0
    min_noise: float = attrs.field(default=1e-4, validator=attrs.validators.gt(0.0))  # the std at the light
    goal_reward: float = 100.0
    miss_penalty: float = -100.0
    move_cost: float = -1.0
    start_range: int = 30
    moves: tuple = (-10, -1, 0, 1, 10)
    discount: float = attrs.field(default=0.95, validator=[attrs.validators.gt(0.0), attrs.validators.le(1.0)])

    def actions(self, state=None):
        return self.moves

    def initial_state(self) -> Uniform:
        return Uniform(tuple(range(-self.start_range, self.start_range + 1)))

    def is_terminal(self, state) -> bool:
        return state == TERMINAL

    def noise_std(self, position: float) -> float:
        """Observation standard deviation at ``position``."""
        return abs(position - self.light) + self.min_noise

    def transition(self, state, action):
        return Deterministic(TERMINAL if action == 0 else state + action)

    def observation(self, action, next_state):
        if next_state == TERMINAL:
            return _AnyObservation()
        return Normal(next_state, self.noise_std(next_state))

    def reward(self, state, action, next_state=None) -> float:
        if action == 0:
            return self.goal_reward if state == 0 else self.miss_penalty
        return self.move_cost

    def mdp_value(self, state) -> float:
        """The fully observable value of ``state``: the discounted return of the fewest moves to 0, then stop (the
        leaf value the POMCPOW authors use on this problem)."""
        if state == TERMINAL:
            return 0.0
        moves = _fewest_moves(tuple(self.moves), int(state))
        gamma = self.discount
        return self.move_cost * (1 - gamma**moves) / (1 - gamma) + gamma**moves * self.goal_reward

    def default_updater(self) -> DiscreteBayesUpdater:
        """Exact Bayes over the positions the prior holds (moves are deterministic, so there are never more
        than the prior's 61): cheaper than a filter of 1000 particles, and it cannot lose the true position, which a
        particle filter can (every particle inconsistent with an observation: a BeliefCollapseError)."""
        return DiscreteBayesUpdater(self)

    def default_rollout(self) -> MDPValueLeaf:
        """The solvers' leaf value when none is named: :meth:`mdp_value`, as the POMCPOW authors value leaves
        on this problem (``rollout="random"`` asks for random rollouts instead)."""
        return MDPValueLeaf(self)

    def gym_observation_encoding(self):
        """For ``pomdpkit.gym``: the observed position (m) as ``Box`` ``[z, 1.0]``; ``[0, 0]`` before the first
        action."""
        from pomdpkit.gym import VectorObservations

        return VectorObservations(1)

    def compiled_model(self):
        """The model as numba kernels (``pomdpkit.compiled``), or None without numba."""
        try:
            from . import light_dark_kernels as k
        except ImportError:
            return None
        data = (np.array([self.light, self.min_noise, self.goal_reward, self.miss_penalty, self.move_cost]),
                np.array(self.moves, dtype=float))
        return CompiledModel(k.light_dark_step, k.light_dark_is_terminal, data, self.moves, k.sample_states,
                             _state_of_vector, rollout_step=k.light_dark_move,
                             observe=k.light_dark_observe, observation_log_likelihood=k.light_dark_log_likelihood)

    def step(self, state, action, rng: np.random.Generator) -> Step:
        if action == 0:
            return Step(TERMINAL, 0.0, self.goal_reward if state == 0 else self.miss_penalty)
        s2 = state + action
        return Step(s2, s2 + (abs(s2 - self.light) + self.min_noise) * float(rng.standard_normal()), self.move_cost)


def _state_of_vector(vector) -> int | str:
    """``CompiledModel.from_vector``: the state a kernel vector [position, ended] stands for (module-level, so a
    planner built on the compiled model pickles)."""
    return TERMINAL if vector[1] != 0.0 else int(vector[0])
