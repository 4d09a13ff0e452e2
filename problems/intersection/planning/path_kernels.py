"""The ego path in the model vector (``kernels.py``): its vertex table, and a grid that finds the segment holding
an arc length without a search.

- the *path table*: (k, 6) rows [s, x, y, heading of the segment starting there, its sin, its cos] (sin and cos by
  ``math``, as numba computes them: a lookup saves ~45 ns per step of a rollout);
- the *segment grid*: ``1 + N_GRID`` floats, the cells per metre and, per cell of equal length from the path's
  start, the last vertex at or before the cell's start. A rollout asks for the segment of a new arc length at
  every step; a binary search over the table mispredicts about one branch in two of its ~5 levels, while the grid
  answers with one load and a step or two along the table, and always the same segment as the search would.

numba's disk cache keys each kernel on its own file only: after editing this file, delete the ``__pycache__/*.nbi``
and ``*.nbc`` of ``planning/`` and ``policies/`` (their kernels inline these).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

N_GRID = 256  # cells: shorter than the turn's shortest segment (~0.25 m), so a lookup walks at most a step or two
GRID_SIZE = 1 + N_GRID


def pack_path(path) -> tuple[np.ndarray, np.ndarray]:
    """(segment grid (GRID_SIZE,), path table flattened (6 k,)) of a ``geometry.Path``."""
    headings = np.append(path.headings, path.headings[-1])
    table = np.column_stack([path.s, path.points, headings, [math.sin(h) for h in headings],
                             [math.cos(h) for h in headings]])
    s = np.asarray(path.s, dtype=float)
    rate = N_GRID / (s[-1] - s[0])
    starts = s[0] + np.arange(N_GRID) / rate
    last = np.clip(np.searchsorted(s, starts, side="right") - 1, 0, len(s) - 2)
    return np.concatenate([[rate], last.astype(float)]), table.reshape(-1)


@njit(cache=True, inline="always")
def path_segment(model, grid, path, s):
    """(row, fraction): the offset in ``model`` of the path vertex starting the segment holding arc length ``s``
    (the last vertex at or before s), and how far along it s lies (0 before the path, 1 beyond); ``grid`` and
    ``path`` the offsets of the segment grid and the path table. Read in place (a reshaped view costs ~70 ns)."""
    k = (model.shape[0] - path) // 6
    if s <= model[path]:
        return path, 0.0
    last = path + 6 * (k - 1)
    if s >= model[last]:
        return last - 6, 1.0  # the end of the last segment
    cell = min(int((s - model[path]) * model[grid]), N_GRID - 1)
    lo = int(model[grid + 1 + cell])
    # the walks make the answer the search's whatever the cell's rounding: s(lo) <= s < s(lo + 1)
    while lo > 0 and model[path + 6 * lo] > s:
        lo -= 1
    while model[path + 6 * (lo + 1)] <= s:
        lo += 1
    a = path + 6 * lo
    return a, (s - model[a]) / (model[a + 6] - model[a])


@njit(cache=True, inline="always")
def path_point(model, a, f):
    """(x, y) a fraction ``f`` along the segment starting at row offset ``a``; at f = 1 (beyond the end, or a
    hair before a vertex by rounding) the vertex itself, as the geometry returns it."""
    if f == 1.0:
        return model[a + 7], model[a + 8]
    return model[a + 1] + f * (model[a + 7] - model[a + 1]), model[a + 2] + f * (model[a + 8] - model[a + 2])
