"""Leaf values: how a simulation that leaves the tree is valued.

Every estimator is a callable ``(state, depth_remaining, rng) -> float``: the discounted return from ``state`` over
at most ``depth_remaining`` more steps (0 at a terminal state). :func:`leaf_estimator` builds one from the
``rollout`` parameter:

- None or "random": :class:`RandomRollout`, uniformly random actions (before this, a solver replaces None by
  the problem's ``default_rollout()`` when it offers one: ``SearchParams.for_problem``);
- an object with ``action(state, rng)``: :class:`PolicyRollout` with that rollout policy (acting on *states*);
- a callable ``estimate(state, depth_remaining, rng)``: used as is (a value function, a heuristic);
- a number: that constant leaf value.
"""

from __future__ import annotations

import inspect
import numbers
from collections.abc import Callable
from typing import Any

import numpy as np

from pomdpkit import POMDP

LeafEstimator = Callable[[Any, int, np.random.Generator], float]

_BLOCK = 4096  # uniforms drawn per refill: one numpy call instead of one per rollout step


def has_terminal_states(problem: POMDP) -> bool:
    """Whether the problem overrides ``is_terminal``; if not, simulations skip the check."""
    return type(problem).is_terminal is not POMDP.is_terminal


class RandomRollout:
    """Discounted return of uniformly random actions from ``actions`` (a finite sequence) until the depth limit
    or a terminal state."""

    def __init__(self, problem: POMDP, actions: tuple):
        self.step = problem.step
        self.is_terminal = problem.is_terminal if has_terminal_states(problem) else None
        self.discount = float(problem.discount)
        self.actions = actions
        self._choices = np.empty(len(actions), dtype=object)  # the actions, indexable by an array of indices
        for i, action in enumerate(actions):  # one by one: a tuple or array action stays one element
            self._choices[i] = action
        self._block: list = []  # random actions drawn ahead, a block at a time
        self._position = 0
        self._rng: np.random.Generator | None = None

    def __call__(self, state: Any, depth_remaining: int, rng: np.random.Generator) -> float:
        block, position = self._block, self._position
        if rng is not self._rng or position + depth_remaining > len(block):
            # a new Generator (a reseeded planner) or an exhausted block: draw a fresh block of actions from rng
            size = max(_BLOCK, depth_remaining)
            block = self._block = self._choices[(rng.random(size) * len(self.actions)).astype(np.intp)].tolist()
            position, self._rng = 0, rng
        self._position = position + depth_remaining  # actions a terminal state leaves unused are skipped
        step, is_terminal, gamma = self.step, self.is_terminal, self.discount
        total, weight = 0.0, 1.0
        for action in block[position:position + depth_remaining]:
            if is_terminal is not None and is_terminal(state):
                break
            state, _, reward = step(state, action, rng)
            total += weight * reward
            weight *= gamma
        return total


class PolicyRollout:
    """Discounted return of following ``policy.action(state, rng)`` until the depth limit or a terminal state."""

    def __init__(self, problem: POMDP, policy: Any):
        self.step = problem.step
        self.is_terminal = problem.is_terminal if has_terminal_states(problem) else None
        self.discount = float(problem.discount)
        self.choose = policy.action

    def __call__(self, state: Any, depth_remaining: int, rng: np.random.Generator) -> float:
        step, is_terminal, choose, gamma = self.step, self.is_terminal, self.choose, self.discount
        total, weight = 0.0, 1.0
        for _ in range(depth_remaining):
            if is_terminal is not None and is_terminal(state):
                break
            state, _, reward = step(state, choose(state, rng), rng)
            total += weight * reward
            weight *= gamma
        return total


class ConstantValue:
    """The same leaf value everywhere (0 is "no estimate")."""

    def __init__(self, value: float):
        self.value = float(value)

    def __call__(self, state: Any, depth_remaining: int, rng: np.random.Generator) -> float:
        return self.value


def _is_rollout_policy(rollout: Any) -> bool:
    return callable(getattr(rollout, "action", None))


def describe_rollout(rollout: Any) -> str:
    """The kind of a ``rollout`` parameter ("random", "policy", "estimator", "constant"); a TypeError otherwise."""
    if rollout is None or (isinstance(rollout, str) and rollout == "random"):
        return "random"
    if _is_rollout_policy(rollout):
        try:
            inspect.signature(rollout.action).bind(None, None)
        except TypeError:
            raise TypeError(
                f"rollout policy {type(rollout).__name__}.action must take (state, rng): rollouts act on sampled "
                "states, not beliefs (a pomdpkit.Policy acts on beliefs and cannot be a rollout policy)"
            ) from None
        except ValueError:  # a builtin without a signature: trust it
            pass
        return "policy"
    if callable(rollout):
        return "estimator"
    if isinstance(rollout, numbers.Real) and not isinstance(rollout, bool) and np.isfinite(rollout):
        return "constant"
    raise TypeError(
        f"rollout must be None (the problem's default_rollout(), else uniformly random), \"random\", an object "
        f"with action(state, rng) (a rollout policy), "
        f"a callable estimate(state, depth_remaining, rng) -> float (a leaf value), or a finite number (a constant "
        f"leaf value); got {rollout!r}"
    )


def leaf_estimator(rollout: Any, problem: POMDP, actions: tuple | None) -> LeafEstimator:
    """The estimator for the ``rollout`` parameter. ``actions`` is the finite action tuple a random rollout draws
    from (None when the actions are a space, in which case a random rollout samples the space)."""
    kind = describe_rollout(rollout)
    if kind == "random":
        if actions is None:
            space = problem.actions()
            return PolicyRollout(problem, SpaceSampler(space))
        return RandomRollout(problem, actions)
    if kind == "policy":
        return PolicyRollout(problem, rollout)
    if kind == "estimator":
        return rollout
    return ConstantValue(rollout)


class SpaceSampler:
    """A rollout policy (or DPW's next-action sampler) drawing actions from a space with ``sample(rng)``."""

    def __init__(self, space: Any):
        self.space = space

    def action(self, state: Any, rng: np.random.Generator) -> Any:
        return self.space.sample(rng)
