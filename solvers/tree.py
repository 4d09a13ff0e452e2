"""The search tree as parallel lists indexed by node id: no Python object per node.

Two kinds of node alternate. A *history* node h (an action-observation history) has, at index h of the history
lists: ``h_visits`` N(h) (simulations that chose an action there), ``h_arrivals`` (simulations that moved into it),
``h_particles`` (the states those simulations carried, kept only when something reads them: widening,
``root_states="particles"``, a tree in ``info``), ``h_depth`` (actions from the root), ``h_observation`` (the
observation that led to it), ``h_actions`` (its action-node ids) and ``h_low`` / ``h_high`` (the least and greatest
return simulated from it, which the normalised criterion reads; the Python loop tracks them only
for a criterion that reads them). POMCPOW's weighted observation nodes
also keep ``h_rewards`` (the reward of the step that produced each particle) and ``h_cumulative`` (the running
sum of the particles' observation weights). An *action* node (h, a) has, at its index
of the action lists: ``a_visits`` N(h, a), ``a_value`` Q(h, a) (mean discounted return), ``a_action`` (the action),
``a_children`` (observation key -> history node id, in creation order; ``a_child_list`` lists the ids) and
``a_outcomes`` (the child id of every transition taken, so that a uniform pick from it chooses a child in
proportion to its arrivals in O(1); filled by progressive widening only). What only POMCPOW or widening fills
(``h_rewards``, ``h_cumulative``, ``a_outcomes``) is a dictionary of lists by node id, so that the other searches
allocate nothing for it.

Lists grow by appending; node 0 is the root. :meth:`SearchTree.subtree` copies the part under one history node
into a fresh tree (tree reuse), so a tree handed out in ``info["tree"]`` is never changed afterwards.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

import numpy as np


def observation_key(observation: Any) -> Any:
    """A dictionary key for ``observation``: itself when hashable, its bytes for a numpy array."""
    if isinstance(observation, np.ndarray):
        return ("ndarray", observation.shape, observation.dtype.str, observation.tobytes())
    try:
        hash(observation)
    except TypeError:
        raise TypeError(
            f"observation {observation!r} is not hashable: the tree keys its branches by observation; return "
            "tuples, numbers or numpy arrays"
        ) from None
    return observation


class SearchTree:
    """An action-observation tree; see the module docstring for the layout."""

    def __init__(self) -> None:
        self.h_visits: list[int] = []
        self.h_arrivals: list[int] = []
        self.h_particles: list[list] = []
        self.h_depth: list[int] = []
        self.h_observation: list[Any] = []
        self.h_actions: list[list[int]] = []
        self.h_low: list[float] = []
        self.h_high: list[float] = []
        self.h_rewards: defaultdict[int, list[float]] = defaultdict(list)
        self.h_cumulative: defaultdict[int, list[float]] = defaultdict(list)
        self.a_visits: list[int] = []
        self.a_value: list[float] = []
        self.a_action: list[Any] = []
        self.a_children: list[dict] = []
        self.a_outcomes: defaultdict[int, list[int]] = defaultdict(list)
        self.add_history(None, 0)

    @property
    def n_histories(self) -> int:
        """The number of history nodes, the root included."""
        return len(self.h_visits)

    @property
    def a_child_list(self) -> list[list[int]]:
        """The child ids of every action node, in creation order (built on each call from ``a_children``)."""
        return [list(children.values()) for children in self.a_children]

    def add_history(self, observation: Any, depth: int) -> int:
        """A new history node (no actions yet, no visits); returns its id."""
        # search.py's loop makes its nodes inline, as this and add_actions do: a list added here goes there too
        # (tests/test_solvers_pomcp.py checks that every list stays as long as the tree)
        self.h_visits.append(0)
        self.h_arrivals.append(0)
        self.h_particles.append([])
        self.h_depth.append(depth)
        self.h_observation.append(observation)
        self.h_actions.append([])
        self.h_low.append(math.inf)
        self.h_high.append(-math.inf)
        return len(self.h_visits) - 1

    def add_action(self, history: int, action: Any, visits: int, value: float) -> int:
        """A new action node under ``history`` starting at ``visits`` and ``value``; returns its id."""
        self.a_visits.append(visits)
        self.a_value.append(value)
        self.a_action.append(action)
        self.a_children.append({})
        self.h_actions[history].append(len(self.a_visits) - 1)
        return len(self.a_visits) - 1

    def add_actions(self, history: int, actions: tuple, visits: int, value: float) -> None:
        """New action nodes under ``history``, one per action of ``actions``, each as :meth:`add_action` makes it."""
        first, k = len(self.a_visits), len(actions)
        self.a_visits.extend([visits] * k)
        self.a_value.extend([value] * k)
        self.a_action.extend(actions)
        self.a_children.extend([{} for _ in range(k)])
        self.h_actions[history].extend(range(first, first + k))

    def add_observation(self, action_node: int, key: Any, observation: Any, depth: int) -> int:
        """A new history node at ``depth``, reached from ``action_node`` by ``observation`` (dictionary key ``key``)."""
        child = self.add_history(observation, depth)
        self.a_children[action_node][key] = child
        return child

    def child(self, history: int, action: Any, observation: Any) -> int | None:
        """The history node under ``history`` reached by ``action`` then ``observation``, if the tree has it."""
        key = observation_key(observation)
        for node in self.h_actions[history]:
            if same_action(self.a_action[node], action):
                return self.a_children[node].get(key)
        return None

    def subtree(self, history: int) -> SearchTree:
        """A new tree holding a copy of everything under ``history`` (which becomes node 0), statistics unchanged."""
        new = SearchTree()
        base_depth = self.h_depth[history]
        pending = [(history, 0)]
        while pending:
            old_h, new_h = pending.pop()
            new.h_visits[new_h] = self.h_visits[old_h]
            new.h_arrivals[new_h] = self.h_arrivals[old_h]
            new.h_particles[new_h] = list(self.h_particles[old_h])
            if old_h in self.h_rewards:  # (reading a missing key would add it to this tree)
                new.h_rewards[new_h] = list(self.h_rewards[old_h])
                new.h_cumulative[new_h] = list(self.h_cumulative[old_h])
            new.h_observation[new_h] = self.h_observation[old_h]
            new.h_low[new_h], new.h_high[new_h] = self.h_low[old_h], self.h_high[old_h]
            for old_a in self.h_actions[old_h]:
                new_a = new.add_action(new_h, self.a_action[old_a], self.a_visits[old_a], self.a_value[old_a])
                new_ids = {}
                for key, old_child in self.a_children[old_a].items():
                    new_ids[old_child] = new.add_observation(new_a, key, None, self.h_depth[old_child] - base_depth)
                    pending.append((old_child, new_ids[old_child]))
                if old_a in self.a_outcomes:
                    new.a_outcomes[new_a] = [new_ids[old] for old in self.a_outcomes[old_a]]
        return new


def same_action(a: Any, b: Any) -> bool:
    """Action equality that also works for numpy arrays."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    return a == b
