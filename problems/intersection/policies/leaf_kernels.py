"""The compiled search's leaf estimators of the T-junction (``pomdpkit.compiled.CompiledLeaf``): the TTC and yielding
rollouts of ``kernels.py``, their noise drawn from the search's stream, each stepping between two buffers of a
scratch held in its ``data``. :func:`leaf_kernel` picks each one's kernel for a model vector. numba's disk cache
keys each kernel on its own file only: these inline ``kernels.py`` (the package drops stale caches at import,
``pomdpkit.numba_cache``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..planning.kernels import reacts
from ..planning.state import CAR_FIELDS, HEADER
from .kernels import (
    _buffers,
    _ttc_drawn_ignoring_loop,
    _ttc_drawn_loop,
    _yielding_drawn_ignoring_loop,
    _yielding_drawn_loop,
)

LEAF_SCRATCH_CARS = 64
"""Cars that a leaf's scratch (:func:`leaf_scratch`) holds; a longer state gets buffers of its own."""


def leaf_scratch() -> np.ndarray:
    """The two state buffers a leaf estimator steps between, (2, state length for LEAF_SCRATCH_CARS cars),
    carried in its ``data`` rather than allocated at each of a decision's ~2000 leaf calls. The leaf kernels run
    one at a time (they hold the GIL), so one scratch serves every search of its estimator."""
    return np.zeros((2, HEADER + CAR_FIELDS * LEAF_SCRATCH_CARS))


@njit(cache=True, inline="always")
def _leaf_buffers(state, scratch):
    """Two state buffers as long as ``state``: the front of ``scratch``'s rows, or new ones if it is too short."""
    size = state.shape[0]
    if size > scratch.shape[1]:
        return _buffers(state)
    return scratch[0, :size], scratch[1, :size]


@njit(cache=True)
def ttc_leaf(state, depth, stream, data):
    """``CompiledLeaf.estimate`` of the TTC rollout; ``data`` = (model vector, policy vector, :func:`leaf_scratch`).
    Its noise is drawn from the search's ``stream`` as the steps read it (``planning.kernels.transition_drawn``):
    the numbers of ``draw_noise``, and none after the rollout ends."""
    here, there = _leaf_buffers(state, data[2])
    return _ttc_drawn_loop(state, depth, stream, data[0], data[1], here, there)


@njit(cache=True)
def ttc_leaf_ignoring(state, depth, stream, data):
    """:func:`ttc_leaf` for a model whose drivers ignore the ego (its reaction block off): the same numbers,
    compiled without the reaction (:func:`leaf_kernel` picks it)."""
    here, there = _leaf_buffers(state, data[2])
    return _ttc_drawn_ignoring_loop(state, depth, stream, data[0], data[1], here, there)


@njit(cache=True)
def yielding_leaf(state, depth, stream, data):
    """``CompiledLeaf.estimate`` of the yielding rollout for min(depth, rollout steps) steps plus its tail;
    ``data`` = (model vector, yielding vector, [rollout steps], :func:`leaf_scratch`)."""
    steps = min(depth, int(data[2][0]))
    here, there = _leaf_buffers(state, data[3])
    return _yielding_drawn_loop(state, steps, stream, data[0], data[1], here, there)


@njit(cache=True)
def yielding_leaf_ignoring(state, depth, stream, data):
    """:func:`yielding_leaf` for a model whose drivers ignore the ego, compiled without the reaction."""
    steps = min(depth, int(data[2][0]))
    here, there = _leaf_buffers(state, data[3])
    return _yielding_drawn_ignoring_loop(state, steps, stream, data[0], data[1], here, there)


def leaf_kernel(kind: str, model: np.ndarray):
    """The leaf kernel of rollout ``kind`` ("ttc" or "yielding") for the model vector ``model``: the one compiled
    without the drivers' reaction when the model's reaction block is off (the same values, ~1.2x faster)."""
    ignoring = not reacts(model)
    if kind == "ttc":
        return ttc_leaf_ignoring if ignoring else ttc_leaf
    if kind == "yielding":
        return yielding_leaf_ignoring if ignoring else yielding_leaf
    raise ValueError(f"leaf kind must be 'ttc' or 'yielding', got {kind!r}")
