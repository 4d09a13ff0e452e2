"""The problem contract: a POMDP is a generative model plus (optionally) its explicit parts.

A problem author subclasses :class:`POMDP` and implements either ``step`` (the generative model) or the
explicit parts ``transition``, ``observation`` and ``reward``; each falls back on the other where it can.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from .errors import MissingMethodError


class Step(NamedTuple):
    """One outcome of the generative model: ``(next_state, observation, reward)``.

    An immutable value type that is also a tuple: a named tuple rather than an attrs class because solvers create
    millions of them (about 1.2x more POMCP queries per CPU-second on Tiger), and so that plain 3-tuples unpack alike.
    """

    next_state: Any
    observation: Any
    reward: float


def as_step(result: Any) -> Step:
    """Accept a :class:`Step` or a plain 3-tuple from user code."""
    if isinstance(result, Step):
        return result
    try:
        next_state, observation, reward = result
    except (TypeError, ValueError):
        raise TypeError(
            f"step() must return pomdpkit.Step(next_state, observation, reward) or a 3-tuple, got {result!r}"
        ) from None
    return Step(next_state, observation, float(reward))


class POMDP:
    """Base class of a partially observable Markov decision process.

    Implement ``actions``, ``initial_state`` and either ``step`` or the explicit parts. ``discount`` is in (0, 1].
    """

    discount: float = 0.95

    # --- required ---------------------------------------------------------------------------------------
    def actions(self, state: Any = None) -> Sequence[Any]:
        """The finite sequence of actions (the same for every state unless a problem says otherwise)."""
        raise MissingMethodError(_missing(self, "actions", "return the finite sequence of actions"))

    def initial_state(self):
        """A Distribution over initial states (anything with ``sample(rng)``)."""
        raise MissingMethodError(_missing(self, "initial_state", "return a Distribution over start states"))

    # --- generative model, falling back on the explicit parts -------------------------------------------
    def step(self, state: Any, action: Any, rng: np.random.Generator) -> Step:
        """Sample ``Step(next_state, observation, reward)`` from ``state`` under ``action``."""
        if not self.has_explicit_model():
            raise MissingMethodError(
                _missing(self, "step", "implement step(state, action, rng), or all of transition(), "
                         "observation() and reward()")
            )
        next_state = self.transition(state, action).sample(rng)
        observation = self.observation(action, next_state).sample(rng)
        return Step(next_state, observation, float(self.reward(state, action, next_state)))

    def is_terminal(self, state: Any) -> bool:
        """Whether ``state`` ends the episode (default: never)."""
        return False

    # --- optional explicit parts ------------------------------------------------------------------------
    def transition(self, state: Any, action: Any):
        """Distribution over next states."""
        raise MissingMethodError(_missing(self, "transition", "return a Distribution over next states"))

    def observation(self, action: Any, next_state: Any):
        """Distribution over observations after ``action`` led to ``next_state``."""
        raise MissingMethodError(_missing(self, "observation", "return a Distribution over observations"))

    def reward(self, state: Any, action: Any, next_state: Any) -> float:
        """Immediate reward of the transition."""
        raise MissingMethodError(_missing(self, "reward", "return the immediate reward (a float)"))

    def states(self) -> Sequence[Any]:
        """The finite state space, for exact solvers and the discrete Bayes filter (optional)."""
        raise MissingMethodError(_missing(self, "states", "return the finite sequence of states"))

    def default_rollout(self) -> Any:
        """How the online solvers value a simulation's tail when the user names no ``rollout`` (optional): None
        (default) means uniformly random actions; a problem that knows better returns a rollout policy (an
        object with ``action(state, rng)``), a leaf estimator ``estimate(state, depth_remaining, rng) -> float``
        (with a ``compiled_leaf`` to run compiled) or a number."""
        return None

    # --- introspection ----------------------------------------------------------------------------------
    def has_explicit_model(self) -> bool:
        """True when the problem overrides transition, observation and reward."""
        return all(_overrides(self, name) for name in ("transition", "observation", "reward"))

    def has_observation_model(self) -> bool:
        """True when the problem overrides ``observation`` (what a particle filter weighs particles with)."""
        return _overrides(self, "observation")

    def has_generative_model(self) -> bool:
        """True when the problem can be simulated: it overrides ``step``, or has all the explicit parts."""
        return _overrides(self, "step") or self.has_explicit_model()

    def default_updater(self):
        """The belief updater a planner uses when none is named: exact for small discrete problems."""
        from .updaters import default_updater

        return default_updater(self)


def _overrides(problem: POMDP, name: str) -> bool:
    return getattr(type(problem), name) is not getattr(POMDP, name)


def _missing(problem: Any, method: str, fix: str) -> str:
    return f"{type(problem).__name__} does not implement {method}(): {fix}."
