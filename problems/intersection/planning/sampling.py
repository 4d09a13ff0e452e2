"""Compiled (numba) sampling of the T-junction's belief: planner state vectors from the IMM tracks' Gaussians.

Split from ``kernels.py`` (which re-exports these names) to keep that file short; the belief (``belief.py``) calls
them through it. Noise as in ``kernels.py``: standard normals drawn by the caller's Generator, or from one
``pomdpkit.compiled_random`` stream seeded by it (:func:`sample_states`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pomdpkit.compiled_random import new_stream, standard_normal

from .state import CAR_FIELDS, HEADER, MODE, NOISE_MODE, TRANSITION_NOISE


@njit(cache=True)
def sample_state(header, means, factors, cumulative, noise):
    """A state vector: ``header`` (HEADER,), then per track a mode drawn by comparing Phi(noise[i, 6]) with the
    cumulative mode probabilities (n, M) and the physical state means[i, mode] + factors[i, mode] @ noise[i, :6]
    (shapes (n, M, 6) and (n, M, 6, 6))."""
    out = np.empty(HEADER + CAR_FIELDS * cumulative.shape[0])
    sample_state_into(header, means, factors, cumulative, noise, out)
    return out


@njit(cache=True, inline="always")
def sample_state_into(header, means, factors, cumulative, noise, out):
    """:func:`sample_state` written into ``out`` (no allocation: a belief draws thousands per decision)."""
    n, M = cumulative.shape
    out[:HEADER] = header
    for i in range(n):
        u = 0.5 * math.erfc(-noise[i, NOISE_MODE] / math.sqrt(2.0))
        mode = M - 1
        for m in range(M - 1):
            if u < cumulative[i, m]:
                mode = m
                break
        base = HEADER + CAR_FIELDS * i
        for r in range(6):
            total = means[i, mode, r]
            for c in range(6):
                total += factors[i, mode, r, c] * noise[i, c]
            out[base + r] = total
        out[base + MODE] = mode


@njit(cache=True)
def sample_states(header, means, factors, cumulative, count, rng):
    """``count`` state vectors (count, HEADER + CAR_FIELDS * n) drawn by :func:`sample_state`, their normals from
    one stream seeded by ``rng``."""
    n = cumulative.shape[0]
    out = np.empty((count, HEADER + CAR_FIELDS * n))
    noise = np.empty((n, TRANSITION_NOISE))
    stream = new_stream(rng)
    for k in range(count):
        for i in range(n):
            for c in range(TRANSITION_NOISE):
                noise[i, c] = standard_normal(stream)
        sample_state_into(header, means, factors, cumulative, noise, out[k])
    return out
