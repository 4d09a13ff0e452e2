"""The policy that drives the compiled engine: ``backend="numba"`` of every tree search.

Root states: ``model.sample_states(belief, count, rng)`` draws one per simulation up front, per chunk (all of a
query budget up to ``_CHUNK``, or ``_BATCH`` at a time under a time budget, which may end the search long before a
huge query budget). Tree reuse: after a real step whose observation has a key (``model.observation_key``; the
tables' observation index for a finite problem), ``observe`` keeps the subtree under it (copied into arrays sized
to it, so memory stays bounded), and the next search from that belief continues it.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from pomdpkit import POMDP
from pomdpkit.compiled import CompiledModel
from pomdpkit.compiled_random import seeded_stream, stream_from

from ..backend import CompiledParts, model_leaf
from ..export import TreeView
from ..params import SearchParams
from ..planner import OnlinePlanner
from ..tree import same_action
from . import engine
from .tree import VectorTree

_BATCH = 256  # simulations per kernel call when a time budget must be checked between calls
_CHUNK = 50_000  # at most this many root states in memory
_ROOM = 50_000  # the most history nodes a new tree has room for before it grows
_LEAF_KINDS = {"random": engine.LEAF_RANDOM, "constant": engine.LEAF_CONSTANT, "estimate": engine.LEAF_ESTIMATE}


class CompiledPlanner(OnlinePlanner):
    """A tree search (rollout-only, POMCP or POMCP-DPW, by the solver's shape) in one compiled call per decision;
    the interface and ``info`` of the Python backend, with ``info["backend"] == "numba"``."""

    backend = "numba"

    def __init__(self, solver: SearchParams, problem: POMDP, parts: CompiledParts):
        super().__init__(solver, problem, checked=True)
        self.parts, self.model = parts, parts.model
        self.shape = shape = solver.shape()
        self._select, self._select_params = shape.criterion.kernel()
        kind, leaf = model_leaf(parts.kind, parts.leaf, self.model, problem.discount)
        self._estimate, self._leaf_data = (leaf.estimate, leaf.data) if leaf is not None else (engine.no_estimate, ())
        self._config = engine.config(
            solver.depth, float(problem.discount), len(self.model.actions), k_o=float(shape.k_observation),
            alpha_o=float(shape.alpha_observation), init_n=shape.init_n, init_q=float(shape.init_q),
            leaf_kind=_LEAF_KINDS[kind], leaf_value=parts.value, expand=shape.expand, weighted=shape.weighted,
            spread=getattr(shape.criterion, "reads_spread", True),
            particles=shape.root_states == "particles" or shape.tree_in_info)
        if shape.weighted:
            self._observe, self._log_likelihood = self.model.observe, self.model.observation_log_likelihood
        else:
            self._observe, self._log_likelihood = engine.no_observe, engine.no_log_likelihood
        self._observation_size = 1
        model = self.model
        rollout_step = model.rollout_step if model.rollout_step is not None else model.step
        self._kernel = engine.bind(model.step, rollout_step, model.is_terminal, self._observe, self._log_likelihood,
                                   self._select, self._estimate)
        self._tree: VectorTree | None = None
        self._spare: VectorTree | None = None  # a finished search's tree, whose arrays the next fresh tree reuses
        # a simulation keeps one particle per tree step: the room a new or kept tree gets for each, from the last
        # search (so that a kept tree rarely grows), at most the depth
        self._particles_per_simulation = min(solver.depth, 8)

    @property
    def tree(self) -> TreeView | None:
        """The current tree as a :class:`TreeView` (states converted by the model's ``from_vector``), or None."""
        if self._tree is None:
            return None
        return TreeView(self._tree.to_search_tree(self.model.actions, self.model.from_vector,
                                                  self.parts.observation_of_key))

    def reset(self) -> None:
        super().reset()
        self._spare, self._tree = self._tree or self._spare, None

    def observe(self, action: Any, observation: Any, belief: Any) -> None:
        """Keep the subtree under (``action``, ``observation``) when the observation has a key; with
        ``root_states="particles"`` top up its particles from ``belief``."""
        tree, self._tree, self._kept_for = self._tree, None, None
        spare, self._spare = self._spare, tree or self._spare  # what is kept below is a copy (into the spare)
        key_of = self.model.observation_key
        if tree is None or not self.shape.reuse_tree or key_of is None or not self.shape.expand:
            return
        key = key_of(observation)
        index = next((i for i, a in enumerate(self.model.actions) if same_action(a, action)), None)
        if key is None or key < 0 or index is None:
            return
        child = tree.child(index, key)
        if child < 0:
            return
        missing = self.shape.min_particles - int(tree.h_count[child])
        top_up = self.shape.root_states == "particles" and missing > 0
        room = min(self.solver.tree_queries, _ROOM)  # for the next search, which continues the kept subtree
        kept = tree.subtree(child, histories=room, particles=room * self._particles_per_simulation
                            + (missing if top_up else 0), into=spare)
        if top_up:
            kept.add_particles(0, self._draw_roots(belief, missing))
        self._tree, self._kept_for = kept, belief

    def _search(self, belief: Any, queries: int, deadline: float | None):
        s, model = self.solver, self.model
        reused = self.reuses_tree(belief)
        tree = self._tree if reused else None
        if not reused:
            self._spare = self._tree or self._spare
        self._tree, self._kept_for = None, None
        kept_particles = tree.particles(0) if reused and self.shape.root_states == "particles" else None
        chunk = min(queries if deadline is None else _BATCH, _CHUNK)
        stream = stream_from(self.rng)  # one draw of the Generator: every kernel's numbers in this search
        done, max_depth = 0, 0
        while done < queries:
            count = min(chunk, queries - done)
            if kept_particles is not None and len(kept_particles):
                roots = kept_particles[self.rng.integers(len(kept_particles), size=count)]
            else:
                roots = self._draw_roots(belief, count)
            if tree is None:
                if self.shape.weighted:  # the size of an observation vector, from one probe
                    probe = model.observe(roots[0], 0, seeded_stream(0), model.data)
                    self._observation_size = int(np.asarray(probe).shape[0])
                tree = self._fresh_tree(roots.shape[1], min(queries, _ROOM))
            used = 0
            while used < count:
                wanted = count - used
                ran, reached = self._kernel(model.data, self._select_params, self._leaf_data, stream, roots, used,
                                            wanted, tree.kernel_arrays(), self._config)
                used, done, max_depth = used + int(ran), done + int(ran), max(max_depth, int(reached))
                if ran < wanted:  # the arrays are full: make room for this chunk's remaining simulations
                    tree.grow(histories=wanted - ran + 1, particles=wanted - ran + s.depth + 2)
            if deadline is not None and time.perf_counter() > deadline:
                break
        self._tree = tree
        if tree.h_visits[0] > 0:
            per_simulation = math.ceil(1.25 * int(tree.used[1]) / int(tree.h_visits[0]))
            self._particles_per_simulation = max(1, min(per_simulation, s.depth))
        extra = {"reused_tree": reused, "tree_size": tree.n_histories}
        if self.shape.tree_in_info:
            extra["tree"] = self.tree
        return tree.root_actions(model.actions), done, max_depth, extra

    def _fresh_tree(self, state_size: int, room: int) -> VectorTree:
        """An empty tree with room for ``room`` simulations: the spare one cleared when it fits (touching a new
        tree's megabytes of fresh pages is a large share of a short search), else a new one."""
        shape = dict(n_actions=len(self.model.actions), state_size=state_size, histories=room + 1,
                     particles=(room + 1) * self._particles_per_simulation + self.solver.depth,
                     init_n=self.shape.init_n, init_q=self.shape.init_q, observation_size=self._observation_size)
        spare, self._spare = self._spare, None
        if spare is not None and spare.fits(**shape):
            spare.clear()
            return spare
        return VectorTree(**shape)

    def _draw_roots(self, belief: Any, count: int) -> np.ndarray:
        return draw_roots(self.model, belief, count, self.rng)


def draw_roots(model: CompiledModel, belief: Any, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` states drawn from ``belief`` by ``model.sample_states``, as a contiguous (count, L) float array."""
    roots = np.ascontiguousarray(model.sample_states(belief, count, rng), dtype=float)
    if roots.ndim != 2 or roots.shape[0] != count:
        raise ValueError(f"compiled_model().sample_states must return ({count}, L) state vectors, "
                         f"got shape {roots.shape}")
    return roots

