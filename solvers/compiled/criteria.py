"""Action selection at a history node, compiled: the kernels behind :mod:`pomdpkit.solvers.criteria`.

Every kernel has the signature ``select(h, first, n_actions, h_visits, h_low, h_high, a_visits, a_value,
params) -> action node id`` (the node's actions are ``first ... first + n_actions - 1``); the engine receives one
as an argument, so a new criterion is a new kernel, not a new search loop.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# ln n for the visit counts a node mostly has: a lookup instead of a libm call at every node visit (~8 % of a
# Tiger search). The values are math.log's, which numba's log calls too, so a choice never depends on the table;
# 2**14 entries (128 kB) cover every node but the busiest few, which take the call.
_LOG_SIZE = 1 << 14
_LOG = np.array([0.0, 0.0] + [math.log(n) for n in range(2, _LOG_SIZE)])


@numba.njit(cache=True)
def ucb1(h, first, n_actions, h_visits, h_low, h_high, a_visits, a_value, params):
    """An untried action first, else the highest Q + c sqrt(ln N(h) / N(h, a)); ``params`` = [c]."""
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
    log_n = _LOG[n_h] if n_h < _LOG_SIZE else math.log(n_h)
    chosen, best = first, -math.inf
    for a in range(first, first + n_actions):
        n = a_visits[a]
        if n == 0:
            return a
        score = a_value[a] + c * math.sqrt(log_n / n)
        if score > best:
            chosen, best = a, score
    return chosen
