"""POMCP-DPW searched in one compiled call per decision: the ``backend="numba"`` of :class:`DPWSolver`.

Applies when the problem offers a compiled model (``problem.compiled_model()``, see ``pomdpkit.compiled``), the
leaf estimator offers a compiled leaf (its ``compiled_leaf``), the actions are finite and not widened, and numba
is installed. The search is that of the Python backend (tested equal in distribution); what differs:

- root states: ``model.sample_states(belief, queries, rng)`` draws one per simulation up front (the Python backend
  draws them one at a time from the same belief);
- no tree reuse: a real observation with a continuous part never equals a simulated one, so the Python backend
  keeps no subtree either, except after an observation with a discrete key; this backend always starts afresh.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from pomdpkit import POMDP
from pomdpkit.compiled import CompiledLeaf, CompiledModel

from .export import TreeView
from .params import WideningParams
from .planner import OnlinePlanner

_BATCH = 256  # simulations per kernel call when a time budget must be checked between calls
_CHUNK = 50_000  # at most this many root states in memory, and the tree's initial room


def compiled_search_parts(solver: WideningParams, problem: POMDP) -> tuple[CompiledModel, CompiledLeaf] | str:
    """The problem's compiled model and the rollout's compiled leaf, or the reason (a sentence) why the compiled
    backend does not apply."""
    compiled_model = getattr(problem, "compiled_model", None)
    if not callable(compiled_model):
        return f"{type(problem).__name__} has no compiled_model() (see pomdpkit.compiled)"
    leaf = getattr(solver.rollout, "compiled_leaf", None)
    if not isinstance(leaf, CompiledLeaf):
        return "the rollout has no compiled_leaf (a Python rollout cannot run inside the compiled search)"
    if solver.next_action is not None:
        return "action widening (next_action) runs in Python only"
    try:
        import numba  # noqa: F401
    except ImportError:
        return "numba is not installed (pip install 'pomdpkit[fast]')"
    model = compiled_model()
    if model is None:
        return f"{type(problem).__name__}.compiled_model() returned None (its kernels are unavailable)"
    if not isinstance(model, CompiledModel):
        return f"{type(problem).__name__}.compiled_model() returned {type(model).__name__}, not a CompiledModel"
    return model, leaf


class CompiledDPWPlanner(OnlinePlanner):
    """POMCP-DPW on a compiled model; the interface and ``info`` of :class:`~pomdpkit.solvers.dpw.DPWPlanner`,
    with ``info["backend"] == "numba"``. With a finite ``max_time`` the clock is checked every 256 simulations."""

    backend = "numba"

    def __init__(self, solver: WideningParams, problem: POMDP, model: CompiledModel, leaf: CompiledLeaf):
        super().__init__(solver, problem)
        self.model, self.leaf = model, leaf
        self._tree = None

    @property
    def tree(self) -> TreeView | None:
        """The last search's tree as a :class:`TreeView` (states converted by the model's ``from_vector``)."""
        return None if self._tree is None else TreeView(self._tree.to_search_tree(self.model.actions,
                                                                                  self.model.from_vector))

    def reset(self) -> None:
        self._tree = None

    def observe(self, action: Any, observation: Any, belief: Any) -> None:
        """Nothing to keep: every search starts from a fresh tree (see the module docstring)."""

    def _search(self, belief: Any, queries: int, deadline: float | None):
        from .dpw_kernels import dpw_search  # numba is imported only when this backend runs
        from .vector_tree import VectorTree

        model, leaf, s = self.model, self.leaf, self.solver
        # roots are drawn per chunk: all at once for a query budget (up to _CHUNK), a batch at a time for a
        # time budget, which may end the search long before the (then possibly huge) query budget
        chunk = min(queries if deadline is None else _BATCH, _CHUNK)
        tree, done, max_depth = None, 0, 0
        while done < queries:
            roots = self._roots(belief, min(chunk, queries - done))
            if tree is None:
                room = min(queries, _CHUNK)
                tree = VectorTree(len(model.actions), roots.shape[1], histories=room + 1,
                                  particles=room + s.depth + 1, init_n=s.init_n, init_q=s.init_q)
            used = 0
            while used < roots.shape[0]:
                wanted = roots.shape[0] - used
                ran, reached = dpw_search(
                    model.step, model.is_terminal, model.data, leaf.estimate, leaf.data, self.rng, roots, used,
                    wanted, len(model.actions), *tree.kernel_arrays(), s.depth, float(s.exploration_constant),
                    float(self.problem.discount), float(s.k_observation), float(s.alpha_observation), s.init_n,
                    float(s.init_q))
                used, done, max_depth = used + int(ran), done + int(ran), max(max_depth, int(reached))
                if ran < wanted:  # the arrays are full: make room for this chunk's remaining simulations
                    tree.grow(histories=wanted - ran + 1, particles=wanted - ran + s.depth + 1)
            if deadline is not None and time.perf_counter() > deadline:
                break
        self._tree = tree
        extra = {"reused_tree": False, "tree_size": tree.n_histories}
        if s.tree_in_info:
            extra["tree"] = self.tree
        return tree.root_actions(model.actions), done, max_depth, extra

    def _roots(self, belief: Any, count: int) -> np.ndarray:
        roots = np.ascontiguousarray(self.model.sample_states(belief, count, self.rng), dtype=float)
        if roots.ndim != 2 or roots.shape[0] != count:
            raise ValueError(f"compiled_model().sample_states must return ({count}, L) state vectors, "
                             f"got shape {roots.shape}")
        return roots
