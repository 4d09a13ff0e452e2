"""A DESPOT (determinized sparse partially observable tree) and the trials of anytime regularized DESPOT, written
once for both backends.

After Ye, Somani, Hsu & Lee (JAIR 2017), "DESPOT: Online POMDP Planning with Regularization". A *belief node* v
holds the particles (scenarios) that reach it; its weight is their number over K, the scenarios at the root. An
*action node* (v, a) steps every particle of v through a once and its belief-node children group the surviving
particles by observation, so every scenario follows one fixed path. Values are weighted sums: a node's bounds are
on ``sum over its particles of discount**depth * return / K``, so the root's are on the value of the belief.

Each belief node keeps ``lower`` (a lower bound on the regularized value: the default policy's value, raised by
backups), ``upper`` (an upper bound on it, lambda less per belief node of the policy below), ``utility`` (the same
upper bound without the regularization) and ``default`` (the default policy's value). A trial descends from the
root to the action with the largest ``upper`` and its child with the largest weighted excess uncertainty,
``WEU(v) = (upper - lower)(v) - xi * weight(v) * (upper - lower)(root)``, expanding leaves on the way; it ends at
the depth limit or where WEU <= 0, and the bounds are backed up the path (lower bounds only rise, upper bounds
only fall). With regularization a node falls back to its default policy where the subtree's upper bound, less
lambda per node, cannot beat it (a *blocker*; the paper's PRUNE).

The functions are written in the subset of Python numba compiles, over arrays, and built by :func:`build`: with
``numba.njit`` over a :class:`~pomdpkit.compiled.CompiledModel`'s kernels (``compiled/despot.py``), or as plain
Python over adaptors of the problem's own ``step`` with the same signatures (:mod:`despot_scenarios`).

Layout (:class:`TreeArrays`; alpha vectors are passed transposed, shape (S, K)): ``vi[v] = (parent action node
or -1, depth, first particle, particles, first action node or -1)``, ``vf[v] = (lower, upper, utility,
default)``; ``qi[q] = (parent, first child, children)``, ``qf[q] = (discounted mean reward less lambda, lower,
upper, utility)``; ``particles`` the state rows of the nodes' particles; ``states`` the state vectors;
``sizes = (belief nodes, action nodes, particles, states, deepest depth)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

# columns
PARENT, DEPTH, START, COUNT, FIRST = range(5)
LOWER, UPPER, UTILITY, DEFAULT = range(4)
Q_PARENT, Q_CHILD, Q_CHILDREN = range(3)
Q_STEP, Q_LOWER, Q_UPPER, Q_UTILITY = range(4)
N_V, N_Q, N_P, N_S, MAX_DEPTH = range(5)
# config vector
GAMMA, DEPTH_LIMIT, LAMBDA, XI, K, N_ACTIONS, LOWER_KIND, LOWER_VALUE, UPPER_KIND, UPPER_VALUE, LEAF_KIND, \
    LEAF_VALUE = range(12)
CONFIG_SIZE = 12
BOUND_ALPHA, BOUND_ROLLOUT, BOUND_CONSTANT = 0, 1, 2
LEAF_CONSTANT, LEAF_RANDOM, LEAF_ESTIMATE = 0, 1, 2  # as the engine's
RAN, FULL, CLOSED = 0, 1, 2  # why a batch of trials stopped: done, the arrays are full, the root's bounds met
_CLOSED = 1e-6


def build(jit, random_rollout):
    """The tree's functions, each decorated by ``jit`` (``numba.njit`` or the identity); ``random_rollout`` is the
    engine's compiled random rollout (None in Python, where the default policy is always an estimator). Their
    ``rng`` is what the model's functions draw from: a Generator in Python, a ``pomdpkit.compiled_random``
    stream compiled."""

    @jit
    def particle_value(state, steps, rollout_step, is_terminal, data, estimate, leaf_data, config, rng, here, there):
        """The default policy's discounted return from ``state`` over at most ``steps`` steps."""
        kind = config[LEAF_KIND]
        if kind == LEAF_RANDOM:
            return random_rollout(rollout_step, is_terminal, data, state, steps, int(config[N_ACTIONS]),
                                  config[GAMMA], rng, here, there)
        if kind == LEAF_CONSTANT:
            return config[LEAF_VALUE]
        return estimate(state, steps, rng, leaf_data)

    @jit
    def node_value(kind, value, alphas, start, count, steps, scale, particles, states, rollout_step, is_terminal,
                   data, estimate, leaf_data, index_of, index_data, config, rng, here, there):
        """A bound's value of the particles ``particles[start:start + count]``, times ``scale``."""
        if kind == BOUND_CONSTANT:
            return value * count * scale
        if kind == BOUND_ROLLOUT:
            total = 0.0
            for j in range(start, start + count):
                total += particle_value(states[particles[j]], steps, rollout_step, is_terminal, data, estimate,
                                        leaf_data, config, rng, here, there)
            return total * scale
        totals = np.zeros(alphas.shape[1])  # alphas is (S, K): a state's K values are contiguous
        for j in range(start, start + count):
            row = index_of(states[particles[j]], index_data)
            for k in range(alphas.shape[1]):
                totals[k] += alphas[row, k]
        return totals.max() * scale

    @jit
    def add_node(parent, depth, start, count, arrays, step, rollout_step, is_terminal, data, estimate, leaf_data,
                 index_of, index_data, bounds, config, rng, here, there):
        """A new belief node with the paper's initial bounds: the default policy's value below, the upper bound less
        lambda above (never below the lower bound; equal to it at the depth limit)."""
        vi, vf, qi, qf, particles, states, sizes = arrays
        lower_alphas, upper_alphas = bounds
        v = sizes[N_V]
        sizes[N_V] += 1
        sizes[MAX_DEPTH] = max(sizes[MAX_DEPTH], depth)
        steps = int(config[DEPTH_LIMIT]) - depth
        scale = config[GAMMA] ** depth / config[K]
        low = node_value(int(config[LOWER_KIND]), config[LOWER_VALUE], lower_alphas, start, count, steps, scale,
                         particles, states, rollout_step, is_terminal, data, estimate, leaf_data, index_of,
                         index_data, config, rng, here, there)
        high = node_value(int(config[UPPER_KIND]), config[UPPER_VALUE], upper_alphas, start, count, steps, scale,
                          particles, states, rollout_step, is_terminal, data, estimate, leaf_data, index_of,
                          index_data, config, rng, here, there)
        utility = low if steps <= 0 else max(high, low)
        vi[v, PARENT], vi[v, DEPTH], vi[v, START], vi[v, COUNT], vi[v, FIRST] = parent, depth, start, count, -1
        vf[v, LOWER], vf[v, UPPER] = low, max(utility - config[LAMBDA], low)
        vf[v, UTILITY], vf[v, DEFAULT] = utility, low
        return v

    @jit
    def expand(v, arrays, step, rollout_step, is_terminal, data, estimate, leaf_data, index_of, index_data, bounds,
               config, rng, here, there):
        """Add v's action nodes and their children; False (nothing changed) when the arrays lack the room."""
        vi, vf, qi, qf, particles, states, sizes = arrays
        n_actions, start, n, depth = int(config[N_ACTIONS]), vi[v, START], vi[v, COUNT], vi[v, DEPTH]
        need = n_actions * n
        if (sizes[N_Q] + n_actions > qi.shape[0] or sizes[N_V] + need > vi.shape[0]
                or sizes[N_P] + need > particles.shape[0] or sizes[N_S] + need > states.shape[0]):
            return False
        first = sizes[N_Q]
        sizes[N_Q] += n_actions
        vi[v, FIRST] = first
        keys, rows, group_of = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
        group_keys, counts, offsets = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
        scale = config[GAMMA] ** depth / config[K]
        for a in range(n_actions):
            q = first + a
            total, alive = 0.0, 0
            for i in range(n):
                row = sizes[N_S]
                sizes[N_S] += 1
                reward, key = step(states[particles[start + i]], a, rng, data, states[row])
                total += reward
                if not is_terminal(states[row], data):
                    keys[alive], rows[alive] = key, row
                    alive += 1
            qi[q, Q_PARENT], qi[q, Q_CHILD], qi[q, Q_CHILDREN] = v, sizes[N_V], 0
            qf[q, Q_STEP] = total * scale - config[LAMBDA]
            # Group by observation in order of first appearance: a linear scan, as a node has few observations.
            groups = 0
            for i in range(alive):
                g = 0
                while g < groups and group_keys[g] != keys[i]:
                    g += 1
                if g == groups:
                    group_keys[g], counts[g] = keys[i], 0
                    groups += 1
                group_of[i] = g
                counts[g] += 1
            base = sizes[N_P]
            for g in range(groups):
                offsets[g] = base
                base += counts[g]
            for i in range(alive):
                particles[offsets[group_of[i]]] = rows[i]
                offsets[group_of[i]] += 1
            for g in range(groups):
                add_node(q, depth + 1, offsets[g] - counts[g], counts[g], arrays, step, rollout_step, is_terminal,
                         data, estimate, leaf_data, index_of, index_data, bounds, config, rng, here, there)
            sizes[N_P] = base
            qi[q, Q_CHILDREN] = groups
            lower = upper = utility = qf[q, Q_STEP]
            utility += config[LAMBDA]
            for c in range(qi[q, Q_CHILD], qi[q, Q_CHILD] + qi[q, Q_CHILDREN]):
                lower += vf[c, LOWER]
                upper += vf[c, UPPER]
                utility += vf[c, UTILITY]
            qf[q, Q_LOWER], qf[q, Q_UPPER], qf[q, Q_UTILITY] = lower, upper, utility
        return True

    @jit
    def tighten(values, i, lower, upper, utility, low_col, up_col, util_col):
        """Raise the lower bound, lower the upper ones; where a heuristic upper bound proves wrong for these
        scenarios (the lower bound, a policy's value on them, passed it) it rises to the lower bound."""
        low = max(values[i, low_col], lower)
        values[i, low_col] = low
        values[i, up_col] = max(min(values[i, up_col], upper), low)
        values[i, util_col] = max(min(values[i, util_col], utility), low)

    @jit
    def backup(v, arrays, config):
        """Back up the bounds from belief node v to the root."""
        vi, vf, qi, qf, particles, states, sizes = arrays
        n_actions = int(config[N_ACTIONS])
        while True:
            first = vi[v, FIRST]
            if first >= 0:
                lower = upper = vf[v, DEFAULT]
                utility = -np.inf
                for q in range(first, first + n_actions):
                    lower, upper = max(lower, qf[q, Q_LOWER]), max(upper, qf[q, Q_UPPER])
                    utility = max(utility, qf[q, Q_UTILITY])
                tighten(vf, v, lower, upper, utility, LOWER, UPPER, UTILITY)
            q = vi[v, PARENT]
            if q < 0:
                return
            lower = upper = qf[q, Q_STEP]
            utility = upper + config[LAMBDA]
            for c in range(qi[q, Q_CHILD], qi[q, Q_CHILD] + qi[q, Q_CHILDREN]):
                lower += vf[c, LOWER]
                upper += vf[c, UPPER]
                utility += vf[c, UTILITY]
            tighten(qf, q, lower, upper, utility, Q_LOWER, Q_UPPER, Q_UTILITY)
            v = qi[q, Q_PARENT]

    @jit
    def grandparent(v, vi, qi):
        """The belief node two levels above v, -1 at the root."""
        q = vi[v, PARENT]
        return -1 if q < 0 else qi[q, Q_PARENT]

    @jit
    def exploit_blockers(v, arrays, config):
        """From v upwards, a node blocked by itself or an ancestor (whose unregularized upper bound, less lambda
        per node down to v, is no better than its default policy) falls back to its default policy (with its
        siblings, when an ancestor blocks), and the bounds are backed up. A lower bound a backup already raised
        above the default is kept, so both remain bounds."""
        vi, vf, qi, qf, particles, states, sizes = arrays
        while v >= 0:
            blocker, count, x = -1, 1, v
            while x >= 0:
                if vf[x, UTILITY] - count * config[LAMBDA] <= vf[x, DEFAULT]:
                    blocker = x
                    break
                count += 1
                x = grandparent(x, vi, qi)
            if blocker < 0:
                return
            q = vi[v, PARENT]
            first, last = (v, v + 1) if q < 0 or blocker == v else (qi[q, Q_CHILD], qi[q, Q_CHILD] + qi[q, Q_CHILDREN])
            for node in range(first, last):
                value = max(vf[node, DEFAULT], vf[node, LOWER])
                vf[node, LOWER] = vf[node, UPPER] = vf[node, UTILITY] = value
            backup(v, arrays, config)
            v = grandparent(v, vi, qi)

    @jit
    def weu(v, vi, vf, config):
        """The weighted excess uncertainty of belief node v."""
        gap_root = vf[0, UPPER] - vf[0, LOWER]
        return vf[v, UPPER] - vf[v, LOWER] - config[XI] * vi[v, COUNT] / config[K] * gap_root

    @jit
    def trial(arrays, step, rollout_step, is_terminal, data, estimate, leaf_data, index_of, index_data, bounds, config,
              rng, here, there):
        """One trial from the root: the belief node it ended at, or -1 when an expansion found the arrays full."""
        vi, vf, qi, qf, particles, states, sizes = arrays
        v = 0
        while True:
            if config[LAMBDA] > 0:
                exploit_blockers(v, arrays, config)
            if vf[v, UPPER] - vf[v, LOWER] <= 0:
                return v
            if vi[v, FIRST] < 0 and not expand(v, arrays, step, rollout_step, is_terminal, data, estimate, leaf_data,
                                               index_of, index_data, bounds, config, rng, here, there):
                return -1
            first = vi[v, FIRST]
            best_q = first
            for q in range(first + 1, first + int(config[N_ACTIONS])):
                if qf[q, Q_UPPER] > qf[best_q, Q_UPPER]:
                    best_q = q
            if qi[best_q, Q_CHILDREN] == 0:
                return v
            best, best_weu = -1, -np.inf
            for c in range(qi[best_q, Q_CHILD], qi[best_q, Q_CHILD] + qi[best_q, Q_CHILDREN]):
                value = weu(c, vi, vf, config)
                if value >= best_weu:  # the last of equals, as the authors' code
                    best, best_weu = c, value
            v = best
            if vi[v, DEPTH] >= config[DEPTH_LIMIT] or best_weu <= 0:
                return v

    @jit
    def start(count, arrays, step, rollout_step, is_terminal, data, estimate, leaf_data, index_of, index_data, bounds,
              config, rng, here, there):
        """The root over state rows 0 .. count - 1, expanded (the decision needs its actions) and backed up."""
        vi, vf, qi, qf, particles, states, sizes = arrays
        sizes[:] = 0
        for i in range(count):
            particles[i] = i
        sizes[N_P], sizes[N_S] = count, count
        add_node(-1, 0, 0, count, arrays, step, rollout_step, is_terminal, data, estimate, leaf_data, index_of,
                 index_data, bounds, config, rng, here, there)
        if not expand(0, arrays, step, rollout_step, is_terminal, data, estimate, leaf_data, index_of, index_data,
                      bounds, config, rng, here, there):
            return False
        backup(0, arrays, config)
        return True

    @jit
    def run(trials, arrays, step, rollout_step, is_terminal, data, estimate, leaf_data, index_of, index_data, bounds,
            config, rng, here, there):
        """Up to ``trials`` trials, each backed up: (trials done, RAN / FULL / CLOSED)."""
        vf = arrays[1]
        for t in range(trials):
            if vf[0, UPPER] - vf[0, LOWER] <= _CLOSED:
                return t, CLOSED
            v = trial(arrays, step, rollout_step, is_terminal, data, estimate, leaf_data, index_of, index_data, bounds,
                      config, rng, here, there)
            if v < 0:
                return t, FULL
            backup(v, arrays, config)
        return trials, RAN

    return start, run


class TreeArrays:
    """The arrays of a DESPOT (layout in the module docstring), each doubled when an expansion could overflow it."""

    def __init__(self, width: int, scenarios: int, n_actions: int):
        self.most = scenarios * n_actions  # the most belief nodes, particles and states one expansion adds
        self.n_actions = n_actions
        self.vi = np.zeros((16 * self.most, 5), np.int64)
        self.vf = np.zeros((16 * self.most, 4))
        self.qi = np.zeros((1024 * n_actions, 3), np.int64)
        self.qf = np.zeros((1024 * n_actions, 4))
        self.particles = np.zeros(64 * self.most, np.int64)
        self.states = np.zeros((64 * self.most, width))
        self.sizes = np.zeros(5, np.int64)

    def as_tuple(self) -> tuple:
        """The arrays in the order the tree's functions take them."""
        return self.vi, self.vf, self.qi, self.qf, self.particles, self.states, self.sizes

    def grow(self) -> None:
        """Double the arrays the next expansion could overflow, keeping what is in them."""
        used = {"vi": N_V, "vf": N_V, "qi": N_Q, "qf": N_Q, "particles": N_P, "states": N_S}
        for name, counter in used.items():
            old = getattr(self, name)
            if self.sizes[counter] + (self.n_actions if counter == N_Q else self.most) <= old.shape[0]:
                continue
            new = np.zeros((2 * old.shape[0],) + old.shape[1:], old.dtype)
            new[:len(old)] = old
            setattr(self, name, new)

    @property
    def size(self) -> int:
        """The number of belief nodes."""
        return int(self.sizes[N_V])

    @property
    def max_depth(self) -> int:
        """The depth of the deepest belief node, in steps from the root."""
        return int(self.sizes[MAX_DEPTH])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, unregularized upper) of every belief node, in the order they were added."""
        return self.vf[:self.size, LOWER].copy(), self.vf[:self.size, UTILITY].copy()

    def action_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, unregularized upper) of every action node."""
        n = int(self.sizes[N_Q])
        return self.qf[:n, Q_LOWER].copy(), self.qf[:n, Q_UTILITY].copy()

    def root(self) -> tuple[float, float]:
        """The root's (lower, unregularized upper) bounds."""
        return float(self.vf[0, LOWER]), float(self.vf[0, UTILITY])

    def root_actions(self, actions: tuple) -> list[tuple[Any, int, float, dict]]:
        """``(action, scenarios, lower bound, {"lower", "upper"})`` per root action; ``upper`` unregularized."""
        first, n = int(self.vi[0, FIRST]), int(self.vi[0, COUNT])
        return [(action, n, float(self.qf[first + a, Q_LOWER]),
                 {"lower": float(self.qf[first + a, Q_LOWER]), "upper": float(self.qf[first + a, Q_UTILITY])})
                for a, action in enumerate(actions)]
