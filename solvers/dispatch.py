"""The planner a tree-search solver's ``solve`` builds: the compiled engine's where the backend choice
(:mod:`~pomdpkit.solvers.backend`) allows it, else the Python loop's.

It sits above both planners, which import the parameters (:mod:`~pomdpkit.solvers.params`), so ``solve`` is not
a method of the parameters' base class but of :class:`ChoosesBackend`, which each search solver puts first in
its bases: the imports then run one way, parameters -> planners -> this module -> the solvers.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pomdpkit import POMDP

from .backend import chosen_parts, resolved_backend
from .params import SearchParams
from .planner import OnlinePlanner, require_planning_model
from .search import TreeSearchPlanner


def plan(solver: SearchParams, problem: POMDP, python_needs: Callable[[], None] | None = None) -> OnlinePlanner:
    """The planner of ``solver`` for ``problem``: compiled when ``solver.backend`` is "numba", or "auto" and the
    compiled engine applies; else the Python loop, after ``python_needs()`` (which raises what the Python loop
    needs of the problem and it lacks). ``backend="numba"`` where it does not apply raises, saying why."""
    require_planning_model(problem, type(solver).__name__)
    solver = solver.for_problem(problem)
    parts = chosen_parts(solver, problem)
    if parts is not None:
        from .compiled.planner import CompiledPlanner  # needs numba, which chosen_parts found

        return CompiledPlanner(solver, problem, parts)
    if python_needs is not None:
        python_needs()
    return TreeSearchPlanner(solver, problem, checked=True)


class ChoosesBackend:
    """``solve`` and ``backend_for`` of a search solver (a :class:`~pomdpkit.solvers.params.SearchParams`
    subclass that lists this class first among its bases)."""

    __slots__ = ()

    def solve(self: Any, problem: Any) -> OnlinePlanner:
        """A planner (a :class:`pomdpkit.Policy`) for ``problem``: the compiled engine where ``backend`` allows,
        else the Python loop (:func:`plan`)."""
        return plan(self, problem)

    def backend_for(self: Any, problem: Any) -> str:
        """The backend ``solve(problem)`` runs, "numba" or "python" (what "auto" resolves to), without building
        the planner."""
        return resolved_backend(self, problem)
