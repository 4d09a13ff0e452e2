"""Online solvers: rollout-only Monte Carlo, POMCP and POMCP-DPW, built from shared pieces.

``make_solver("pomcp", depth=15, tree_queries=2000)`` or ``POMCPSolver(...)`` gives a validated, frozen
configuration; ``solver.solve(problem)`` gives a planner (a :class:`pomdpkit.Policy`) whose
``action_info(belief)`` returns the action and the search statistics.

Which solver:

- ``rollout`` (:class:`RolloutSolver`): each first action valued by simulations, no tree; a baseline.
- ``pomcp`` (:class:`POMCPSolver`): finite actions, discrete observations. A finite problem with explicit parts
  (``states()``, ``transition``, ``observation``, ``reward``) is searched by a compiled kernel (``backend="auto"``
  picks it when numba is installed and the rollout is random or a constant), tens of times faster.
- ``pomcp-dpw`` (:class:`DPWSolver`): continuous observations (and, with ``next_action`` or an action space,
  continuous actions) through double progressive widening. A problem with compiled kernels
  (``compiled_model()``, see :mod:`pomdpkit.compiled`) and a rollout with a ``compiled_leaf`` is searched in one
  compiled call per decision (``backend="auto"``), five to six times faster on the T-junction. The flagship
  uses depth 15, c 20, 2000 queries, k_observation 4, alpha_observation 0.2 and a TTC rollout.

Modules: ``params`` (configurations), ``planner`` (budget loop, ``info``, failures), ``tree`` (the array-based
tree), ``estimators`` (rollouts and leaf values), ``pomcp``, ``dpw``, ``rollout``, ``export`` (JSON / DOT),
``tabular``, ``array_tree``, ``kernels`` and ``tabular_pomcp`` (POMCP's numba backend), ``vector_tree``,
``dpw_kernels`` and ``compiled_dpw`` (POMCP-DPW's).
"""

from .compiled_dpw import CompiledDPWPlanner
from .dpw import DPWPlanner, DPWSolver, widening_allows
from .estimators import ConstantValue, PolicyRollout, RandomRollout, leaf_estimator
from .export import TreeView, to_dot
from .params import RAISE, SearchParams, TreeSearchParams, WideningParams
from .planner import OnlinePlanner, SearchError, state_sampler
from .pomcp import POMCPPlanner, POMCPSolver
from .rollout import RolloutPlanner, RolloutSolver
from .tabular import NotTabularError, TabularModel, compile_tabular
from .tree import SearchTree, observation_key

__all__ = [
    "RolloutSolver", "RolloutPlanner", "POMCPSolver", "POMCPPlanner", "DPWSolver", "DPWPlanner", "CompiledDPWPlanner",
    "SearchParams", "TreeSearchParams", "WideningParams", "RAISE",
    "OnlinePlanner", "SearchError", "state_sampler", "widening_allows",
    "RandomRollout", "PolicyRollout", "ConstantValue", "leaf_estimator",
    "SearchTree", "observation_key", "TreeView", "to_dot",
    "TabularModel", "compile_tabular", "NotTabularError",
]
