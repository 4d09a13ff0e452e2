"""The POMCP-DPW search as one numba kernel over a problem's compiled model (imported only when used).

The same algorithm as :meth:`pomdpkit.solvers.dpw.DPWPlanner._simulate` (observation widening, finite actions all
expanded, UCB1, revisits in proportion to arrivals from one of the child's states) on the arrays of
:class:`~pomdpkit.solvers.vector_tree.VectorTree`. The problem's ``step``, ``is_terminal`` and the leaf
``estimate`` arrive as compiled functions (``pomdpkit.compiled``), so numba compiles one specialization per
problem. All randomness comes from the numpy Generator passed in.

``dpw_search`` is compiled once per process and problem (~2.5 s here), not cached on disk: numba's cache index
of a function taking functions as arguments pickles those functions, and fails to save a new entry once it holds
one whose module the current process has not imported (a user's or a test's problem). The problem's own kernels
(the functions passed in) are cached as usual.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .kernels import backup


@numba.njit(cache=True)
def _new_history(parent_action, key, depth, n_actions, init_n, init_q, h_visits, h_arrivals, h_depth, h_key,
                 h_sibling, h_head, h_count, a_visits, a_value, a_first_child, a_children, used):
    """A new history node below action node ``parent_action``, its actions at (init_n, init_q); returns its id."""
    h = used[0]
    used[0] += 1
    h_visits[h], h_arrivals[h], h_depth[h], h_key[h] = 0, 0, depth, key
    h_head[h], h_count[h] = -1, 0
    h_sibling[h] = a_first_child[parent_action]
    a_first_child[parent_action] = h
    a_children[parent_action] += 1
    for a in range(h * n_actions, (h + 1) * n_actions):
        a_visits[a], a_value[a], a_first_child[a], a_children[a] = init_n, init_q, -1, 0
    return h


@numba.njit(cache=True)
def _add_particle(h, state, reward, h_head, h_count, p_state, p_reward, p_next, used):
    p = used[1]
    used[1] += 1
    p_state[p, :] = state
    p_reward[p] = reward
    p_next[p] = h_head[h]
    h_head[h] = p
    h_count[h] += 1


@numba.njit(cache=False)
def dpw_search(step, is_terminal, model_data, estimate, leaf_data, rng, roots, first_root, queries, n_actions,
               h_visits, h_arrivals, h_depth, h_key, h_sibling, h_head, h_count,
               a_visits, a_value, a_first_child, a_children, a_arrivals, p_state, p_reward, p_next, used,
               depth, c, gamma, k_o, alpha_o, init_n, init_q):
    """Run up to ``queries`` simulations from root node 0, simulation i starting from ``roots[first_root + i]``
    ((count, L) states); stop early when a simulation might not fit in the arrays. ``used`` is updated in place.
    Returns (simulations run, deepest depth reached)."""
    path_h = np.empty(depth, np.int64)
    path_a = np.empty(depth, np.int64)
    rewards = np.empty(depth)
    done, max_depth = 0, 0
    while done < queries:
        if used[0] + 1 > h_visits.shape[0] or used[1] + depth > p_reward.shape[0]:
            break
        state = roots[first_root + done]
        h, d, value = 0, 0, 0.0
        while d < depth and not is_terminal(state, model_data):
            n_h = h_visits[h]
            log_n = math.log(n_h) if n_h > 1 else 0.0
            first = h * n_actions
            chosen, best = -1, -np.inf
            for a in range(first, first + n_actions):
                n = a_visits[a]
                if n == 0:
                    chosen = a
                    break
                score = a_value[a] + c * math.sqrt(log_n / n)
                if score > best:
                    chosen, best = a, score
            path_h[d] = h
            path_a[d] = chosen
            d += 1
            if a_children[chosen] < k_o * (a_visits[chosen] + 1) ** alpha_o:
                next_state, reward, key = step(state, chosen - first, rng, model_data)
                rewards[d - 1] = reward
                child = -1
                if key >= 0:  # a discrete observation: an existing child may hold it already
                    node = a_first_child[chosen]
                    while node >= 0 and child < 0:
                        if h_key[node] == key:
                            child = node
                        node = h_sibling[node]
                if child < 0:
                    child = _new_history(chosen, key, d, n_actions, init_n, init_q, h_visits, h_arrivals, h_depth,
                                         h_key, h_sibling, h_head, h_count, a_visits, a_value, a_first_child,
                                         a_children, used)
                    _add_particle(child, next_state, reward, h_head, h_count, p_state, p_reward, p_next, used)
                    h_arrivals[child] = 1
                    a_arrivals[chosen] += 1
                    if d < depth and not is_terminal(next_state, model_data):
                        value = estimate(next_state, depth - d, rng, leaf_data)
                    break
                _add_particle(child, next_state, reward, h_head, h_count, p_state, p_reward, p_next, used)
            else:
                # at the widening limit: revisit a child in proportion to its arrivals, from one of its states
                target = int(rng.random() * a_arrivals[chosen])
                child = a_first_child[chosen]
                while target >= h_arrivals[child]:
                    target -= h_arrivals[child]
                    child = h_sibling[child]
                p = h_head[child]
                for _ in range(int(rng.random() * h_count[child])):
                    p = p_next[p]
                next_state = p_state[p]
                rewards[d - 1] = p_reward[p]
            h_arrivals[child] += 1
            a_arrivals[chosen] += 1
            state, h = next_state, child
        backup(path_h, path_a, rewards, d, value, gamma, h_visits, a_visits, a_value)
        if d > max_depth:
            max_depth = d
        done += 1
    return done, max_depth
