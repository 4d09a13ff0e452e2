"""A POMDP written once, as numba kernels: its Python ``step``, ``actions`` and ``is_terminal`` come from them.

Subclass :class:`KernelPOMDP`, implement ``compiled_model()`` (with ``observe`` and ``to_vector``, see
:class:`~pomdpkit.compiled.CompiledModel`) and ``initial_state()``: the compiled searches run the kernels inside
one compiled call per decision, and everything that needs a Python ``step`` (the Python search loop, ``simulate``
on the problem itself, the particle filters) calls the same kernels, one step at a time, with a stream of
``pomdpkit.compiled_random`` seeded by one draw of the caller's Generator per call. The observation is
``observe``'s array, or the step's discrete key when the model has no ``observe``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .compiled import CompiledModel
from .distributions import Distribution
from .problem import POMDP, MissingMethodError, Step


class KernelPOMDP(POMDP):
    """A POMDP whose model is its ``compiled_model()``'s kernels (needs numba at run time)."""

    def _kernels(self) -> CompiledModel:
        model = self.__dict__.get("_compiled_model_cache")
        if model is None:
            model = self.compiled_model()
            if not isinstance(model, CompiledModel) or model.to_vector is None:
                raise TypeError(f"{type(self).__name__}.compiled_model() must return a CompiledModel with to_vector "
                                "(a state as its vector) for KernelPOMDP to derive step from the kernels")
            self.__dict__["_compiled_model_cache"] = model
        return model

    def compiled_model(self) -> CompiledModel:
        """The model as compiled kernels; see :class:`~pomdpkit.compiled.CompiledModel`."""
        raise NotImplementedError(f"{type(self).__name__} must implement compiled_model()")

    def actions(self, state: Any = None):
        return self._kernels().actions

    def is_terminal(self, state: Any) -> bool:
        model = self._kernels()
        return bool(model.is_terminal(np.asarray(model.to_vector(state), dtype=float), model.data))

    def observation(self, action: Any, next_state: Any) -> KernelObservation:
        """The observation distribution after ``action`` led to ``next_state``: ``observe`` samples it,
        ``observation_log_likelihood`` gives its density (what POMCPOW and PFT-DPW weigh states by)."""
        model = self._kernels()
        if model.observe is None or model.observation_log_likelihood is None:
            raise MissingMethodError(f"{type(self).__name__}.compiled_model() needs observe and "
                                     "observation_log_likelihood kernels for observation() to exist")
        return KernelObservation(model, _index(model.actions, action),
                                 np.asarray(model.to_vector(next_state), dtype=float))

    def step(self, state: Any, action: Any, rng: np.random.Generator) -> Step:
        """One step through the kernels: ``step`` for the next state and reward, ``observe`` for the observation,
        both drawing from one stream seeded by one draw of ``rng``."""
        from .compiled_random import stream_from  # numba: imported only when a kernel runs

        model = self._kernels()
        vector = np.asarray(model.to_vector(state), dtype=float)
        out = np.empty_like(vector)
        index = _index(model.actions, action)
        stream = stream_from(rng)
        reward, key = model.step(vector, index, stream, model.data, out)
        observation = model.observe(out, index, stream, model.data) if model.observe is not None else int(key)
        return Step(model.from_vector(out), observation, float(reward))


class KernelObservation(Distribution):
    """The observation distribution of a kernel problem after one step: samples from ``observe``, density from
    ``observation_log_likelihood``."""

    def __init__(self, model: CompiledModel, action_index: int, next_vector: np.ndarray):
        self.model, self.action_index, self.next_vector = model, action_index, next_vector

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """An observation drawn by ``observe``, from a stream seeded by one draw of ``rng``."""
        from .compiled_random import stream_from

        return self.model.observe(self.next_vector, self.action_index, stream_from(rng), self.model.data)

    def pdf(self, value: Any) -> float:
        observation = np.atleast_1d(np.asarray(value, dtype=float))
        return float(np.exp(self.model.observation_log_likelihood(observation, self.action_index, self.next_vector,
                                                                  self.model.data)))


def _index(actions: tuple, action: Any) -> int:
    for i, a in enumerate(actions):
        if a == action:
            return i
    raise ValueError(f"{action!r} is not one of the actions {actions!r}")
