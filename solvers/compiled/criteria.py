"""Action selection at a history node, compiled: the kernels behind :mod:`pomdpkit.solvers.criteria`.

Every kernel has the signature ``select(h, first, n_actions, h_visits, h_low, h_high, a_visits, a_value,
params) -> action node id`` (the node's actions are ``first ... first + n_actions - 1``); the engine receives one
as an argument, so a new criterion is a new kernel, not a new search loop.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# sqrt(ln N) and 1 / sqrt(n) for the visit counts a node and its actions mostly have: two lookups instead of a
# division and a square root per action (their latency is most of a selection) and a log per node. The exploration
# term is c sqrt(ln N) / sqrt(n) in that order of operations on both backends (``solvers/criteria.py``), and the
# tables hold what math.log and math.sqrt give, which numba calls too, so a choice never depends on the table;
# 2**14 entries each (128 kB) cover every count but the busiest nodes', which take the calls.
_TABLE_SIZE = 1 << 14
_SQRT_LOG = np.array([0.0, 0.0] + [math.sqrt(math.log(n)) for n in range(2, _TABLE_SIZE)])
_INV_SQRT = np.array([math.inf] + [1.0 / math.sqrt(n) for n in range(1, _TABLE_SIZE)])


@numba.njit(cache=True)
def ucb1(h, first, n_actions, h_visits, h_low, h_high, a_visits, a_value, params):
    """An untried action first, else the highest Q + c sqrt(ln N(h)) / sqrt(N(h, a)); ``params`` = [c]."""
    return _upper_bound(first, n_actions, h_visits[h], a_visits, a_value, params[0])


@numba.njit(cache=True)
def normalized_ucb(h, first, n_actions, h_visits, h_low, h_high, a_visits, a_value, params):
    """UCB1 whose c is ``params[0]`` times the spread (max - min) of the returns simulated from ``h``."""
    spread = h_high[h] - h_low[h]
    if not spread > 0.0 or not math.isfinite(spread):
        spread = 0.0
    return _upper_bound(first, n_actions, h_visits[h], a_visits, a_value, params[0] * spread)


@numba.njit(cache=True)
def round_robin(h, first, n_actions, h_visits, h_low, h_high, a_visits, a_value, params):
    """The actions in turn: the rollout-only planner's allocation (the same number of simulations each)."""
    return first + h_visits[h] % n_actions


@numba.njit(cache=True)
def _upper_bound(first, n_actions, n_h, a_visits, a_value, c):
    exploration = c * (_SQRT_LOG[n_h] if n_h < _TABLE_SIZE else math.sqrt(math.log(n_h)))
    chosen, best = first, -math.inf
    for a in range(first, first + n_actions):
        n = a_visits[a]
        if n == 0:
            return a
        score = a_value[a] + exploration * (_INV_SQRT[n] if n < _TABLE_SIZE else 1.0 / math.sqrt(n))
        if score > best:
            chosen, best = a, score
    return chosen
