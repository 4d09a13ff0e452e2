"""Belief updaters: ``initialize(prior) -> belief`` and ``update(belief, action, observation) -> belief``.

- :class:`DiscreteBayesUpdater`: the exact Bayes filter for problems with finite states and explicit parts;
- :class:`BootstrapParticleFilter`: weighted particles, weights from the observation likelihood, low-variance
  resampling when the effective sample size falls below a threshold;
- :class:`RejectionParticleFilter`: unweighted particles for problems that only have a generative model.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .distributions import Categorical, Particles
from .errors import MissingMethodError

if TYPE_CHECKING:  # the problem's default_updater() builds these: no import back at run time
    from .problem import POMDP


class Updater:
    """Interface of a belief updater."""

    def initialize(self, prior: Any) -> Any:
        """The initial belief from ``prior``: a distribution over states (``environment.prior()``, usually the
        problem's ``initial_state()``)."""
        raise NotImplementedError

    def update(self, belief: Any, action: Any, observation: Any) -> Any:
        """The belief after taking ``action`` in ``belief`` and receiving ``observation`` (a new object; ``belief``
        is not modified)."""
        raise NotImplementedError

    def seed(self, rng: np.random.Generator) -> None:
        """Use ``rng`` from now on (``simulate`` calls this at the start of every episode)."""
        if hasattr(self, "rng"):
            self.rng = rng


class BeliefCollapseError(RuntimeError):
    """Every particle is inconsistent with the observation: the filter cannot continue."""


def _rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


class DiscreteBayesUpdater(Updater):
    """Exact Bayes filter: b'(s') ∝ O(o | a, s') Σ_s T(s' | s, a) b(s). Beliefs are :class:`Categorical`."""

    def __init__(self, problem: POMDP):
        if not problem.has_explicit_model():
            raise MissingMethodError(
                f"the discrete Bayes filter needs {type(problem).__name__}.transition(), observation() and "
                "reward(); for a generative-only problem use RejectionParticleFilter"
            )
        self.problem = problem

    def initialize(self, prior: Any) -> Categorical:
        """The prior's finite support and probabilities as a :class:`Categorical` (``prior`` needs ``support()``
        and ``pdf``)."""
        return Categorical(tuple(prior.support()), [prior.pdf(s) for s in prior.support()])

    def update(self, belief: Categorical, action: Any, observation: Any) -> Categorical:
        """Exact Bayes: predict with ``transition``, weigh by ``observation(action, s').pdf(observation)``,
        normalize; raises :class:`BeliefCollapseError` when the observation has probability 0."""
        predicted: dict = {}
        for s, p in zip(belief.values, belief.probabilities, strict=True):
            if p == 0.0:
                continue
            t = self.problem.transition(s, action)
            for s2 in t.support():
                predicted[s2] = predicted.get(s2, 0.0) + p * t.pdf(s2)
        posterior = {s2: p * self.problem.observation(action, s2).pdf(observation) for s2, p in predicted.items()}
        total = sum(posterior.values())
        if total <= 0.0:
            raise BeliefCollapseError(
                f"observation {observation!r} has probability 0 under the belief after action {action!r}"
            )
        return Categorical(tuple(posterior), [p / total for p in posterior.values()])


def low_variance_resample(weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``n`` draws by systematic (low-variance) resampling of normalized ``weights`` (shape (m,))."""
    positions = (rng.random() + np.arange(n)) / n
    cumulative = np.cumsum(weights)
    cumulative[-1] = 1.0
    return np.searchsorted(cumulative, positions, side="right")


class BootstrapParticleFilter(Updater):
    """Bootstrap (sequential importance resampling) particle filter.

    Each particle is propagated with the generative model and reweighted by ``problem.observation(a, s').pdf(o)``.
    When the effective sample size falls below ``resample_threshold * n_particles`` the particles are resampled
    with low-variance resampling. When every weight vanishes the filter raises :class:`BeliefCollapseError`
    unless ``on_collapse="reinitialize"``, which restarts from ``problem.initial_state()`` (documented recovery).
    """

    def __init__(self, problem: POMDP, n_particles: int = 1000, rng: np.random.Generator | int | None = None,
                 resample_threshold: float = 0.5, on_collapse: str = "raise"):
        if n_particles < 1:
            raise ValueError(f"n_particles must be >= 1, got {n_particles}")
        if not 0.0 <= resample_threshold <= 1.0:
            raise ValueError(f"resample_threshold must be in [0, 1], got {resample_threshold}")
        if on_collapse not in ("raise", "reinitialize"):
            raise ValueError(f"on_collapse must be 'raise' or 'reinitialize', got {on_collapse!r}")
        if not problem.has_generative_model():
            raise MissingMethodError(f"{type(problem).__name__} needs step() or transition()/observation()/reward()")
        if not problem.has_observation_model():
            raise MissingMethodError(
                f"the bootstrap particle filter weighs particles by {type(problem).__name__}.observation(a, s').pdf(o);"
                " implement observation(), or use RejectionParticleFilter for a generative-only problem"
            )
        self.problem = problem
        self.n_particles = n_particles
        self.rng = _rng(rng)
        self.resample_threshold = resample_threshold
        self.on_collapse = on_collapse

    def initialize(self, prior: Any) -> Particles:
        """``n_particles`` equally weighted states drawn from ``prior``."""
        return Particles([prior.sample(self.rng) for _ in range(self.n_particles)])

    def update(self, belief: Particles, action: Any, observation: Any) -> Particles:
        """Propagate every particle with ``step`` (terminal ones stay), multiply its weight by
        ``observation(action, s').pdf(observation)``, resample (low variance) when the effective sample size falls
        below ``resample_threshold * n_particles``; when every weight is 0, see ``on_collapse``."""
        problem, rng = self.problem, self.rng
        terminal = problem.is_terminal
        states = [s if terminal(s) else problem.step(s, action, rng).next_state for s in belief.states]
        likelihood = np.array([problem.observation(action, s2).pdf(observation) for s2 in states])
        weights = belief.weights * likelihood
        if not weights.sum() > 0.0:
            if self.on_collapse == "reinitialize":
                return self.initialize(problem.initial_state())
            raise BeliefCollapseError(
                f"all {len(states)} particles have zero likelihood for observation {observation!r}; use more "
                "particles, or on_collapse='reinitialize'"
            )
        weights = weights / weights.sum()
        if 1.0 / np.sum(weights**2) < self.resample_threshold * self.n_particles:
            idx = low_variance_resample(weights, self.n_particles, rng)
            return Particles([states[i] for i in idx])
        return Particles(states, weights)


class RejectionParticleFilter(Updater):
    """Unweighted particle filter for generative-only problems: keep propagated particles whose simulated
    observation equals the real one (needs discrete observations). Tries at most ``max_tries * n_particles``
    propagations per update, then raises :class:`BeliefCollapseError`."""

    def __init__(self, problem: POMDP, n_particles: int = 1000, rng: np.random.Generator | int | None = None,
                 max_tries: int = 100):
        if n_particles < 1:
            raise ValueError(f"n_particles must be >= 1, got {n_particles}")
        self.problem = problem
        self.n_particles = n_particles
        self.rng = _rng(rng)
        self.max_tries = max_tries

    def initialize(self, prior: Any) -> Particles:
        """``n_particles`` equally weighted states drawn from ``prior``."""
        return Particles([prior.sample(self.rng) for _ in range(self.n_particles)])

    def update(self, belief: Particles, action: Any, observation: Any) -> Particles:
        """Step states drawn from ``belief`` and keep each next state whose simulated observation equals
        ``observation``, until ``n_particles`` are kept or ``max_tries * n_particles`` steps are spent (fewer
        kept particles are returned; none raises :class:`BeliefCollapseError`)."""
        kept: list = []
        for _ in range(self.max_tries * self.n_particles):
            next_state, simulated, _ = self.problem.step(belief.sample(self.rng), action, self.rng)
            if simulated == observation:
                kept.append(next_state)
                if len(kept) == self.n_particles:
                    return Particles(kept)
        if kept:
            return Particles(kept)
        raise BeliefCollapseError(
            f"no simulated observation matched {observation!r} in {self.max_tries * self.n_particles} tries; "
            "the rejection filter needs discrete observations — use BootstrapParticleFilter for continuous ones"
        )


def default_updater(problem: POMDP, rng: np.random.Generator | int | None = None) -> Updater:
    """Exact Bayes for finite explicit problems, a bootstrap particle filter for explicit observation models,
    a rejection filter for generative-only problems."""
    try:
        problem.states()
        finite = problem.has_explicit_model()
    except MissingMethodError:
        finite = False
    if finite:
        return DiscreteBayesUpdater(problem)
    if problem.has_observation_model():
        return BootstrapParticleFilter(problem, rng=rng)
    return RejectionParticleFilter(problem, rng=rng)
