"""POMCP (Silver & Veness 2010): UCB1-style search over action-observation histories with particle beliefs.

In the one search loop (:mod:`~pomdpkit.solvers.search`, compiled: :mod:`~pomdpkit.solvers.compiled.engine`),
POMCP is the shape without widening: every observation a step produces is followed, so observations must repeat
(discrete observations). A finite explicit problem is compiled into tables and searched by the compiled engine;
so is any problem with ``compiled_model()``.
"""

from __future__ import annotations

import attrs

from .dispatch import ChoosesBackend
from .params import SearchShape, TreeSearchParams, tree_shape


@attrs.frozen(init=False, eq=False)
class POMCPSolver(ChoosesBackend, TreeSearchParams):
    """POMCP. Defaults: depth 20, 1000 queries, the normalised criterion (no reward scale needed), random
    rollouts, tree reuse; see :class:`~pomdpkit.solvers.params.TreeSearchParams` and ``backend``."""

    description = "POMCP: Monte Carlo tree search over histories with particle beliefs (Silver & Veness 2010)"

    def shape(self) -> SearchShape:
        return tree_shape(self)
