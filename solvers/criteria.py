"""How a tree search chooses an action at a history node: a criterion, swappable without touching the loop.

A criterion is a small frozen value with two faces: ``selector(tree)`` returns a Python function ``h -> action
node id`` over a :class:`~pomdpkit.solvers.tree.SearchTree`, and ``kernel()`` returns ``(compiled select
function, parameters)`` for the compiled engine (:mod:`pomdpkit.solvers.compiled.criteria`). Both faces compute
the same rule; a test checks they pick the same actions.

- :class:`UCB1` (Auer et al. 2002; POMCP's): an untried action first, else the highest
  Q(h, a) + c sqrt(ln N(h) / N(h, a)); ``c`` is in reward units, so it must be fitted to the problem's scale.
- :class:`NormalizedUCB` (the default): UCB1 whose c is ``c`` times the spread of the returns simulated from h so
  far (max - min). The bonus thus scales with the problem's rewards by itself: ``c`` is unitless.
- :class:`RoundRobin`: the actions in turn, the same number of simulations each (rollout-only planning).

A criterion whose selector never reads ``h_low`` / ``h_high`` says so with ``reads_spread = False``; the Python loop
then does not track them (the compiled engine always does).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import attrs
import numpy as np

from .tree import SearchTree


def _finite_at_least_zero(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{type(instance).__name__}.{attribute.name} must be a finite number >= 0, got {value!r}")


def _upper_bound_selector(tree: SearchTree, c: float, normalized: bool) -> Callable[[int], int]:
    """UCB1's choice at a node, with exploration ``c``, or ``c`` times the spread of the node's returns when
    ``normalized``: one function for both (not an exploration callback, which would cost a call per node). The
    term is c sqrt(ln N) / sqrt(n), its factors looked up, in the compiled kernel's order of operations
    (``compiled/criteria.py``), so the two backends choose alike."""
    h_visits, h_actions, a_visits, a_value = tree.h_visits, tree.h_actions, tree.a_visits, tree.a_value
    h_low, h_high = tree.h_low, tree.h_high
    log, sqrt, inf = math.log, math.sqrt, math.inf
    sqrt_logs = [0.0, 0.0]  # sqrt_logs[N] = sqrt(ln N), 0 below 2 (no exploration yet)
    inv_sqrts = [inf]  # inv_sqrts[n] = 1 / sqrt(n) (n = 0 is never read: an untried action is chosen first)

    def sqrt_log(n: int) -> float:
        sqrt_logs.extend([sqrt(log(k)) for k in range(len(sqrt_logs), 2 * n + 2)])
        return sqrt_logs[n]

    def inv_sqrt(n: int) -> float:
        inv_sqrts.extend([1.0 / sqrt(k) for k in range(len(inv_sqrts), 2 * n + 2)])
        return inv_sqrts[n]

    def select(h: int) -> int:
        children = h_actions[h]
        exploration = c
        if normalized:
            spread = h_high[h] - h_low[h]
            exploration = c * spread if spread > 0.0 and spread != inf else 0.0
        try:
            exploration *= sqrt_logs[h_visits[h]]
        except IndexError:
            exploration *= sqrt_log(h_visits[h])
        chosen, best = children[0], -inf
        for a in children:
            n = a_visits[a]
            if not n:
                return a
            try:
                score = a_value[a] + exploration * inv_sqrts[n]
            except IndexError:
                score = a_value[a] + exploration * inv_sqrt(n)
            if score > best:
                chosen, best = a, score
        return chosen

    return select


@attrs.frozen
class UCB1:
    """UCB1 with exploration constant ``c`` (reward units)."""

    reads_spread = False
    c: float = attrs.field(default=1.0, validator=_finite_at_least_zero)

    def selector(self, tree: SearchTree) -> Callable[[int], int]:
        """A function ``h -> action node id`` choosing among the actions of history node ``h`` of ``tree``."""
        return _upper_bound_selector(tree, float(self.c), normalized=False)

    def kernel(self) -> tuple:
        """(the compiled select function, its parameters as a float64 array) for the compiled engine."""
        from .compiled.criteria import ucb1

        return ucb1, np.array([float(self.c)])


@attrs.frozen
class NormalizedUCB:
    """UCB1 with exploration ``c * (max - min)`` of the returns simulated from the node (unitless ``c``).

    The default ``c`` = 2 comes from the sweep of ``benchmarks/defaults.py`` over Tiger, Crying Baby and Light Dark
    (the README's defaults table); with one return seen the spread is 0 and the rule is greedy among the tried
    actions."""

    c: float = attrs.field(default=2.0, validator=_finite_at_least_zero)

    def selector(self, tree: SearchTree) -> Callable[[int], int]:
        """A function ``h -> action node id`` choosing among the actions of history node ``h`` of ``tree``."""
        return _upper_bound_selector(tree, float(self.c), normalized=True)

    def kernel(self) -> tuple:
        """(the compiled select function, its parameters as a float64 array) for the compiled engine."""
        from .compiled.criteria import normalized_ucb

        return normalized_ucb, np.array([float(self.c)])


@attrs.frozen
class RoundRobin:
    """Each action in turn (by the node's visit count)."""

    reads_spread = False

    def selector(self, tree: SearchTree) -> Callable[[int], int]:
        """A function ``h -> action node id``: the action whose turn it is at history node ``h`` of ``tree``."""
        h_visits, h_actions = tree.h_visits, tree.h_actions

        def select(h: int) -> int:
            children = h_actions[h]
            return children[h_visits[h] % len(children)]

        return select

    def kernel(self) -> tuple:
        """(the compiled select function, an unused parameter array) for the compiled engine."""
        from .compiled.criteria import round_robin

        return round_robin, np.zeros(1)


CRITERIA = {"ucb1": UCB1, "normalized-ucb": NormalizedUCB, "round-robin": RoundRobin}
"""Criteria by name, for ``criterion="ucb1"`` and the CLI's ``--set criterion=...``."""
