"""AR-DESPOT: anytime regularized DESPOT (Ye, Somani, Hsu & Lee, JAIR 2017), an online planner with bounds.

At each decision it draws ``scenarios`` (K) start states from the belief, builds a sparse tree of depth ``depth``
over them by trials guided by an upper bound and the weighted excess uncertainty (:mod:`despot_tree`), keeps a
lower and an upper bound at every node (:mod:`despot_bounds`: the shared alpha-vector bounds of
:mod:`~pomdpkit.solvers.bounds` on explicit problems, rollouts or a constant otherwise) and plays the root action
with the largest lower bound. The budget is that of every online planner: ``tree_queries`` trials and/or
``max_time`` seconds; the search also stops when the root's bounds meet.

Backends (:mod:`~pomdpkit.solvers.backend`'s choice): "numba" steps the scenarios with the problem's compiled
model (its ``compiled_model()``, or its tables when it is finite and explicit), one compiled call per node
expansion; "python" with the problem's own ``step``. The tree is the same Python structure in both.
"""

from __future__ import annotations

import time
from typing import Any

import attrs
import numpy as np

from pomdpkit import POMDP

from .backend import compiled_model, model_leaf
from .despot_bounds import check_lower, check_upper, resolve_bounds
from .despot_scenarios import CompiledScenarios, PythonScenarios, default_leaf
from .despot_tree import (
    BOUND_ROLLOUT,
    CLOSED,
    CONFIG_SIZE,
    DEPTH_LIMIT,
    FULL,
    GAMMA,
    LAMBDA,
    LEAF_CONSTANT,
    LEAF_ESTIMATE,
    LEAF_KIND,
    LEAF_RANDOM,
    LEAF_VALUE,
    LOWER_KIND,
    LOWER_VALUE,
    N_ACTIONS,
    UPPER_KIND,
    UPPER_VALUE,
    XI,
    K,
    TreeArrays,
    build,
)
from .params import SearchParams, _finite_number, _unit_interval, integer_at_least
from .planner import OnlinePlanner

_BATCH = 64  # the most trials per call of the tree's run


def _non_negative(instance, attribute, value):
    _finite_number(instance, attribute, value)
    if value < 0:
        raise ValueError(f"{attribute.name} must be >= 0 (reward units per belief node), got {value!r}")


@attrs.frozen(init=False, eq=False)
class ARDESPOTSolver(SearchParams):
    """AR-DESPOT. Besides :class:`~pomdpkit.solvers.params.SearchParams` (``tree_queries`` counts trials;
    ``rollout`` is the default policy when the lower bound is "rollout"):

    - ``depth``: the tree's depth limit D in steps (default 90, the authors');
    - ``scenarios``: K, the sampled scenarios per decision (default 500);
    - ``regularization``: lambda >= 0, charged per belief node of the policy tree (0: plain anytime DESPOT);
    - ``xi``: in [0, 1], the weighted-excess-uncertainty target (default 0.95);
    - ``lower_bound``, ``upper_bound``: see :mod:`~pomdpkit.solvers.despot_bounds` ("auto": the blind policies
      and the MDP values on an explicit problem; otherwise the rollout, and ``upper_bound`` must be given as a number).

    The lower bound must be the value of a policy, so ``rollout=None`` is a uniformly random rollout here, not the
    problem's ``default_rollout()`` as in the tree searches (that may be an optimistic value, as Light Dark's).
    """

    description = "AR-DESPOT: anytime regularized DESPOT, a sparse scenario tree with lower and upper bounds"

    depth: int = attrs.field(default=90, validator=integer_at_least(1))
    scenarios: int = attrs.field(default=500, validator=integer_at_least(1))
    regularization: float = attrs.field(default=0.0, validator=_non_negative)
    xi: float = attrs.field(default=0.95, validator=_unit_interval)
    lower_bound: Any = attrs.field(default="auto", validator=check_lower)
    upper_bound: Any = attrs.field(default="auto", validator=check_upper)

    def solve(self, problem: Any) -> DESPOTPlanner:
        """An AR-DESPOT planner for ``problem`` (see the module docstring for the backend)."""
        return DESPOTPlanner(self, problem)


class DESPOTPlanner(OnlinePlanner):
    """Plans each step with a fresh DESPOT. ``info`` holds, besides the planner's keys (``queries`` are trials),
    ``lower`` and ``upper`` (the root's bounds; ``upper`` unregularized), ``trials``, ``tree_size`` (belief
    nodes), ``scenarios`` and ``bounds`` (their names); each entry of ``info["actions"]`` has ``q`` (the lower
    bound the action is chosen by), ``lower`` and ``upper``. ``tree`` is the last search's
    :class:`~pomdpkit.solvers.despot_tree.TreeArrays`."""

    def __init__(self, solver: ARDESPOTSolver, problem: POMDP):
        super().__init__(solver, problem)
        name = type(solver).__name__
        if self.actions is None:
            raise TypeError(f"{name} branches on every action: {type(problem).__name__}.actions() must return a "
                            "finite sequence")
        self.lower, self.upper, explicit = resolve_bounds(solver.lower_bound, solver.upper_bound, problem, name)
        index = explicit.state_index if self.lower.needs_index or self.upper.needs_index else None
        self.scenarios: Any = None
        if solver.backend != "python":
            compiled = self._compiled_scenarios(explicit if index is not None else None)
            if isinstance(compiled, str) and solver.backend == "numba":
                raise ValueError(f"backend='numba' does not apply to {type(problem).__name__}: {compiled}")
            if not isinstance(compiled, str):
                from .compiled import despot

                self.scenarios, self.backend, self._kernels = compiled, "numba", (despot.start, despot.run)
        if self.scenarios is None:
            self.scenarios = PythonScenarios(problem, self.actions, self.estimate_leaf, index)
            self._kernels = _PYTHON_KERNELS
        self._bounds = (self.lower.alphas, self.upper.alphas)
        self._config = np.zeros(CONFIG_SIZE)
        self._config[[GAMMA, DEPTH_LIMIT, LAMBDA, XI, K, N_ACTIONS, LOWER_KIND, LOWER_VALUE, UPPER_KIND, UPPER_VALUE,
                      LEAF_KIND]] = (problem.discount, solver.depth, solver.regularization, solver.xi,
                                     solver.scenarios, len(self.actions), self.lower.kind, self.lower.value,
                                     self.upper.kind, self.upper.value, self.scenarios.leaf_kind)
        if self.scenarios.leaf_kind == LEAF_CONSTANT:
            self._config[LEAF_VALUE] = self.scenarios.leaf_value
        self.tree: TreeArrays | None = None

    def _compiled_scenarios(self, explicit: Any) -> CompiledScenarios | str:
        """The compiled scenario model, or why there is none."""
        from .compiled.tabular import tabular_step

        leaf = default_leaf(self.solver.rollout)
        if isinstance(leaf, str) and self.lower.kind == BOUND_ROLLOUT:
            return leaf
        model, _ = compiled_model(self.problem)
        if isinstance(model, str):
            return model
        index = None
        if explicit is not None:
            if model.step is not tabular_step:
                return "alpha-vector bounds need the problem's tables, and it offers its own compiled_model()"
            index = np.array([explicit.state_index[model.from_vector(np.array([float(i)]))]
                              for i in range(len(explicit.states))], np.int64)
        if isinstance(leaf, str):
            leaf = (LEAF_CONSTANT, 0.0, None, ())
        elif leaf[0] == LEAF_RANDOM:  # the model's own random rollout where it has one: the same values
            _, own = model_leaf("random", None, model, self.problem.discount)
            if own is not None:
                leaf = (LEAF_ESTIMATE, 0.0, own.estimate, own.data)
        return CompiledScenarios(model, leaf, index)

    def _draws(self) -> Any:
        """The random source of one search: the planner's Generator in Python, a stream seeded by one draw of it
        for the compiled kernels (``pomdpkit.compiled``)."""
        if self.backend != "numba":
            return self.rng
        from pomdpkit.compiled_random import stream_from

        return stream_from(self.rng)

    def _search(self, belief: Any, queries: int, deadline: float | None):
        s, (start, run) = self.solver, self._kernels
        roots = self.scenarios.roots(belief, s.scenarios, self.rng)
        tree = self.tree
        if tree is None or tree.states.shape[1] != roots.shape[1]:
            tree = TreeArrays(roots.shape[1], s.scenarios, len(self.actions))
        tree.states[:len(roots)] = roots
        arguments = self.scenarios.arguments()
        here, there = np.empty(roots.shape[1]), np.empty(roots.shape[1])
        draws = self._draws()
        while not start(len(roots), tree.as_tuple(), *arguments, self._bounds, self._config, draws, here, there):
            tree.grow()
            tree.states[:len(roots)] = roots
        trials, batch, began = 0, 1 if deadline is not None else _BATCH, time.perf_counter()
        while trials < queries:
            done, status = run(min(batch, queries - trials), tree.as_tuple(), *arguments, self._bounds,
                               self._config, draws, here, there)
            trials += int(done)
            now = time.perf_counter()
            if status == CLOSED or (deadline is not None and now > deadline):
                break
            if status == FULL:
                tree.grow()
            if deadline is not None:  # the time budget is checked between calls: a call takes a quarter of what is left
                rate = trials / max(now - began, 1e-9)
                batch = max(1, min(_BATCH, int(rate * (deadline - now) / 4)))
        self.tree = tree
        lower, upper = tree.root()
        extra = {"trials": trials, "lower": lower, "upper": upper, "tree_size": tree.size, "scenarios": s.scenarios,
                 "bounds": {"lower": self.lower.name, "upper": self.upper.name}}
        return tree.root_actions(self.actions), trials, tree.max_depth, extra


_PYTHON_KERNELS = build(lambda function: function, None)
