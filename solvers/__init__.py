"""Online solvers: rollout-only Monte Carlo, POMCP and POMCP-DPW, each a shape of one search.

``make_solver("pomcp", depth=15, tree_queries=2000)`` or ``POMCPSolver(...)`` gives a validated, frozen
configuration; ``solver.solve(problem)`` gives a planner (a :class:`pomdpkit.Policy`) whose
``action_info(belief)`` returns the action and the search statistics.

Which solver:

- ``rollout`` (:class:`RolloutSolver`): each first action valued by simulations, no tree; a baseline.
- ``pomcp`` (:class:`POMCPSolver`): finite actions, discrete observations.
- ``pomcp-dpw`` (:class:`DPWSolver`): continuous observations (and, with ``next_action`` or an action space,
  continuous actions) through double progressive widening.
- ``pomcpow`` (:class:`POMCPOWSolver`): continuous observations with weighted beliefs at observation nodes (needs
  the observation density); compiled where the model has observe and observation_log_likelihood kernels.
- ``pft-dpw`` (:class:`PFTDPWSolver`): POMCP-DPW on the particle belief MDP (:class:`ParticleBeliefMDP`; compiled:
  ``compiled.belief_mdp``, where the model has the same two kernels).
- ``ar-despot`` (:class:`ARDESPOTSolver`): anytime regularized DESPOT, a sparse tree over sampled scenarios with
  lower and upper bounds at every node (the blind policies and the MDP on explicit problems, from ``bounds``);
  finite actions, discrete observations; compiled over the model's kernels or its tables.

Offline, on a problem's explicit parts (each returns an alpha-vector policy, ``alpha_vectors``):
``value-iteration`` (exact, incremental pruning), ``qmdp`` and ``fib`` (upper bounds, ``bounds``), ``hsvi``
(HSVI2 with certified bounds); their tables come from ``explicit``.

The online searches run compiled (``backend="auto"``) when numba is installed and the problem offers
``compiled_model()`` (see :mod:`pomdpkit.compiled`) or is finite and explicit (its tables are compiled), and the
rollout is random, a constant or has a ``compiled_leaf``; otherwise in Python with the problem's ``step``.

The pieces, each written once: ``params`` (configurations and the search shape), ``criteria`` (UCB1, normalised
UCB1, round robin), ``estimators`` (leaf values), ``planner`` (budget loop, ``info``, failures), ``backend`` (the
choice of backend), ``dispatch`` (``solve``: the planner of that choice), ``search`` (the Python loop), ``tree``
and ``export`` (the tree, JSON / DOT), ``tabular`` (a finite problem as tables), ``compiled/`` (the engine, its
criteria, tree and planner); then one small file per algorithm: ``rollout``, ``pomcp``, ``dpw``, ``pomcpow``,
``pft``; AR-DESPOT's tree is its own (``despot``, ``despot_tree``, ``despot_bounds``, ``despot_scenarios``,
``compiled/despot``) over the same planner, parameters, backend choice, estimators and bounds.
"""

from .backend import CompiledParts, compiled_parts
from .criteria import UCB1, NormalizedUCB, RoundRobin
from .despot import ARDESPOTSolver, DESPOTPlanner
from .dispatch import ChoosesBackend, plan
from .dpw import DPWSolver
from .estimators import ConstantValue, PolicyRollout, RandomRollout, leaf_estimator
from .export import TreeView, to_dot
from .params import RAISE, SearchParams, SearchShape, TreeSearchParams, WideningParams
from .pft import ParticleBeliefMDP, PFTDPWSolver
from .planner import OnlinePlanner, SearchError, state_sampler
from .pomcp import POMCPSolver
from .pomcpow import POMCPOWSolver
from .rollout import RolloutSolver
from .search import TreeSearchPlanner, widening_allows
from .tabular import NotTabularError, TabularModel, compile_tabular
from .tree import SearchTree, observation_key

__all__ = [
    "RolloutSolver", "POMCPSolver", "DPWSolver", "POMCPOWSolver", "PFTDPWSolver", "ParticleBeliefMDP",
    "ARDESPOTSolver", "DESPOTPlanner",
    "TreeSearchPlanner", "plan", "ChoosesBackend", "compiled_parts", "CompiledParts",
    "SearchParams", "TreeSearchParams", "WideningParams", "SearchShape", "RAISE",
    "UCB1", "NormalizedUCB", "RoundRobin",
    "OnlinePlanner", "SearchError", "state_sampler", "widening_allows",
    "RandomRollout", "PolicyRollout", "ConstantValue", "leaf_estimator",
    "SearchTree", "observation_key", "TreeView", "to_dot",
    "TabularModel", "compile_tabular", "NotTabularError",
]
