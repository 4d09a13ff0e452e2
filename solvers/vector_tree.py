"""The POMCP-DPW tree in preallocated numpy arrays, for the compiled search of :mod:`pomdpkit.solvers.dpw_kernels`.

History node h: ``h_visits`` N(h), ``h_arrivals`` (how often a simulation arrived at it from its parent action),
``h_depth``, ``h_key`` (the observation key that led to it, see ``pomdpkit.compiled``), ``h_sibling`` (the next
child of the same action node, -1 at the end) and its particles as a linked list: ``h_head`` (first particle or
-1) and ``h_count``. Its A action nodes are h * A ... h * A + A - 1: ``a_visits``, ``a_value``, ``a_first_child``
(-1 when none), ``a_children`` (how many) and ``a_arrivals`` (the sum of its children's arrivals).
Particle p: ``p_state[p]`` (a state vector), ``p_reward[p]`` (the reward of the step that produced it) and
``p_next[p]``. ``used`` counts history nodes and particles in use; the arrays grow when a simulation might not fit.
"""

from __future__ import annotations

import numpy as np

from .tree import SearchTree

_HISTORY = ("h_visits", "h_arrivals", "h_depth", "h_key", "h_sibling", "h_head", "h_count")
_ACTION = ("a_visits", "a_value", "a_first_child", "a_children", "a_arrivals")
_PARTICLE = ("p_state", "p_reward", "p_next")


class VectorTree:
    """A POMCP-DPW tree over ``n_actions`` actions and states of ``state_size`` floats; node 0 is the root."""

    def __init__(self, n_actions: int, state_size: int, histories: int, particles: int,
                 init_n: int = 0, init_q: float = 0.0):
        self.n_actions, self.state_size = n_actions, state_size
        self.init_n, self.init_q = int(init_n), float(init_q)
        self._allocate(histories, particles)
        self.used = np.array([1, 0], np.int64)
        self.h_key[0] = self.h_sibling[0] = self.h_head[0] = -1
        self.a_visits[:n_actions] = self.init_n
        self.a_value[:n_actions] = self.init_q

    def _allocate(self, histories: int, particles: int) -> None:
        for name in _HISTORY:
            setattr(self, name, np.zeros(histories, np.int64))
        actions = histories * self.n_actions
        self.a_visits = np.zeros(actions, np.int64)
        self.a_value = np.zeros(actions)
        self.a_first_child = np.full(actions, -1, np.int64)
        self.a_children = np.zeros(actions, np.int64)
        self.a_arrivals = np.zeros(actions, np.int64)
        self.p_state = np.zeros((particles, self.state_size))
        self.p_reward = np.zeros(particles)
        self.p_next = np.zeros(particles, np.int64)

    @property
    def n_histories(self) -> int:
        return int(self.used[0])

    def grow(self, histories: int, particles: int) -> None:
        """Make room for at least ``histories`` more history nodes and ``particles`` more particles (and at least
        double), keeping every value."""
        old = {name: getattr(self, name) for name in _HISTORY + _ACTION + _PARTICLE}
        self._allocate(max(2 * old["h_visits"].shape[0], int(self.used[0]) + histories),
                       max(2 * old["p_reward"].shape[0], int(self.used[1]) + particles))
        for name, values in old.items():
            getattr(self, name)[: values.shape[0]] = values

    def kernel_arrays(self) -> tuple:
        """The arrays in the order ``dpw_kernels.dpw_search`` takes them."""
        return (self.h_visits, self.h_arrivals, self.h_depth, self.h_key, self.h_sibling, self.h_head, self.h_count,
                self.a_visits, self.a_value, self.a_first_child, self.a_children, self.a_arrivals,
                self.p_state, self.p_reward, self.p_next, self.used)

    def root_actions(self, actions: tuple) -> list[tuple]:
        """(action, visits, mean return) of the root's action nodes."""
        return [(a, int(self.a_visits[i]), float(self.a_value[i])) for i, a in enumerate(actions)]

    def particles(self, h: int) -> list[np.ndarray]:
        """The state vectors held by history node ``h`` (copies), most recent first."""
        out, p = [], int(self.h_head[h])
        while p >= 0:
            out.append(self.p_state[p].copy())
            p = int(self.p_next[p])
        return out

    def to_search_tree(self, actions: tuple, from_vector) -> SearchTree:
        """The tree as a :class:`SearchTree` (for ``TreeView``'s JSON and DOT export); observations are shown by
        their keys, states by ``from_vector``."""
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
                    key = (int(self.h_key[child]), child)  # continuous keys repeat: the node id keeps them apart
                    new_child = tree.add_observation(new_a, key, int(self.h_key[child]), int(self.h_depth[child]))
                    pending.append((child, new_child))
                    child = int(self.h_sibling[child])
        return tree
