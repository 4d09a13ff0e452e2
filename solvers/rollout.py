"""Rollout-only planning (Monte Carlo): no tree, just the mean simulated return of each first action.

The ``tree_queries`` simulations of a decision go to the actions in turn; each draws a state from the belief,
takes its action, then continues with the rollout (random by default) to the depth limit. The action with the best
mean discounted return is chosen. In the one search loop it is the shape that adds no node below the root, with
the round-robin criterion.
"""

from __future__ import annotations

import attrs

from .criteria import RoundRobin
from .dispatch import ChoosesBackend
from .params import SearchParams, SearchShape


@attrs.frozen(init=False, eq=False)
class RolloutSolver(ChoosesBackend, SearchParams):
    """Rollout-only Monte Carlo planning. Defaults: depth 20, 1000 simulations per decision, random rollouts."""

    description = "rollout-only Monte Carlo: each action valued by the mean return of rollouts from belief samples"

    def shape(self) -> SearchShape:
        return SearchShape(RoundRobin(), expand=False)
