"""POMCP-DPW: POMCP with double progressive widening, for continuous observation (and action) spaces.

Plain POMCP on continuous observations never sees the same observation twice, so every simulation adds a new
child at depth 1 and the tree never grows deeper. Progressive widening limits the children of an action node
(h, a) visited N times to ``k_observation * N ** alpha_observation``; at the limit a simulation revisits an
existing child (see :mod:`~pomdpkit.solvers.search`). Action widening does the same for the actions of a history
node (``k_action``, ``alpha_action``) when ``next_action`` is given or the actions are a space.
See Sunberg & Kochenderfer (2018), "Online algorithms for POMDPs with continuous state, action and observation
spaces", for the algorithm (their "POMCP-DPW").
"""

from __future__ import annotations

import attrs

from .dispatch import ChoosesBackend
from .params import SearchShape, WideningParams, tree_shape


@attrs.frozen(init=False, eq=False)
class DPWSolver(ChoosesBackend, WideningParams):
    """POMCP-DPW. Defaults as :class:`~pomdpkit.solvers.pomcp.POMCPSolver` plus k_observation 10,
    alpha_observation 0.5 (and the same for actions); see :class:`~pomdpkit.solvers.params.WideningParams`."""

    description = "POMCP-DPW: POMCP with double progressive widening for continuous observations and actions"

    def shape(self) -> SearchShape:
        return tree_shape(self, k_observation=float(self.k_observation),
                          alpha_observation=float(self.alpha_observation), next_action=self.next_action,
                          k_action=float(self.k_action), alpha_action=float(self.alpha_action))
