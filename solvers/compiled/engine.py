"""The one compiled tree search: rollout-only, POMCP and POMCP-DPW are settings of this loop.

``search`` runs simulations from root node 0 of a :class:`~pomdpkit.solvers.compiled.tree.VectorTree`. One
simulation descends the tree choosing actions with the ``select`` kernel (a criterion of
:mod:`~pomdpkit.solvers.compiled.criteria`), steps the problem's compiled model, and either follows an existing
child (its observation key matches, :data:`pomdpkit.compiled.CONTINUOUS` keys never do), or adds a new history node
and values it with the leaf, or, at the progressive-widening limit ``k_o * N(h, a) ** alpha_o``, revisits a child
in proportion to its arrivals from one of its states. The return is then backed up the path.

- POMCP: ``k_o = inf`` (widening never limits, every observation is followed);
- POMCP-DPW: finite ``k_o``, ``alpha_o``;
- rollout-only: ``expand = 0`` (no node below the root: every step from the root goes to the leaf) with the
  round-robin criterion;
- POMCPOW: ``weighted = 1``: a new node keeps its observation (the model's ``observe``); every pass through a
  node adds a state weighted by the node's observation likelihood (``observation_log_likelihood``; 1 for a state
  that produced the observation itself) and goes on from a state drawn by weight, with its reward.

Leaves: a constant, a uniformly random rollout over the model's own ``step`` (the default, so every problem with a
compiled model searches compiled), or a compiled estimator (``pomdpkit.compiled.CompiledLeaf``). Every random
draw (the engine's and the kernels') comes from one ``pomdpkit.compiled_random`` stream, the ``stream`` argument.
Everything the search needs arrives as arguments: numba compiles one specialization per (model, criterion, leaf)
and caches none on disk (a cache index of functions taking functions fails once it holds one from a module the
current process has not imported). :func:`bind` fixes the seven kernels of one planner, so a call from Python
types only arrays.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pomdpkit.compiled_random import integers, uniform

# config: the float64 vector of the search's settings
(DEPTH, GAMMA, K_O, ALPHA_O, INIT_N, INIT_Q, LEAF_KIND, LEAF_VALUE, EXPAND, N_ACTIONS, WEIGHTED, SPREAD,
 PARTICLES) = range(13)
CONFIG_SIZE = 13
LEAF_CONSTANT, LEAF_RANDOM, LEAF_ESTIMATE = 0, 1, 2


def config(depth: int, gamma: float, n_actions: int, k_o: float = math.inf, alpha_o: float = 1.0, init_n: int = 0,
           init_q: float = 0.0, leaf_kind: int = LEAF_RANDOM, leaf_value: float = 0.0, expand: bool = True,
           weighted: bool = False, spread: bool = True, particles: bool = True):
    """The settings vector ``search`` reads; ``spread``: keep each history's least and greatest simulated return
    (``h_low``, ``h_high``: what a criterion with ``reads_spread`` reads; False leaves them at their start);
    ``particles``: keep each simulated state in the node it reached (forced on with widening or weighting, which
    read them; False leaves every node but the root without particles)."""
    values = np.zeros(CONFIG_SIZE)
    values[[DEPTH, GAMMA, K_O, ALPHA_O, INIT_N, INIT_Q, LEAF_KIND, LEAF_VALUE, EXPAND, N_ACTIONS, WEIGHTED, SPREAD,
            PARTICLES]] = (depth, gamma, k_o, alpha_o, init_n, init_q, leaf_kind, leaf_value, float(expand),
                           n_actions, float(weighted), float(spread), float(particles))
    return values


_BOUND: dict = {}


def bind(step, rollout_step, is_terminal, observe, log_likelihood, select, estimate):
    """:func:`search` with its seven kernels fixed (compiled once per process and set of kernels):
    ``bound(model_data, select_params, leaf_data, stream, roots, first_root, queries, tree, config)``. numba types
    every argument of every call from Python, ~2 us for each function argument: ~30 us a decision unbound."""
    key = (step, rollout_step, is_terminal, observe, log_likelihood, select, estimate)
    if key not in _BOUND:
        @numba.njit
        def bound(model_data, select_params, leaf_data, stream, roots, first_root, queries, tree, config):
            return search(step, rollout_step, is_terminal, observe, log_likelihood, model_data, select,
                          select_params, estimate, leaf_data, stream, roots, first_root, queries, tree, config)

        _BOUND[key] = bound
    return _BOUND[key]


@numba.njit(cache=True)
def no_estimate(state, depth, stream, data):
    """The ``estimate`` argument when the leaf is a constant or a random rollout (never called)."""
    return 0.0


@numba.njit(cache=True)
def no_observe(next_state, action_index, stream, data):
    """The ``observe`` argument when the search is not weighted (never called)."""
    return np.zeros(1)


@numba.njit(cache=True)
def no_log_likelihood(observation, action_index, next_state, data):
    """The ``observation_log_likelihood`` argument when the search is not weighted (never called)."""
    return 0.0


@numba.njit(cache=True)
def _draw_by_weight(h, stream, h_head, h_count, h_weight, p_next, p_weight):
    """A particle of node ``h`` drawn in proportion to its weight (uniformly when every weight is 0)."""
    p = h_head[h]
    if h_weight[h] > 0.0:
        target = uniform(stream) * h_weight[h]
        while p_next[p] >= 0 and target >= p_weight[p]:
            target -= p_weight[p]
            p = p_next[p]
        return p
    for _ in range(integers(stream, h_count[h])):
        p = p_next[p]
    return p


# Compiled without numba's reference counting (``_nrt=False``: it allocates nothing): a function taking arrays
# otherwise counts a reference to each of them (the model's data tuple's included) in and out at every call, and
# the rollout is called once per simulation; inlined (``inline="always"``) it pays the same counts at its call
# site. Without them the buffers swap for free. Measured against the loop written out in the search: ~7 % of a
# Tiger search inlined, ~2.5 % for this call.
@numba.njit(cache=False, _nrt=False)  # takes functions: not cached (module docstring)
def random_rollout(step, is_terminal, data, state, steps, n_actions, gamma, stream, here, there):
    """Discounted return of uniformly random actions from ``state`` for at most ``steps`` steps or until terminal;
    ``here`` and ``there`` are two state buffers that the steps alternate between (no allocation; ``state`` may be
    ``here`` itself). The one random rollout: :func:`search`'s random leaf and AR-DESPOT's default policy."""
    for j in range(here.shape[0]):
        here[j] = state[j]
    total, weight, k = 0.0, 1.0, 0
    while k < steps and not is_terminal(here, data):
        reward, _ = step(here, integers(stream, n_actions), stream, data, there)
        total += weight * reward
        weight *= gamma
        k += 1
        here, there = there, here
    return total


@numba.njit(cache=True)
def backup(path_h, path_a, rewards, length, value, gamma, h_visits, h_low, h_high, a_visits, a_value, spread):
    """Back a simulation's return up its path: from the leaf ``value``, through ``length`` (history, action,
    reward) steps, update each action node's visits and running mean return, and each history's visits and (when
    ``spread``) the range of the returns simulated from it."""
    for i in range(length - 1, -1, -1):
        value = rewards[i] + gamma * value
        a, h = path_a[i], path_h[i]
        n = a_visits[a] + 1
        a_visits[a] = n
        a_value[a] += (value - a_value[a]) / n
        h_visits[h] += 1
        if spread:  # two more cache lines a step, read only by a criterion with reads_spread
            if value < h_low[h]:
                h_low[h] = value
            if value > h_high[h]:
                h_high[h] = value


@numba.njit(cache=True)
def _new_history(parent, key, depth, n_actions, init_n, init_q, h_visits, h_arrivals, h_depth, h_key, h_sibling,
                 h_head, h_count, h_low, h_high, h_weight, a_visits, a_value, a_first_child, a_children, a_arrivals,
                 used):
    """A new history node below action node ``parent``, its actions at (init_n, init_q); returns its id."""
    h = used[0]
    used[0] += 1
    h_visits[h], h_arrivals[h], h_depth[h], h_key[h] = 0, 0, depth, key
    h_head[h], h_count[h], h_low[h], h_high[h], h_weight[h] = -1, 0, np.inf, -np.inf, 0.0
    h_sibling[h] = a_first_child[parent]
    a_first_child[parent] = h
    a_children[parent] += 1
    for a in range(h * n_actions, (h + 1) * n_actions):
        a_visits[a], a_value[a], a_first_child[a], a_children[a], a_arrivals[a] = init_n, init_q, -1, 0, 0
    return h


@numba.njit(cache=False)
def search(step, rollout_step, is_terminal, observe, log_likelihood, model_data, select, select_params, estimate,
           leaf_data, stream, roots, first_root, queries, tree, config):
    """Run up to ``queries`` simulations from root node 0, simulation i starting from ``roots[first_root + i]``
    ((count, L) states); stop early when a simulation might not fit in the arrays (``tree``: the tuple of
    ``VectorTree.kernel_arrays``, updated in place). Returns (simulations run, deepest tree depth reached)."""
    (h_visits, h_arrivals, h_depth, h_key, h_sibling, h_head, h_count, h_low, h_high, h_weight, h_observation,
     a_visits, a_value, a_first_child, a_children, a_arrivals, p_state, p_reward, p_next, p_weight, used) = tree
    depth, gamma, n_actions = int(config[DEPTH]), config[GAMMA], int(config[N_ACTIONS])
    k_o, alpha_o, expand = config[K_O], config[ALPHA_O], config[EXPAND] != 0.0
    widening, weighted, spread = math.isfinite(k_o), config[WEIGHTED] != 0.0, config[SPREAD] != 0.0
    # a particle's reward is read only by a widening revisit or a weighted draw, its weight and a node's total
    # weight only by a weighted draw, an action's arrivals only by a widening revisit: POMCP writes none of them
    # (each is one more cache line a tree step)
    keep_rewards = widening or weighted
    # the states a node holds are read by a widening revisit, a weighted draw, and outside the search by root
    # states drawn from the kept particles or a tree shown in info: without those, storing them is three more
    # cache lines a tree step
    keep_particles = expand and (widening or weighted or config[PARTICLES] != 0.0)
    init_n, init_q = int(config[INIT_N]), config[INIT_Q]
    leaf_kind, leaf_value = int(config[LEAF_KIND]), config[LEAF_VALUE]
    path_h = np.empty(depth, np.int64)
    path_a = np.empty(depth, np.int64)
    rewards = np.empty(depth)
    size = roots.shape[1]
    # the current state lives in the buffer ``here``, copied in element by element, and a step writes into
    # ``there``: a view (roots[i], p_state[p]) taken or kept across steps costs a reference count in and out
    here, there = np.empty(size), np.empty(size)
    done, max_depth = 0, 0
    while done < queries:
        if used[0] + 1 > h_visits.shape[0] or used[1] + depth + 1 > p_reward.shape[0]:
            break
        for j in range(size):
            here[j] = roots[first_root + done, j]
        h, d, value = 0, 0, 0.0
        while d < depth and not is_terminal(here, model_data):
            first = h * n_actions
            chosen = select(h, first, n_actions, h_visits, h_low, h_high, a_visits, a_value, select_params)
            path_h[d] = h
            path_a[d] = chosen
            d += 1
            if not widening or a_children[chosen] < k_o * (a_visits[chosen] + 1) ** alpha_o:
                p = used[1]  # the next free particle: the next state is kept in it
                reward, key = step(here, chosen - first, stream, model_data, there)
                rewards[d - 1] = reward
                child = -1
                if expand and key >= 0:  # a discrete observation: an existing child may hold it already
                    node = a_first_child[chosen]
                    while node >= 0 and child < 0:
                        if h_key[node] == key:
                            child = node
                        node = h_sibling[node]
                is_new = child < 0
                if is_new and expand:
                    child = _new_history(chosen, key, d, n_actions, init_n, init_q, h_visits, h_arrivals, h_depth,
                                         h_key, h_sibling, h_head, h_count, h_low, h_high, h_weight, a_visits,
                                         a_value, a_first_child, a_children, a_arrivals, used)
                redrawn = False
                if keep_particles:  # keep the particle in its node
                    used[1] += 1
                    for j in range(size):
                        p_state[p, j] = there[j]
                    p_next[p] = h_head[child]
                    h_head[child] = p
                    h_count[child] += 1
                    if keep_rewards:
                        p_reward[p] = reward
                    if weighted:
                        p_weight[p] = 1.0  # it produced the node's observation: a draw from the node's posterior
                        if is_new:
                            h_observation[child, :] = observe(there, chosen - first, stream, model_data)
                            p_weight[p] = math.exp(log_likelihood(h_observation[child], chosen - first, there,
                                                                  model_data))
                        h_weight[child] += p_weight[p]
                        if not is_new:
                            p = _draw_by_weight(child, stream, h_head, h_count, h_weight, p_next, p_weight)
                            rewards[d - 1] = p_reward[p]
                            redrawn = True
                if redrawn:
                    for j in range(size):
                        here[j] = p_state[p, j]
                else:
                    for j in range(size):
                        here[j] = there[j]
                if is_new:
                    if expand:
                        h_arrivals[child] = 1
                        if widening:
                            a_arrivals[chosen] += 1
                    if d < depth and not is_terminal(here, model_data):
                        if leaf_kind == LEAF_RANDOM:
                            value = random_rollout(rollout_step, is_terminal, model_data, here, depth - d,
                                                   n_actions, gamma, stream, here, there)
                        elif leaf_kind == LEAF_ESTIMATE:
                            value = estimate(here, depth - d, stream, leaf_data)
                        else:
                            value = leaf_value
                    break
            else:
                # at the widening limit: revisit a child in proportion to its arrivals, from one of its states
                target = integers(stream, a_arrivals[chosen])
                child = a_first_child[chosen]
                while target >= h_arrivals[child]:
                    target -= h_arrivals[child]
                    child = h_sibling[child]
                if weighted:  # POMCPOW: a fresh state joins the child, weighted by its observation's likelihood
                    p = used[1]
                    reward, _ = step(here, chosen - first, stream, model_data, p_state[p])
                    used[1] += 1
                    p_reward[p], p_next[p] = reward, h_head[child]
                    p_weight[p] = math.exp(log_likelihood(h_observation[child], chosen - first, p_state[p],
                                                          model_data))
                    h_head[child] = p
                    h_count[child] += 1
                    h_weight[child] += p_weight[p]
                    p = _draw_by_weight(child, stream, h_head, h_count, h_weight, p_next, p_weight)
                else:
                    p = h_head[child]
                    for _ in range(integers(stream, h_count[child])):
                        p = p_next[p]
                for j in range(size):
                    here[j] = p_state[p, j]
                rewards[d - 1] = p_reward[p]
            h_arrivals[child] += 1
            if widening:
                a_arrivals[chosen] += 1
            h = child
        backup(path_h, path_a, rewards, d, value, gamma, h_visits, h_low, h_high, a_visits, a_value, spread)
        if d > max_depth:
            max_depth = d
        done += 1
    return done, max_depth
