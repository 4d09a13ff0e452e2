"""The contract between a problem with compiled kernels and the compiled search engine.

A solver written in numba cannot call a problem's Python ``step``: it calls numba-compiled functions on flat
float64 state vectors. A problem offers them by implementing ``compiled_model()`` and returning a
:class:`CompiledModel` (or None when its kernels are unavailable); a rollout offers a compiled leaf value by a
``compiled_leaf`` attribute holding a :class:`CompiledLeaf`. The solvers (``rollout``, ``pomcp``, ``pomcp-dpw``)
then search entirely inside one compiled call per decision; without a compiled leaf they use a compiled random
rollout over the model's own ``step`` (or a constant leaf value), so a plain swap of solvers stays compiled.

The functions are ``numba.njit`` functions (``cache=True`` recommended); numba specializes the engine for them, so
a problem plugs in without the solver knowing it. Randomness: every kernel the engine calls takes a ``stream``,
a fast random stream of ``pomdpkit.compiled_random`` (a uint64 array of shape (4,)) that the engine seeds ONCE
per search from the caller's ``numpy.random.Generator``; a kernel draws from it with ``uniform(stream)``,
``integers(stream, n)`` or ``standard_normal(stream)`` (inlined, ~2 ns and ~6 ns, against ~8 ns and ~14.5 ns
through a Generator), so the same seed gives the same tree. From Python, ``compiled_random.stream_from(rng)``
makes a stream to call a kernel with.

This module needs neither numba nor numpy at import: it only describes the contract.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import attrs

CONTINUOUS = -1
"""The observation key of a draw from a continuous distribution: equal to no other observation, so a search
always gives it a new tree node (when widening allows)."""


def _is_callable(instance, attribute, value):
    if not callable(value):
        raise TypeError(f"{attribute.name} must be a numba-compiled function, got {type(value).__name__}")


def _kernel_taking(*names: str):
    """A validator: a compiled function taking exactly ``names`` (checked on its Python source function), its
    random numbers from a ``stream`` (a kernel of the contract before streams took a Generator named ``rng``)."""

    def check(instance, attribute, value):
        if value is None and attribute.default is None:
            return
        _is_callable(instance, attribute, value)
        function = getattr(value, "py_func", value)
        try:
            parameters = list(inspect.signature(function).parameters)
        except (TypeError, ValueError):  # no signature to read: trust it
            return
        where = f"{type(instance).__name__}.{attribute.name}"
        name = getattr(function, "__name__", function)
        if len(parameters) != len(names):
            raise TypeError(f"{where} must take ({', '.join(names)}), but {name} takes ({', '.join(parameters)}): "
                            + _STEP_HINT * (len(names) == 5))
        if "stream" in names and parameters[names.index("stream")] == "rng":
            raise TypeError(f"{where}: {name} takes rng, but kernels now take stream (a pomdpkit.compiled_random "
                            "stream): rename rng to stream and draw with uniform(stream) or "
                            "standard_normal(stream) from pomdpkit.compiled_random")

    return check


_STEP_HINT = "write the next state into out and return (reward, observation_key)"


def _optional_callable(instance, attribute, value):
    if value is not None and not callable(value):
        raise TypeError(f"{attribute.name} must be a function or None, got {type(value).__name__}")


def _is_tuple(instance, attribute, value):
    if not isinstance(value, tuple):
        raise TypeError(f"{attribute.name} must be a tuple of numpy arrays (the kernels' constants), "
                        f"got {type(value).__name__}")


@attrs.frozen
class CompiledModel:
    """A generative model as compiled functions on state vectors of shape (L,), float64.

    - ``step(state, action_index, stream, data, out) -> (reward, observation_key)``: one sampled step, its random
      numbers drawn from ``stream`` (see the module docstring), the next state written into ``out`` (shape
      (L,), never the same array as ``state``; ``state`` itself must not be written).
      ``observation_key`` (int) is :data:`CONTINUOUS` for a continuous observation, else a number >= 0 that two
      observations from the same history and action share exactly when they are equal.
    - ``is_terminal(state, data) -> bool``.
    - ``data``: the constant arrays the two functions read (a tuple, passed through unchanged).
    - ``actions``: the action values, in the order of ``action_index``.
    - ``sample_states(belief, count, rng) -> (count, L)`` array: ``count`` states drawn from a belief, in Python.
    - ``from_vector(vector) -> state``: a state vector as the problem's own state type (for the exported tree).
    - ``observation_key(observation) -> int | None`` (optional, Python): the key ``step`` gives a real
      observation, or None when it has none; with it the search keeps the subtree of a real step (tree reuse).
    - ``rollout_step`` (optional): ``step``'s signature and next state, without drawing the observation (its
      key is ignored), for the random rollouts below the tree, which need only (s', r); default ``step``.
    - ``observe`` (optional): ``observe(next_state, action_index, stream, data) -> observation`` (a float64 array),
      the observation a step to ``next_state`` emits; with ``to_vector`` (optional, Python: a state as its
      vector) it lets :class:`KernelPOMDP` derive the Python ``step`` from the kernels, so the model is written
      once.
    - ``observation_log_likelihood`` (optional): ``(observation, action_index, next_state, data) -> float``,
      log p(observation | action, next_state); with ``observe`` it lets POMCPOW search compiled.
    - ``random_leaf`` (optional): ``random_leaf(state, depth_remaining, stream, leaf_data) -> float`` with
      ``leaf_data = (data, numpy.array([discount]))``: the search's default leaf, the uniformly random rollout over
      ``rollout_step``, written for this model, with the same draws in the same order and so the same value bit for
      bit; the search calls it in place of its generic rollout (the tables' keeps the state index and the stream in
      registers).
    """

    step: Any = attrs.field(validator=_kernel_taking("state", "action_index", "stream", "data", "out"))
    is_terminal: Any = attrs.field(validator=_kernel_taking("state", "data"))
    data: tuple = attrs.field(validator=_is_tuple)
    actions: tuple = attrs.field(converter=tuple)
    sample_states: Callable[[Any, int, Any], Any] = attrs.field(validator=_is_callable)
    from_vector: Callable[[Any], Any] = attrs.field(validator=_is_callable)
    observation_key: Callable[[Any], int | None] | None = attrs.field(default=None, validator=_optional_callable)
    rollout_step: Any = attrs.field(default=None,
                                    validator=_kernel_taking("state", "action_index", "stream", "data", "out"))
    observe: Any = attrs.field(default=None,
                               validator=_kernel_taking("next_state", "action_index", "stream", "data"))
    to_vector: Callable[[Any], Any] | None = attrs.field(default=None, validator=_optional_callable)
    observation_log_likelihood: Any = attrs.field(
        default=None, validator=_kernel_taking("observation", "action_index", "next_state", "data"))
    random_leaf: Any = attrs.field(default=None,
                                   validator=_kernel_taking("state", "depth_remaining", "stream", "leaf_data"))


@attrs.frozen
class CompiledLeaf:
    """A compiled leaf value: ``estimate(state, depth_remaining, stream, data) -> float`` (the discounted return of
    a rollout from ``state`` for at most ``depth_remaining`` steps, say, its random numbers from ``stream``) with
    its constant arrays ``data``."""

    estimate: Any = attrs.field(validator=_kernel_taking("state", "depth_remaining", "stream", "data"))
    data: tuple = attrs.field(validator=_is_tuple)
