"""The contract between a problem with compiled kernels and a compiled solver.

A solver written in numba cannot call a problem's Python ``step``: it calls numba-compiled functions on flat
float64 state vectors. A problem offers them by implementing ``compiled_model()`` and returning a
:class:`CompiledModel` (or None when its kernels are unavailable); a leaf estimator (a rollout) offers its own
by a ``compiled_leaf`` attribute holding a :class:`CompiledLeaf`. The solver then searches entirely inside
one compiled call per decision, and falls back on the Python path when either is missing
(``pomdpkit.solvers.dpw``, ``backend="auto"``).

The functions are ``numba.njit`` functions (``cache=True`` recommended); numba specializes the solver's kernel
for them, so a problem plugs in without the solver knowing it. Randomness comes from the caller's
``numpy.random.Generator``, handed to the kernels (numba supports Generator arguments and methods); a kernel
drawing many numbers per call (a rollout) can expand one draw of it into a fast inline stream
(``pomdpkit.compiled_random``, ~6 ns a normal against ~14.5 ns through the Generator).

This module needs neither numba nor numpy at import: it only describes the contract.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import attrs

CONTINUOUS = -1
"""The observation key of a draw from a continuous distribution: equal to no other observation, so a search
always gives it a new tree node (when widening allows)."""


def _is_callable(instance, attribute, value):
    if not callable(value):
        raise TypeError(f"{attribute.name} must be a numba-compiled function, got {type(value).__name__}")


def _is_tuple(instance, attribute, value):
    if not isinstance(value, tuple):
        raise TypeError(f"{attribute.name} must be a tuple of numpy arrays (the kernels' constants), "
                        f"got {type(value).__name__}")


@attrs.frozen
class CompiledModel:
    """A generative model as compiled functions on state vectors of shape (L,), float64.

    - ``step(state, action_index, rng, data) -> (next_state (L,), reward, observation_key)``: one sampled step;
      ``observation_key`` (int) is :data:`CONTINUOUS` for a continuous observation, else a number >= 0 that
      two observations from the same history and action share exactly when they are equal. ``step`` must
      not write to ``state`` (it may be a view into the solver's arrays).
    - ``is_terminal(state, data) -> bool``.
    - ``data``: the constant arrays the two functions read (a tuple, passed through unchanged).
    - ``actions``: the action values, in the order of ``action_index``.
    - ``sample_states(belief, count, rng) -> (count, L)`` array: ``count`` states drawn from a belief, in Python.
    - ``from_vector(vector) -> state``: a state vector as the problem's own state type (for the exported tree).
    """

    step: Any = attrs.field(validator=_is_callable)
    is_terminal: Any = attrs.field(validator=_is_callable)
    data: tuple = attrs.field(validator=_is_tuple)
    actions: tuple = attrs.field(converter=tuple)
    sample_states: Callable[[Any, int, Any], Any] = attrs.field(validator=_is_callable)
    from_vector: Callable[[Any], Any] = attrs.field(validator=_is_callable)


@attrs.frozen
class CompiledLeaf:
    """A compiled leaf value: ``estimate(state, depth_remaining, rng, data) -> float`` (the discounted return of a
    rollout from ``state`` for at most ``depth_remaining`` steps, say) with its constant arrays ``data``."""

    estimate: Any = attrs.field(validator=_is_callable)
    data: tuple = attrs.field(validator=_is_tuple)
