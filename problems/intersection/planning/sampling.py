"""Compiled (numba) kernels drawing the T-junction's planner states from its belief (``belief.TJunctionBelief``):
per car a behaviour mode from its track's mode probabilities, then the physical state from that mode's Gaussian.
Split from ``kernels.py``, which re-exports these names (the belief finds them there).

The state layout is ``state.py``'s. ``sample_state`` reads its normals from an array (the numpy Generator's, the
reference path); ``sample_states`` draws thousands per decision from a ``pomdpkit.compiled_random`` stream.
numba's disk cache keys each kernel on this file only: after editing ``pomdpkit/compiled_random.py`` (inlined
here), delete this package's ``__pycache__/*.nbi`` and ``*.nbc``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pomdpkit.compiled_random import load_words, new_stream, standard_normal_of, uniform_of

from .state import CAR_FIELDS, HEADER, MODE, NOISE_MODE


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
    """``count`` state vectors (count, HEADER + CAR_FIELDS * n) distributed as :func:`sample_state`'s, drawn from
    one stream seeded by ``rng``: per car a uniform against the cumulative mode probabilities (not Phi of a normal:
    the same probabilities, without an erfc), then six normals straight into the sum. The stream's words stay in
    registers (``compiled_random``'s ``*_of`` draws): the same numbers as drawing from the array."""
    n, M = cumulative.shape
    out = np.empty((count, HEADER + CAR_FIELDS * n))
    w = np.empty(6)
    s0, s1, s2, s3 = load_words(new_stream(rng))
    for k in range(count):
        for j in range(HEADER):
            out[k, j] = header[j]
        for i in range(n):
            u, s0, s1, s2, s3 = uniform_of(s0, s1, s2, s3)
            mode = M - 1
            for m in range(M - 1):
                if u < cumulative[i, m]:
                    mode = m
                    break
            for c in range(6):
                w[c], s0, s1, s2, s3 = standard_normal_of(s0, s1, s2, s3)
            base = HEADER + CAR_FIELDS * i
            for r in range(6):
                total = means[i, mode, r]
                for c in range(6):
                    total += factors[i, mode, r, c] * w[c]
                out[k, base + r] = total
            out[k, base + MODE] = mode
    return out
