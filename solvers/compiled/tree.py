"""The search tree of the compiled engine, in preallocated numpy arrays (node 0 is the root).

History node h: ``h_visits`` N(h), ``h_arrivals`` (how often a simulation arrived at it from its parent action),
``h_depth``, ``h_key`` (the observation key that led to it, see ``pomdpkit.compiled``), ``h_sibling`` (the next
child of the same action node, -1 at the end), ``h_low`` / ``h_high`` (the least and greatest return simulated
from it, for the normalised criterion) and its particles as a linked list: ``h_head`` (first particle or -1) and
``h_count``. Its A action nodes are h * A ... h * A + A - 1: ``a_visits``, ``a_value``, ``a_first_child`` (-1 when
none), ``a_children`` (how many) and ``a_arrivals`` (the sum of its children's arrivals). Particle p:
``p_state[p]`` (a state vector), ``p_reward[p]`` (the reward of the step that produced it) and ``p_next[p]``.
``used`` counts history nodes and particles in use; the arrays grow when a simulation might not fit.
Weighted observation nodes (POMCPOW) also use ``h_observation`` (the node's observation vector), ``h_weight`` (the
sum of its particles' weights) and ``p_weight``.
Layout: the fields a tree step reads are the fields of one record per node (strided views of a structured
array), 16 bytes each: a history's ``h_key`` (64-bit: a key may use every bit), ``h_visits`` and ``h_sibling``
(32-bit), an action's ``a_value`` (64-bit float), ``a_visits`` and ``a_first_child`` (32-bit); so a node's actions
take 16 bytes each and a cache line holds four. Counts and ids are 32-bit (a tree of 2^31 nodes would not fit in
memory anyway); the other arrays are contiguous.
"""

from __future__ import annotations

import numba
import numpy as np

from ..tree import SearchTree

_HISTORY = ("h_visits", "h_arrivals", "h_depth", "h_key", "h_sibling", "h_head", "h_count", "h_low", "h_high",
            "h_weight", "h_observation")
_ACTION = ("a_visits", "a_value", "a_first_child", "a_children", "a_arrivals")
_PARTICLE = ("p_state", "p_reward", "p_next", "p_weight")
_FLOAT = ("h_low", "h_high", "h_weight")
_HISTORY_RECORD = np.dtype([("h_key", np.int64), ("h_visits", np.int32), ("h_sibling", np.int32)])
_ACTION_RECORD = np.dtype([("a_value", np.float64), ("a_visits", np.int32), ("a_first_child", np.int32)])
_COUNTS = ("h_arrivals", "h_count")  # 32-bit, in arrays of their own (as is a_children)


class VectorTree:
    """A tree over ``n_actions`` actions and states of ``state_size`` floats, with room for ``histories`` history
    nodes and ``particles`` particles; every action starts at ``init_n`` visits and value ``init_q``."""

    def __init__(self, n_actions: int, state_size: int, histories: int, particles: int,
                 init_n: int = 0, init_q: float = 0.0, observation_size: int = 1):
        self.n_actions, self.state_size, self.observation_size = n_actions, state_size, observation_size
        self.init_n, self.init_q = int(init_n), float(init_q)
        self._allocate(histories, particles)
        self.clear()

    def clear(self) -> None:
        """Forget every node but a fresh root, keeping the arrays: a new search reuses the memory (a new node's
        fields are all set when the search adds it, a particle's when it is written)."""
        self.used = np.array([1, 0], np.int64)
        self.h_visits[0] = self.h_arrivals[0] = self.h_depth[0] = self.h_count[0] = 0
        self.h_key[0] = self.h_sibling[0] = self.h_head[0] = -1
        self.h_low[0], self.h_high[0], self.h_weight[0] = np.inf, -np.inf, 0.0
        self.h_observation[0] = 0.0
        n = self.n_actions
        self.a_visits[:n], self.a_value[:n], self.a_first_child[:n] = self.init_n, self.init_q, -1
        self.a_children[:n] = self.a_arrivals[:n] = 0

    def fits(self, n_actions: int, state_size: int, histories: int, particles: int, init_n: int, init_q: float,
             observation_size: int) -> bool:
        """Whether a tree of these shapes and priors, with room for ``histories`` history nodes and ``particles``
        particles, can be this one :meth:`clear`-ed."""
        return ((self.n_actions, self.state_size, self.observation_size, self.init_n, self.init_q)
                == (n_actions, state_size, observation_size, int(init_n), float(init_q))
                and self.capacity[0] >= histories and self.capacity[1] >= particles)

    def _allocate(self, histories: int, particles: int) -> None:
        # The fields a tree step reads together sit side by side in memory: at an action node N and Q of every
        # action and the first child of the chosen one, at a history node its key, sibling and visits; the rarely
        # read fields stay in arrays of their own.
        nodes = np.zeros(histories, _HISTORY_RECORD)
        for name in _HISTORY_RECORD.names:
            setattr(self, name, nodes[name])
        for name in _HISTORY[:-1]:
            if name not in _HISTORY_RECORD.names:
                kind = float if name in _FLOAT else np.int32 if name in _COUNTS else np.int64
                setattr(self, name, np.zeros(histories, kind))
        self.h_observation = np.zeros((histories, self.observation_size))
        actions = np.zeros(histories * self.n_actions, _ACTION_RECORD)
        for name in _ACTION_RECORD.names:
            setattr(self, name, actions[name])
        self.a_first_child[:] = -1
        self.a_children = np.zeros(histories * self.n_actions, np.int32)
        self.a_arrivals = np.zeros(histories * self.n_actions, np.int64)
        self.p_state = np.zeros((particles, self.state_size))
        self.p_reward = np.zeros(particles)
        self.p_next = np.zeros(particles, np.int64)
        self.p_weight = np.zeros(particles)

    @property
    def n_histories(self) -> int:
        return int(self.used[0])

    @property
    def capacity(self) -> tuple[int, int]:
        """(history nodes, particles) the arrays hold."""
        return self.h_visits.shape[0], self.p_reward.shape[0]

    def grow(self, histories: int, particles: int) -> None:
        """Make room for at least ``histories`` more history nodes and ``particles`` more particles (and at least
        double), keeping every value."""
        old = {name: getattr(self, name) for name in _HISTORY + _ACTION + _PARTICLE}
        self._allocate(max(2 * old["h_visits"].shape[0], int(self.used[0]) + histories),
                       max(2 * old["p_reward"].shape[0], int(self.used[1]) + particles))
        for name, values in old.items():
            getattr(self, name)[: values.shape[0]] = values

    def kernel_arrays(self) -> tuple:
        """The arrays as the engine takes them (one tuple)."""
        return (self.h_visits, self.h_arrivals, self.h_depth, self.h_key, self.h_sibling, self.h_head, self.h_count,
                self.h_low, self.h_high, self.h_weight, self.h_observation, self.a_visits, self.a_value,
                self.a_first_child, self.a_children, self.a_arrivals, self.p_state, self.p_reward, self.p_next,
                self.p_weight, self.used)

    def root_actions(self, actions: tuple) -> list[tuple]:
        """(action, visits, mean return) of the root's action nodes."""
        return [(a, int(self.a_visits[i]), float(self.a_value[i])) for i, a in enumerate(actions)]

    def child(self, action_index: int, key: int) -> int:
        """The history node under the root reached by ``action_index`` then observation ``key`` (-1 if none)."""
        child = int(self.a_first_child[action_index])
        while child >= 0 and int(self.h_key[child]) != key:
            child = int(self.h_sibling[child])
        return child

    def subtree(self, history: int, histories: int = 0, particles: int = 0, into: VectorTree | None = None
                ) -> VectorTree:
        """A tree holding a copy of everything under ``history`` (which becomes node 0), with room for
        ``histories`` more history nodes and ``particles`` more particles: ``into`` (another tree, overwritten)
        when it has the room, else a new one sized to the subtree plus that room and half as much again (so that
        the next subtree fits in it, step after step). The old tree's memory is not kept, so a tree reused step
        after step stays within 1.5 times what one search makes it."""
        size, count = _subtree_size(history, self.n_actions, self.a_first_child, self.h_sibling, self.h_count)
        shape = (self.n_actions, self.state_size, size + histories + 1, count + particles + 1, self.init_n,
                 self.init_q, self.observation_size)
        if into is not None and into is not self and into.fits(*shape):
            new = into
        else:
            new = VectorTree.__new__(VectorTree)
            new.n_actions, new.state_size, new.init_n, new.init_q = self.n_actions, self.state_size, self.init_n, \
                self.init_q
            new.observation_size = self.observation_size
            new._allocate((3 * (size + histories)) // 2 + 1, (3 * (count + particles)) // 2 + 1)
        new.used = np.zeros(2, np.int64)
        _copy_subtree(history, self.n_actions, self.kernel_arrays(), new.kernel_arrays())
        return new

    def particles(self, h: int) -> np.ndarray:
        """The state vectors held by history node ``h`` (a copy, (count, L)), oldest first."""
        out, p = [], int(self.h_head[h])
        while p >= 0:
            out.append(self.p_state[p])
            p = int(self.p_next[p])
        return np.array(out[::-1], dtype=float).reshape(len(out), self.state_size)

    def add_particles(self, h: int, states: np.ndarray) -> None:
        """Add the state vectors ``states`` (count, L) to history node ``h`` (reward 0: a root's particles)."""
        self.grow(0, len(states)) if int(self.used[1]) + len(states) > self.capacity[1] else None
        for state in states:
            p = int(self.used[1])
            self.p_state[p], self.p_reward[p], self.p_next[p], self.p_weight[p] = state, 0.0, self.h_head[h], 1.0
            self.h_head[h] = p
            self.h_weight[h] += 1.0
            self.h_count[h] += 1
            self.used[1] += 1

    def to_search_tree(self, actions: tuple, from_vector, observation_of_key=None) -> SearchTree:
        """The tree as a :class:`SearchTree` (for ``TreeView``'s JSON and DOT export); observations are shown by
        ``observation_of_key(key)`` (default: the key), states by ``from_vector``."""
        tree = SearchTree()
        pending = [(0, 0)]
        while pending:
            h, new_h = pending.pop()
            tree.h_visits[new_h] = int(self.h_visits[h])
            tree.h_arrivals[new_h] = int(self.h_arrivals[h])
            tree.h_particles[new_h] = [from_vector(v) for v in self.particles(h)]
            for i, action in enumerate(actions):
                a = h * self.n_actions + i
                new_a = tree.add_action(new_h, action, int(self.a_visits[a]), float(self.a_value[a]))
                child = int(self.a_first_child[a])
                while child >= 0:
                    key = int(self.h_key[child])
                    shown = key if observation_of_key is None or key < 0 else observation_of_key(key)
                    # continuous keys repeat: the node id keeps them apart
                    new_child = tree.add_observation(new_a, (key, child), shown, int(self.h_depth[child]))
                    pending.append((child, new_child))
                    child = int(self.h_sibling[child])
        return tree


@numba.njit(cache=True)
def _subtree_size(root, n_actions, a_first_child, h_sibling, h_count):
    """(history nodes, particles) under ``root``, itself included."""
    stack = [root]
    histories, particles = 0, 0
    while len(stack) > 0:
        h = stack.pop()
        histories += 1
        particles += h_count[h]
        for a in range(h * n_actions, (h + 1) * n_actions):
            child = a_first_child[a]
            while child >= 0:
                stack.append(child)
                child = h_sibling[child]
    return histories, particles


@numba.njit(cache=True)
def _copy_subtree(root, n_actions, old, new):
    """Copy the subtree under ``root`` of ``old`` into ``new`` (kernel_arrays tuples): breadth-first ids, root 0,
    depths relative to the root, children and particles in their order."""
    (h_visits, h_arrivals, h_depth, h_key, h_sibling, h_head, h_count, h_low, h_high, h_weight, h_observation,
     a_visits, a_value, a_first_child, a_children, a_arrivals, p_state, p_reward, p_next, p_weight, used) = old
    (n_h_visits, n_h_arrivals, n_h_depth, n_h_key, n_h_sibling, n_h_head, n_h_count, n_h_low, n_h_high,
     n_h_weight, n_h_observation, n_a_visits, n_a_value, n_a_first_child, n_a_children, n_a_arrivals, n_p_state,
     n_p_reward, n_p_next, n_p_weight, n_used) = new
    queue = np.empty(n_h_visits.shape[0], np.int64)
    queue[0] = root
    tail, n_p, base = 1, 0, h_depth[root]
    n_h_sibling[0] = -1
    for h in range(n_h_visits.shape[0]):
        if h == tail:
            break
        old_h = queue[h]
        n_h_visits[h], n_h_arrivals[h], n_h_depth[h] = h_visits[old_h], h_arrivals[old_h], h_depth[old_h] - base
        n_h_key[h] = h_key[old_h] if h > 0 else -1
        n_h_low[h], n_h_high[h], n_h_weight[h] = h_low[old_h], h_high[old_h], h_weight[old_h]
        n_h_observation[h, :] = h_observation[old_h]
        # particles: a linked list, newest first; copy it in the same order
        n_h_head[h], n_h_count[h], last, p = -1, 0, -1, h_head[old_h]
        while p >= 0:
            n_p_state[n_p, :] = p_state[p]
            n_p_reward[n_p], n_p_weight[n_p] = p_reward[p], p_weight[p]
            n_p_next[n_p] = -1
            if last < 0:
                n_h_head[h] = n_p
            else:
                n_p_next[last] = n_p
            last, n_p = n_p, n_p + 1
            n_h_count[h] += 1
            p = p_next[p]
        for i in range(n_actions):
            a, n_a = old_h * n_actions + i, h * n_actions + i
            n_a_visits[n_a], n_a_value[n_a] = a_visits[a], a_value[a]
            n_a_children[n_a], n_a_arrivals[n_a] = a_children[a], a_arrivals[a]
            n_a_first_child[n_a] = -1
            child, previous = a_first_child[a], -1
            while child >= 0:  # the children keep their order: the first child stays first
                queue[tail] = child
                n_h_sibling[tail] = -1
                if previous < 0:
                    n_a_first_child[n_a] = tail
                else:
                    n_h_sibling[previous] = tail
                previous, tail = tail, tail + 1
                child = h_sibling[child]
    n_used[0], n_used[1] = tail, n_p
