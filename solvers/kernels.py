"""Numba kernels of POMCP on a :class:`~pomdpkit.solvers.tabular.TabularModel` (imported only when used).

The same algorithm as :mod:`pomdpkit.solvers.pomcp`, on integer states, actions and observations, with the tree in
preallocated numpy arrays (see :class:`~pomdpkit.solvers.array_tree.ArrayTree` for the layout). All randomness comes
from the numpy Generator passed in (numba draws from its bit generator, advancing the caller's Generator).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _draw(start, cumulative, row, u):
    """Entry of CSR ``row`` whose cumulative probability first exceeds ``u``."""
    k = start[row]
    last = start[row + 1] - 1
    while k < last and u >= cumulative[k]:
        k += 1
    return k


@numba.njit(cache=True)
def random_rollout(rng, state, steps, n_actions, gamma, t_start, t_next, t_cumulative, t_reward, terminal):
    """Discounted return of uniformly random actions from ``state`` for at most ``steps`` steps."""
    total = 0.0
    weight = 1.0
    for _ in range(steps):
        if terminal[state]:
            break
        action = int(rng.random() * n_actions)
        k = _draw(t_start, t_cumulative, state * n_actions + action, rng.random())
        total += weight * t_reward[k]
        weight *= gamma
        state = t_next[k]
    return total


@numba.njit(cache=True)
def backup(path_h, path_a, rewards, length, value, gamma, h_visits, a_visits, a_value):
    """Back a simulation's return up its path: from the leaf ``value``, through ``length`` (history, action,
    reward) steps, update each action node's visit count and running mean return, and each history's visits.
    Shared by both compiled searches (this module's POMCP and ``dpw_kernels``' POMCP-DPW)."""
    for i in range(length - 1, -1, -1):
        value = rewards[i] + gamma * value
        a = path_a[i]
        n = a_visits[a] + 1
        a_visits[a] = n
        a_value[a] += (value - a_value[a]) / n
        h_visits[path_h[i]] += 1


@numba.njit(cache=True)
def pomcp_search(rng, queries, root_states, root_cumulative,
                 t_start, t_next, t_cumulative, t_reward, o_start, o_value, o_cumulative, terminal, n_actions,
                 h_visits, h_arrivals, h_depth, h_first, h_observation, h_head, h_count, p_state, p_next,
                 a_visits, a_value, a_children, used,
                 depth, c, gamma, init_n, init_q, random_leaf, leaf_value):
    """Run up to ``queries`` POMCP simulations from root node 0; stop early when a simulation might not fit in the
    arrays. ``used`` = [history nodes, action nodes, particles] in use, updated in place.
    Returns (simulations run, deepest depth reached)."""
    n_states = terminal.shape[0]
    path_h = np.empty(depth, np.int64)
    path_a = np.empty(depth, np.int64)
    rewards = np.empty(depth)
    last_root = root_states.shape[0] - 1
    done = 0
    max_depth = 0
    while done < queries:
        if (used[0] + 1 > h_visits.shape[0] or used[1] + n_actions > a_visits.shape[0]
                or used[2] + depth > p_state.shape[0]):
            break
        u = rng.random()
        k = 0
        while k < last_root and u >= root_cumulative[k]:
            k += 1
        state = root_states[k]
        h = 0
        d = 0
        n_path = 0
        value = 0.0
        while d < depth and not terminal[state]:
            first = h_first[h]
            if first < 0:
                first = used[1]
                h_first[h] = first
                for i in range(n_actions):
                    a_visits[first + i] = init_n
                    a_value[first + i] = init_q
                    a_children[first + i, :] = -1
                used[1] += n_actions
            n_h = h_visits[h]
            log_n = np.log(n_h) if n_h > 1 else 0.0
            chosen = -1
            best = -np.inf
            for i in range(n_actions):
                n = a_visits[first + i]
                if n == 0:
                    chosen = first + i
                    break
                score = a_value[first + i] + c * np.sqrt(log_n / n)
                if score > best:
                    chosen = first + i
                    best = score
            action = chosen - first
            k = _draw(t_start, t_cumulative, state * n_actions + action, rng.random())
            next_state = t_next[k]
            observation = o_value[_draw(o_start, o_cumulative, action * n_states + next_state, rng.random())]
            path_h[n_path] = h
            path_a[n_path] = chosen
            rewards[n_path] = t_reward[k]
            n_path += 1
            d += 1
            child = a_children[chosen, observation]
            is_new = child < 0
            if is_new:
                child = used[0]
                used[0] += 1
                h_visits[child] = 0
                h_arrivals[child] = 0
                h_depth[child] = h_depth[h] + 1
                h_first[child] = -1
                h_observation[child] = observation
                h_head[child] = -1
                h_count[child] = 0
                a_children[chosen, observation] = child
            h_arrivals[child] += 1
            p = used[2]
            used[2] += 1
            p_state[p] = next_state
            p_next[p] = h_head[child]
            h_head[child] = p
            h_count[child] += 1
            state = next_state
            if is_new:
                if d < depth and not terminal[state]:
                    if random_leaf:
                        value = random_rollout(rng, state, depth - d, n_actions, gamma,
                                               t_start, t_next, t_cumulative, t_reward, terminal)
                    else:
                        value = leaf_value
                break
            h = child
        backup(path_h, path_a, rewards, n_path, value, gamma, h_visits, a_visits, a_value)
        if d > max_depth:
            max_depth = d
        done += 1
    return done, max_depth


@numba.njit(cache=True)
def copy_subtree(root, n_actions,
                 h_visits, h_arrivals, h_depth, h_first, h_observation, h_head, p_state, p_next,
                 a_visits, a_value, a_children,
                 new_h_visits, new_h_arrivals, new_h_depth, new_h_first, new_h_observation, new_h_head, new_h_count,
                 new_p_state, new_p_next, new_a_visits, new_a_value, new_a_children, new_used):
    """Copy the subtree under history ``root`` into the ``new_`` arrays (root becomes node 0, breadth-first ids,
    depths relative to the root, particle order kept). Sets ``new_used``."""
    queue = np.empty(h_visits.shape[0], np.int64)
    queue[0] = root
    tail = 1
    n_a = 0
    n_p = 0
    base = h_depth[root]
    for new in range(h_visits.shape[0]):
        if new == tail:
            break
        old = queue[new]
        new_h_visits[new] = h_visits[old]
        new_h_arrivals[new] = h_arrivals[old]
        new_h_depth[new] = h_depth[old] - base
        new_h_observation[new] = h_observation[old] if new > 0 else -1
        # particles are a linked list, newest first: copy it in the same order
        new_h_head[new] = -1
        new_h_count[new] = 0
        last = -1
        p = h_head[old]
        while p >= 0:
            new_p_state[n_p] = p_state[p]
            new_p_next[n_p] = -1
            if last < 0:
                new_h_head[new] = n_p
            else:
                new_p_next[last] = n_p
            last = n_p
            n_p += 1
            new_h_count[new] += 1
            p = p_next[p]
        first = h_first[old]
        if first < 0:
            new_h_first[new] = -1
            continue
        new_h_first[new] = n_a
        for i in range(n_actions):
            new_a_visits[n_a + i] = a_visits[first + i]
            new_a_value[n_a + i] = a_value[first + i]
            for o in range(a_children.shape[1]):
                child = a_children[first + i, o]
                if child < 0:
                    new_a_children[n_a + i, o] = -1
                else:
                    queue[tail] = child
                    new_a_children[n_a + i, o] = tail
                    tail += 1
        n_a += n_actions
    new_used[0] = tail
    new_used[1] = n_a
    new_used[2] = n_p


@numba.njit(cache=True)
def node_particles(history, h_head, h_count, p_state, p_next):
    """State indices held by ``history``, oldest first."""
    out = np.empty(h_count[history], np.int64)
    i = h_count[history] - 1
    p = h_head[history]
    while p >= 0:
        out[i] = p_state[p]
        i -= 1
        p = p_next[p]
    return out
