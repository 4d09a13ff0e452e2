"""PFT-DPW (Sunberg & Kochenderfer, ICAPS 2018): POMCP-DPW on the particle belief MDP.

The belief MDP of a POMDP has beliefs as its states: a step from a belief b (here m weighted particles) with
action a steps every particle, draws one observation o from a particle, reweights every next state by
``problem.observation(a, s').pdf(o)`` and earns the particles' weighted mean reward. Its next beliefs never
repeat, so double progressive widening bounds the beliefs below each action, and the one search loop runs on it
unchanged: PFT-DPW is :class:`ParticleBeliefMDP` plus the POMCP-DPW shape, not a new search. Leaves are valued by
the rollout from one particle drawn by weight. Compiled, the belief MDP is a compiled model built from the
problem's (:mod:`pomdpkit.solvers.compiled.belief_mdp`) and the same engine searches it.
"""

from __future__ import annotations

import itertools
from typing import Any

import attrs
import numpy as np

from pomdpkit import POMDP, Deterministic, Policy, Step

from .dispatch import ChoosesBackend
from .estimators import leaf_estimator
from .params import SearchShape, WideningParams, _positive_number, _unit_interval, integer_at_least, tree_shape
from .planner import ProblemUpdater, finite_actions, state_sampler
from .pomcpow import require_observation_density
from .search import TreeSearchPlanner


@attrs.frozen(eq=False)
class ParticleBelief:
    """m states with normalised ``weights`` (m,), and the reward of the belief-MDP step that produced them."""

    states: tuple
    weights: np.ndarray
    reward: float = 0.0


class ParticleBeliefMDP(POMDP):
    """The belief MDP of ``problem`` over :class:`ParticleBelief` states; its observation is a fresh token (a
    continuous one: no two next beliefs are the same)."""

    def __init__(self, problem: POMDP):
        self.problem = problem
        self.discount = problem.discount
        self._tokens = itertools.count()
        self._terminal = problem.is_terminal

    def actions(self, state: Any = None):
        return self.problem.actions()

    def is_terminal(self, belief: ParticleBelief) -> bool:
        return all(self._terminal(s) for s in belief.states)

    def step(self, belief: ParticleBelief, action: Any, rng: np.random.Generator) -> Step:
        problem = self.problem
        outcomes = [problem.step(s, action, rng) if not self._terminal(s) else Step(s, None, 0.0)
                    for s in belief.states]
        j = int(np.searchsorted(np.cumsum(belief.weights), rng.random() * 1.0, side="right"))
        observation = outcomes[min(j, len(outcomes) - 1)].observation
        rewards = np.array([o.reward for o in outcomes])
        reward = float(belief.weights @ rewards)
        likelihood = np.array([problem.observation(action, o.next_state).pdf(observation)
                               if not self._terminal(o.next_state) else 0.0 for o in outcomes], dtype=float)
        weights = belief.weights * likelihood
        total = weights.sum()
        weights = weights / total if total > 0 else np.full(len(outcomes), 1.0 / len(outcomes))
        return Step(ParticleBelief(tuple(o.next_state for o in outcomes), weights, reward), next(self._tokens),
                    reward)

    def reward(self, belief: ParticleBelief, action: Any, next_belief: ParticleBelief) -> float:
        """The reward of the step that produced ``next_belief`` (what a revisit at the widening limit earns)."""
        return next_belief.reward


class BeliefLeaf:
    """A leaf value of a particle belief: the problem's leaf estimator from one particle drawn by weight."""

    def __init__(self, estimate):
        self.estimate = estimate

    def __call__(self, belief: ParticleBelief, depth_remaining: int, rng: np.random.Generator) -> float:
        i = int(np.searchsorted(np.cumsum(belief.weights), rng.random(), side="right"))
        return self.estimate(belief.states[min(i, len(belief.states) - 1)], depth_remaining, rng)


@attrs.frozen(init=False, eq=False)
class PFTDPWSolver(ChoosesBackend, WideningParams):
    """PFT-DPW. ``particles`` (m, default 20, the authors' Light Dark setting) per belief node; otherwise the
    parameters of :class:`~pomdpkit.solvers.dpw.DPWSolver`, but k_observation 4 and alpha_observation 1/10 (they
    widen the next beliefs of an action; the authors' Light Dark settings): DPW's 10 and 1/2 give an action so
    many next beliefs that the tree stays a few steps deep (README, "Continuous observations")."""

    description = "PFT-DPW: POMCP-DPW on the particle belief MDP (Sunberg & Kochenderfer 2018)"

    k_observation: float = attrs.field(default=4.0, validator=_positive_number)
    alpha_observation: float = attrs.field(default=0.1, validator=_unit_interval)
    particles: int = attrs.field(default=20, validator=integer_at_least(1))

    def shape(self) -> SearchShape:
        return tree_shape(self, k_observation=float(self.k_observation),
                          alpha_observation=float(self.alpha_observation))

    def solve(self, problem: POMDP):
        """A planner for ``problem``, which must offer ``observation(action, next_state).pdf(o)``: compiled when
        the problem's compiled model has ``observe`` and ``observation_log_likelihood`` kernels and the rollout is
        random, a constant or compiled (``backend``), else :class:`PFTDPWPlanner`."""
        from .backend import chosen_parts

        solver = self.for_problem(problem)
        parts = chosen_parts(solver, problem, _compiled_belief_parts)
        if parts is not None:
            from .compiled.planner import CompiledPlanner

            return CompiledPlanner(_InnerSolver(solver, solver.rollout), problem, parts)
        require_observation_density(problem, type(self).__name__)
        return PFTDPWPlanner(solver, problem)

    def backend_for(self, problem: POMDP) -> str:
        """The backend ``solve(problem)`` runs, "numba" or "python", without building the planner."""
        from .backend import resolved_backend

        return resolved_backend(self, problem, _compiled_belief_parts)


def _compiled_belief_parts(solver: PFTDPWSolver, problem: POMDP):
    """The compiled belief MDP of ``problem`` and its leaf, or the reason (a sentence) why none applies."""
    from .backend import CompiledParts, compiled_parts

    base = compiled_parts(solver, problem)
    if isinstance(base, str):
        return base
    model = base.model
    if model.observe is None or model.observation_log_likelihood is None:
        return (f"{type(problem).__name__}.compiled_model() has no observe and observation_log_likelihood kernels, "
                "which the compiled particle belief MDP needs")
    from .compiled.belief_mdp import belief_model

    size = np.asarray(model.sample_states(problem.initial_state(), 1, np.random.default_rng(0))).shape[-1]
    beliefs, leaf = belief_model(model, solver.particles, int(size), base.leaf, float(problem.discount))
    if base.kind == "constant":
        return CompiledParts(beliefs, "constant", base.value)
    return CompiledParts(beliefs, "estimate", leaf=leaf)


class PFTDPWPlanner(ProblemUpdater, Policy):
    """Plans from a belief by searching the particle belief MDP from m particles drawn from it; ``info`` as the
    tree searches' (the exported tree's states are :class:`ParticleBelief`)."""

    backend = "python"

    def __init__(self, solver: PFTDPWSolver, problem: POMDP):
        self.solver, self.problem = solver, problem
        self.belief_mdp = ParticleBeliefMDP(problem)
        leaf = BeliefLeaf(leaf_estimator(solver.rollout, problem, finite_actions(problem)))
        self.search = TreeSearchPlanner(_InnerSolver(solver, leaf), self.belief_mdp)
        self.rng = self.search.rng

    def seed(self, rng: np.random.Generator) -> None:
        self.rng = self.search.rng = rng

    def reset(self) -> None:
        self.search.reset()

    def action_info(self, belief: Any) -> tuple[Any, dict]:
        draw = state_sampler(belief, self.rng)
        m = self.solver.particles
        root = ParticleBelief(tuple(draw() for _ in range(m)), np.full(m, 1.0 / m))
        return self.search.action_info(Deterministic(root))


class _InnerSolver:
    """The PFT-DPW configuration as the search loop reads it, with the belief leaf and no tree reuse (each
    decision searches from new particles)."""

    def __init__(self, solver: PFTDPWSolver, leaf: BeliefLeaf):
        self._solver, self.rollout = solver, leaf

    def __getattr__(self, name: str) -> Any:
        if name == "_solver":  # not set yet: an unpickled copy before its state is restored
            raise AttributeError(name)
        return getattr(self._solver, name)

    def shape(self) -> SearchShape:
        return attrs.evolve(self._solver.shape(), reuse_tree=False)
