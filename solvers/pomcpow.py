"""POMCPOW (Sunberg & Kochenderfer, ICAPS 2018): POMCP-DPW whose observation nodes hold weighted beliefs.

With continuous observations, POMCP-DPW's observation nodes each hold the few states that happened to produce
them, so the belief below the root degenerates. POMCPOW adds, at every pass through an observation node, the
state of a fresh step from the parent, weighted by the density of the node's observation given that state
(``problem.observation(a, s').pdf(o)``), and continues from a state drawn by weight. In the one search loop it is
the widening shape with ``weighted=True``; it needs the problem's observation density.
"""

from __future__ import annotations

import attrs

from pomdpkit import POMDP

from .dispatch import ChoosesBackend, plan
from .params import SearchShape, WideningParams, _positive_number, _unit_interval, tree_shape


def require_observation_density(problem: POMDP, solver_name: str) -> None:
    """Raise a clear error when ``problem`` has no ``observation(action, next_state)`` distribution with ``pdf``."""
    if type(problem).observation is POMDP.observation:
        raise TypeError(f"{solver_name} weighs states by the observation density: implement "
                        f"{type(problem).__name__}.observation(action, next_state), returning a distribution with "
                        "pdf(observation)")


@attrs.frozen(init=False, eq=False)
class POMCPOWSolver(ChoosesBackend, WideningParams):
    """POMCPOW. Defaults as :class:`~pomdpkit.solvers.dpw.DPWSolver` but k_observation 5 and alpha_observation
    1/15 (the authors' Light Dark settings: few observation children, each a rich weighted belief)."""

    description = "POMCPOW: POMCP-DPW with observation nodes holding weighted beliefs (Sunberg & Kochenderfer 2018)"

    k_observation: float = attrs.field(default=5.0, validator=_positive_number)
    alpha_observation: float = attrs.field(default=1 / 15, validator=_unit_interval)

    def shape(self) -> SearchShape:
        return tree_shape(self, k_observation=float(self.k_observation),
                          alpha_observation=float(self.alpha_observation), weighted=True,
                          next_action=self.next_action, k_action=float(self.k_action),
                          alpha_action=float(self.alpha_action))

    def solve(self, problem: POMDP):
        """A planner for ``problem``: compiled where its compiled model has ``observe`` and
        ``observation_log_likelihood`` kernels, else in Python, which needs ``observation(action, next_state)``
        with ``pdf(o)``."""
        return plan(self, problem, python_needs=lambda: require_observation_density(problem, type(self).__name__))
