"""Which backend runs a search: the compiled engine where it applies, else the Python loop; decided once here
(:mod:`~pomdpkit.solvers.dispatch` builds the planner it picks).

The compiled engine (:mod:`pomdpkit.solvers.compiled`) needs numba, a compiled model (the problem's
``compiled_model()``, or its tables when it is finite and explicit: :func:`~pomdpkit.solvers.tabular.compile_tabular`),
finite actions without action widening, and a leaf it can run: a random rollout (``rollout="random"``, or None
when the problem offers no ``default_rollout``), a constant, or a rollout with a ``compiled_leaf``.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from typing import Any

import attrs
import numpy as np

from pomdpkit import POMDP
from pomdpkit.compiled import CompiledLeaf, CompiledModel

from .estimators import describe_rollout
from .params import SearchParams
from .tabular import NotTabularError, compile_tabular


@attrs.frozen
class CompiledParts:
    """What the compiled engine searches: the model, the leaf (``kind`` "random", "constant" or "estimate", with
    ``value`` or ``leaf``) and, for the exported tree, how an observation key is shown (None: the key)."""

    model: CompiledModel
    kind: str
    value: float = 0.0
    leaf: CompiledLeaf | None = None
    observation_of_key: Any = None


def leaf_parts(rollout: Any) -> tuple[str, float, CompiledLeaf | None] | str:
    """How a compiled search values its leaves for the ``rollout`` parameter: ``(kind, value, leaf)``, kind
    "estimate" (the rollout's ``compiled_leaf``), "constant" (``value``) or "random"; or why it cannot (a
    sentence)."""
    leaf = getattr(rollout, "compiled_leaf", None)
    if isinstance(leaf, CompiledLeaf):
        return "estimate", 0.0, leaf
    kind = describe_rollout(rollout)
    if kind == "constant":
        assert isinstance(rollout, numbers.Real)
        return "constant", float(rollout), None
    if kind == "random":
        return "random", 0.0, None
    return "the rollout has no compiled_leaf (a Python rollout cannot run inside the compiled search)"


def model_leaf(kind: str, leaf: CompiledLeaf | None, model: CompiledModel,
               discount: float) -> tuple[str, CompiledLeaf | None]:
    """``(kind, leaf)`` with a random rollout ("random") replaced by the model's own ``random_leaf`` when it has one
    (the same values, faster): kind "estimate" and its ``CompiledLeaf``; otherwise unchanged."""
    if kind != "random" or model.random_leaf is None:
        return kind, leaf
    return "estimate", CompiledLeaf(model.random_leaf, (model.data, np.array([float(discount)])))


def compiled_parts(solver: SearchParams, problem: POMDP) -> CompiledParts | str:
    """The parts of a compiled search of ``problem`` by ``solver``, or the reason (a sentence) why none applies."""
    leaf = leaf_parts(solver.rollout)
    if isinstance(leaf, str):
        return leaf
    shape = solver.shape()
    if shape.next_action is not None or not hasattr(problem.actions(), "__len__"):
        return "action widening (next_action, or an action space) runs in Python only"
    if not callable(getattr(shape.criterion, "kernel", None)):
        return f"the criterion {shape.criterion!r} has no compiled kernel()"
    model, observation_of_key = compiled_model(problem)
    if isinstance(model, str):
        return model
    if shape.weighted and (model.observe is None or model.observation_log_likelihood is None):
        return (f"{type(problem).__name__}.compiled_model() has no observe and observation_log_likelihood kernels, "
                "which weighted observation nodes (POMCPOW) need to run compiled")
    kind, value, compiled_leaf = leaf
    return CompiledParts(model, kind, value, compiled_leaf, observation_of_key)


@attrs.frozen
class ObservationOfKey:
    """How a tree shows the observation key of a problem compiled into tables: the observation of that index."""

    observations: tuple

    def __call__(self, key: int) -> Any:
        return self.observations[key]


def compiled_model(problem: POMDP) -> tuple[CompiledModel | str, Any]:
    """``(model, observation_of_key)``: the problem's compiled model (its ``compiled_model()``, else its tables) and
    how a tree shows an observation key (None: the key itself); or ``(reason, None)``, a sentence saying why there
    is none (numba missing, no kernels, not finite and explicit)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return "numba is not installed (pip install 'pomdpkit[fast]')", None
    name = type(problem).__name__
    offered = getattr(problem, "compiled_model", None)
    if callable(offered):
        model = offered()
        if model is None:
            return f"{name}.compiled_model() returned None (its kernels are unavailable)", None
        if not isinstance(model, CompiledModel):
            return f"{name}.compiled_model() returned {type(model).__name__}, not a CompiledModel", None
        return model, None
    try:
        tables = compile_tabular(problem)
    except NotTabularError as reason:
        return (f"{name} has no compiled_model() (see pomdpkit.compiled) and cannot be compiled into tables: "
                f"{reason}"), None
    from .compiled.tabular import compiled_tabular_model

    return compiled_tabular_model(tables), ObservationOfKey(tables.observations)


def resolved_backend(solver: SearchParams, problem: POMDP, parts_of: PartsOf | None = None) -> str:
    """The backend ``solver.solve(problem)`` runs, "numba" or "python" (what "auto" resolves to), without
    building the planner; ``backend="numba"`` where it does not apply raises, as ``solve`` does."""
    return "python" if chosen_parts(solver.for_problem(problem), problem, parts_of) is None else "numba"


PartsOf = Callable[[SearchParams, POMDP], "CompiledParts | str"]


def chosen_parts(solver: SearchParams, problem: POMDP, parts_of: PartsOf | None = None) -> CompiledParts | None:
    """The compiled parts ``solver`` (``for_problem`` already) searches ``problem`` with (``parts_of``, default
    :func:`compiled_parts`, gives them or the reason why none apply), None for the Python loop."""
    if solver.backend == "python":
        return None
    parts = (parts_of or compiled_parts)(solver, problem)
    if not isinstance(parts, str):
        return parts
    if solver.backend == "numba":
        raise ValueError(f"backend='numba' does not apply to {type(problem).__name__}: {parts}")
    return None
