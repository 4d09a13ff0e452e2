"""The POMCP tree in preallocated numpy arrays, for the compiled kernels of :mod:`pomdpkit.solvers.kernels`.

History node h: ``h_visits`` N(h), ``h_arrivals``, ``h_depth``, ``h_observation`` (index of the observation that
led to it, -1 at the root), ``h_first`` (id of its first action node; its A action nodes are consecutive; -1 while
unexpanded), and its particles as a linked list: ``h_head`` (first particle or -1), ``h_count``, with
``p_state[p]`` the state index and ``p_next[p]`` the next particle. Action node j: ``a_visits``, ``a_value`` and
``a_children[j, o]`` (history node reached by observation o, or -1). ``used`` counts history nodes, action nodes
and particles in use; arrays double in size when a simulation might not fit.
"""

from __future__ import annotations

import numpy as np

from .tabular import TabularModel
from .tree import SearchTree

_HISTORY = ("h_visits", "h_arrivals", "h_depth", "h_first", "h_observation", "h_head", "h_count")
_ACTION = ("a_visits", "a_value", "a_children")
_PARTICLE = ("p_state", "p_next")


class ArrayTree:
    """A POMCP tree over ``n_actions`` actions and ``n_observations`` observations; node 0 is the root."""

    def __init__(self, n_actions: int, n_observations: int, histories: int = 1024, particles: int = 4096):
        self.n_actions = n_actions
        self.n_observations = n_observations
        self._allocate(histories, histories * n_actions, particles)
        self.used = np.array([1, 0, 0], np.int64)
        self.h_first[0] = self.h_observation[0] = self.h_head[0] = -1

    def _allocate(self, histories: int, actions: int, particles: int) -> None:
        for name in _HISTORY:
            setattr(self, name, np.zeros(histories, np.int64))
        self.a_visits = np.zeros(actions, np.int64)
        self.a_value = np.zeros(actions)
        self.a_children = np.full((actions, self.n_observations), -1, np.int64)
        self.p_state = np.zeros(particles, np.int64)
        self.p_next = np.zeros(particles, np.int64)

    def grow(self, histories: int = 0, actions: int = 0, particles: int = 0) -> None:
        """Make room for at least this many more nodes and particles (capacities at least double)."""
        for names, extra, used in ((_HISTORY, histories, self.used[0]), (_ACTION, actions, self.used[1]),
                                   (_PARTICLE, particles, self.used[2])):
            old_capacity = len(getattr(self, names[0]))
            if used + extra <= old_capacity:
                continue
            capacity = max(2 * old_capacity, used + extra)
            for name in names:
                old = getattr(self, name)
                new = np.full((capacity, *old.shape[1:]), -1 if name == "a_children" else 0, old.dtype)
                new[:old_capacity] = old
                setattr(self, name, new)

    def kernel_arrays(self) -> tuple:
        """The arrays in the order :func:`~pomdpkit.solvers.kernels.pomcp_search` takes them."""
        return (self.h_visits, self.h_arrivals, self.h_depth, self.h_first, self.h_observation, self.h_head,
                self.h_count, self.p_state, self.p_next, self.a_visits, self.a_value, self.a_children, self.used)

    def child(self, action: int, observation: int) -> int:
        """History node under the root reached by ``action`` then ``observation`` (-1 if absent)."""
        first = self.h_first[0]
        return -1 if first < 0 else int(self.a_children[first + action, observation])

    def subtree(self, history: int) -> ArrayTree:
        """A new tree holding a copy of everything under ``history`` (which becomes node 0)."""
        from .kernels import copy_subtree

        new = ArrayTree.__new__(ArrayTree)
        new.n_actions, new.n_observations = self.n_actions, self.n_observations
        new._allocate(len(self.h_visits), len(self.a_visits), len(self.p_state))
        new.used = np.zeros(3, np.int64)
        copy_subtree(history, self.n_actions, self.h_visits, self.h_arrivals, self.h_depth, self.h_first,
                     self.h_observation, self.h_head, self.p_state, self.p_next, self.a_visits, self.a_value,
                     self.a_children, new.h_visits, new.h_arrivals, new.h_depth, new.h_first, new.h_observation,
                     new.h_head, new.h_count, new.p_state, new.p_next, new.a_visits, new.a_value, new.a_children,
                     new.used)
        return new

    def particles(self, history: int) -> np.ndarray:
        """State indices held by ``history``, oldest first."""
        from .kernels import node_particles

        return node_particles(history, self.h_head, self.h_count, self.p_state, self.p_next)

    def add_particles(self, history: int, states: list[int]) -> None:
        self.grow(particles=len(states))
        for s in states:
            p = int(self.used[2])
            self.p_state[p], self.p_next[p] = s, self.h_head[history]
            self.h_head[history] = p
            self.h_count[history] += 1
            self.used[2] += 1

    def to_search_tree(self, model: TabularModel) -> SearchTree:
        """The same tree as a :class:`SearchTree` over the problem's own actions, observations and states."""
        tree = SearchTree()
        pending = [(0, 0)]
        while pending:
            old, new = pending.pop()
            tree.h_visits[new] = int(self.h_visits[old])
            tree.h_arrivals[new] = int(self.h_arrivals[old])
            tree.h_particles[new] = [model.states[s] for s in self.particles(old).tolist()]
            first = int(self.h_first[old])
            if first < 0:
                continue
            for i, action in enumerate(model.actions):
                j = first + i
                a = tree.add_action(new, action, int(self.a_visits[j]), float(self.a_value[j]))
                for o in np.flatnonzero(self.a_children[j] >= 0):
                    observation = model.observations[o]
                    child = tree.add_observation(a, observation, observation, tree.h_depth[new] + 1)
                    pending.append((int(self.a_children[j, o]), child))
        return tree
