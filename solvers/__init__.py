"""Online solvers: rollout-only Monte Carlo, POMCP and POMCP-DPW, built from shared pieces.

``make_solver("pomcp", depth=15, tree_queries=2000)`` or ``POMCPSolver(...)`` gives a validated configuration;
``solver.solve(problem)`` gives a planner (a :class:`pomdpkit.Policy`).
"""

from .dpw import DPWPlanner, DPWSolver, widening_allows
from .estimators import ConstantValue, PolicyRollout, RandomRollout, leaf_estimator
from .export import TreeView, to_dot
from .params import RAISE, SearchParams, TreeSearchParams, WideningParams
from .planner import OnlinePlanner, SearchError, state_sampler
from .pomcp import POMCPPlanner, POMCPSolver
from .rollout import RolloutPlanner, RolloutSolver
from .tree import SearchTree, observation_key

__all__ = [
    "RolloutSolver", "RolloutPlanner", "POMCPSolver", "POMCPPlanner", "DPWSolver", "DPWPlanner",
    "SearchParams", "TreeSearchParams", "WideningParams", "RAISE",
    "OnlinePlanner", "SearchError", "state_sampler", "widening_allows",
    "RandomRollout", "PolicyRollout", "ConstantValue", "leaf_estimator",
    "SearchTree", "observation_key", "TreeView", "to_dot",
]
