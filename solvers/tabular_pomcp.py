"""POMCP compiled with numba for finite problems: the ``backend="numba"`` of :class:`POMCPSolver`.

The problem is compiled into a :class:`~pomdpkit.solvers.tabular.TabularModel` and searched by
:func:`~pomdpkit.solvers.kernels.pomcp_search`; beliefs, actions, observations and the exported tree use the
problem's own values. Applies when numba is installed, the problem is tabular and the rollout is random (None) or
a constant leaf value (a Python rollout policy or estimator cannot run inside the kernel).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from pomdpkit import POMDP, Categorical, Deterministic, Particles

from .array_tree import ArrayTree
from .estimators import describe_rollout
from .export import TreeView
from .params import TreeSearchParams
from .planner import OnlinePlanner, state_sampler
from .tabular import NotTabularError, TabularModel, compile_tabular

_BATCH = 256  # simulations per kernel call when a time budget must be checked between calls
_ROOT_SAMPLES = 4096  # states drawn from a belief of unknown type to form the root distribution
_INITIAL_NODES = 100_000


def compiled_backend_problem(solver: TreeSearchParams, problem: POMDP) -> TabularModel | str:
    """The tabular model for the numba backend, or the reason (a sentence) why it does not apply."""
    if describe_rollout(solver.rollout) not in ("random", "constant"):
        return "the rollout is a Python policy or estimator, which the compiled kernel cannot call"
    try:
        model = compile_tabular(problem)
    except NotTabularError as reason:
        return str(reason)
    try:
        import numba  # noqa: F401
    except ImportError:
        return "numba is not installed (pip install 'pomdpkit[fast]')"
    return model


class TabularPOMCPPlanner(OnlinePlanner):
    """POMCP on a compiled tabular model; the same interface and ``info`` as
    :class:`~pomdpkit.solvers.pomcp.POMCPPlanner`, with ``info["backend"] == "numba"``. With a finite
    ``max_time`` the clock is checked every 256 simulations (a fraction of a millisecond)."""

    backend = "numba"

    def __init__(self, solver: TreeSearchParams, problem: POMDP, model: TabularModel):
        super().__init__(solver, problem)
        self.model = model
        self._tree: ArrayTree | None = None
        self._kept = False
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile (or load from numba's cache) the kernels now, so that no decision pays for it."""
        rng, self.rng = self.rng, np.random.default_rng(0)
        tree = ArrayTree(len(self.model.actions), len(self.model.observations), histories=4, particles=64)
        self._run(tree, np.zeros(1, np.int64), np.array([np.inf]), 1)
        tree.subtree(0).particles(0)
        self.rng = rng

    @property
    def tree(self) -> TreeView | None:
        """The current tree converted to a :class:`SearchTree` view over the problem's values, or None."""
        return None if self._tree is None else TreeView(self._tree.to_search_tree(self.model))

    def reset(self) -> None:
        self._tree, self._kept = None, False

    def observe(self, action: Any, observation: Any, belief: Any) -> None:
        """Keep the subtree under (``action``, ``observation``); with ``root_states="particles"`` top up its
        particles from ``belief``."""
        tree, self._tree, self._kept = self._tree, None, False
        o = self.model.observation_index.get(observation) if _hashable(observation) else None
        if tree is None or not self.solver.reuse_tree or o is None:
            return
        child = tree.child(self.model.index_of_action(action), o)
        if child < 0:
            return
        kept = tree.subtree(child)
        missing = self.solver.min_particles - int(kept.h_count[0])
        if missing > 0 and self.solver.root_states == "particles":
            draw = state_sampler(belief, self.rng)
            kept.add_particles(0, [self.model.index_of_state(draw()) for _ in range(missing)])
        self._tree, self._kept = kept, True

    def _root_distribution(self, belief: Any) -> tuple[np.ndarray, np.ndarray]:
        """(state indices, cumulative probabilities) of the belief."""
        index = self.model.index_of_state
        if isinstance(belief, Deterministic):
            states, weights = [belief.value], [1.0]
        elif isinstance(belief, Categorical):
            states, weights = belief.values, belief.probabilities
        elif isinstance(belief, Particles):
            states, weights = belief.states, belief.weights
        else:
            draw = state_sampler(belief, self.rng)
            states = [draw() for _ in range(_ROOT_SAMPLES)]
            weights = np.full(len(states), 1.0 / len(states))
        cumulative = np.cumsum(weights)
        cumulative[-1] = np.inf
        return np.array([index(s) for s in states], np.int64), cumulative

    def _search(self, belief: Any, queries: int, deadline: float | None):
        reused = self._kept
        model = self.model
        if reused:
            tree = self._tree
        else:  # sized for the query budget (capped: a time budget may end the search long before); grows on demand
            nodes = min(queries, _INITIAL_NODES) + 1
            tree = ArrayTree(len(model.actions), len(model.observations), histories=nodes,
                             particles=nodes * min(self.solver.depth, 8) + self.solver.depth)
        if reused and self.solver.root_states == "particles":
            states = tree.particles(0)
            cumulative = np.arange(1, len(states) + 1) / len(states)
            cumulative[-1] = np.inf
        else:
            states, cumulative = self._root_distribution(belief)
        self._tree, self._kept = tree, False
        done, max_depth = 0, 0
        while done < queries:
            batch = queries - done if deadline is None else min(_BATCH, queries - done)
            ran, depth_reached = self._run(tree, states, cumulative, batch)
            done += ran
            max_depth = max(max_depth, depth_reached)
            if ran < batch:  # the arrays are full: make room for the next simulations (at least doubling)
                room = min(queries - done, _INITIAL_NODES) + 1
                tree.grow(histories=room, actions=room * len(model.actions), particles=room * self.solver.depth)
            if deadline is not None and time.perf_counter() > deadline:
                break
        first = int(tree.h_first[0])
        root_actions = [] if first < 0 else [
            (a, int(tree.a_visits[first + i]), float(tree.a_value[first + i])) for i, a in enumerate(model.actions)
        ]
        extra = {"reused_tree": reused, "tree_size": int(tree.used[0])}
        if self.solver.tree_in_info:
            extra["tree"] = TreeView(tree.to_search_tree(model))
        return root_actions, done, max_depth, extra

    def _run(self, tree: ArrayTree, states: np.ndarray, cumulative: np.ndarray, queries: int) -> tuple[int, int]:
        from .kernels import pomcp_search  # numba is imported only when this backend runs

        m, s = self.model, self.solver
        random_leaf = s.rollout is None
        ran, max_depth = pomcp_search(
            self.rng, queries, states, cumulative, m.t_start, m.t_next, m.t_cumulative, m.t_reward, m.o_start,
            m.o_value, m.o_cumulative, m.terminal, len(m.actions), *tree.kernel_arrays(), s.depth,
            float(s.exploration_constant), m.discount, s.init_n, float(s.init_q), random_leaf,
            0.0 if random_leaf else float(s.rollout),
        )
        return int(ran), int(max_depth)


def _hashable(value: Any) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True

