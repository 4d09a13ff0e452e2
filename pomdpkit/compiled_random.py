"""Fast random numbers inside compiled (numba) kernels, every one derived from the caller's numpy Generator.

numba runs a ``numpy.random.Generator``'s methods by calling its bit generator through a function pointer: about
8 ns per uniform and 14.5 ns per standard normal on this project's machine, and a call from Python types a
Generator argument in ~7 us (a stream: 0.5 us). The compiled search therefore takes ONE integer (63 bits) from
the caller's Generator per search and expands it into a *stream*: the 4-word state (uint64 array, shape (4,)) of a
xoshiro256++ generator (Blackman and Vigna, 2018; seeded with SplitMix64 as its authors recommend), which every
kernel of the compiled contract (``pomdpkit.compiled``) receives as its ``stream`` argument, and from which
:func:`uniform`, :func:`integers` and :func:`standard_normal` (the ziggurat method of Marsaglia and Tsang, 2000,
with 256 layers) draw inline, ~2 ns and ~6 ns here. The same Generator seed gives the same numbers; the caller's
Generator advances by one draw per stream.

Usage inside an ``@njit`` kernel that received ``stream``::

    z = standard_normal(stream)     # N(0, 1)
    u = uniform(stream)             # [0, 1)
    i = integers(stream, n)         # 0 .. n - 1

and from Python, ``stream_from(rng)`` (``rng`` a numpy Generator) makes one to hand to a kernel.

This module imports numba (the compiled kernels' optional dependency): ``import pomdpkit`` does not import it.
numba's disk cache keys a kernel on its own file only: after editing this module, delete the ``__pycache__``
entries (``*.nbi``, ``*.nbc``) of the kernels that use it, or they keep the old code inlined.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64

# --- SplitMix64 and xoshiro256++ ----------------------------------------------------------------------------------
_GOLDEN = uint64(0x9E3779B97F4A7C15)
_MIX1, _MIX2 = uint64(0xBF58476D1CE4E5B9), uint64(0x94D049BB133111EB)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2^-53: the top 53 bits of a word as a double in [0, 1)


@njit(cache=True, inline="always")
def _rotate_left(x, k):
    return (x << uint64(k)) | (x >> uint64(64 - k))


@njit(cache=True)
def seeded_stream(seed):
    """The stream (uint64 array (4,)) that the integer ``seed`` names: four SplitMix64 outputs from it."""
    state = np.empty(4, np.uint64)
    x = uint64(seed)
    for k in range(4):
        x += _GOLDEN
        z = x
        z = (z ^ (z >> uint64(30))) * _MIX1
        z = (z ^ (z >> uint64(27))) * _MIX2
        state[k] = z ^ (z >> uint64(31))
    return state


@njit(cache=True)
def new_stream(rng):
    """A stream seeded by one draw from the numpy Generator ``rng``: an integer in [0, 2^63 - 1)."""
    return seeded_stream(rng.integers(0, 9223372036854775807))


def stream_from(rng: np.random.Generator) -> np.ndarray:
    """(Python.) A stream seeded by one draw from the numpy Generator ``rng``, as :func:`new_stream` inside numba:
    the same Generator state gives the same stream either way."""
    return seeded_stream(int(rng.integers(0, 9223372036854775807)))


@njit(cache=True, inline="always")
def next_word(stream):
    """The next 64 random bits of ``stream`` (advanced in place)."""
    word, s0, s1, s2, s3 = next_word_of(stream[0], stream[1], stream[2], stream[3])
    stream[0], stream[1], stream[2], stream[3] = s0, s1, s2, s3
    return word


@njit(cache=True, inline="always")
def _unit(word):
    """The top 53 bits of ``word`` as a double in [0, 1) (through int64: a uint64 conversion costs more)."""
    return np.float64(np.int64(word >> uint64(11))) * _TO_UNIT


@njit(cache=True, inline="always")
def uniform(stream):
    """A double uniform on [0, 1) (53 random bits)."""
    return _unit(next_word(stream))


@njit(cache=True, inline="always")
def integers(stream, n):
    """An integer uniform on 0 .. n - 1 (``n`` >= 1): floor(n u) for a 53-bit uniform u, which rounding never
    lifts to n; its bias is below n / 2^53."""
    return np.int64(uniform(stream) * n)


# --- the ziggurat ----------------------------------------------------------------------------------------------------
def _ziggurat_tables(layers: int = 256, r: float = 3.6541528853610088):
    """Layer edges x (layers + 1,), decreasing from x[0] = V / f(r) (the base layer, tail included) through
    x[1] = r to x[layers] = 0, and f(x) with f(x) = exp(-x^2 / 2). Every layer has area V, the base layer being
    the rectangle [0, r] x [0, f(r)] plus the tail beyond r; r is the value for 256 layers."""
    f = lambda x: math.exp(-0.5 * x * x)  # noqa: E731
    area = r * f(r) + math.sqrt(math.pi / 2.0) * math.erfc(r / math.sqrt(2.0))
    x = np.zeros(layers + 1)
    x[0], x[1] = area / f(r), r
    for i in range(1, layers - 1):
        x[i + 1] = math.sqrt(-2.0 * math.log(area / x[i] + f(x[i])))
    # x[layers] = 0: the top layer [0, x[layers-1]] x [f(x[layers-1]), 1] has area V up to rounding (checked in tests)
    return x, np.exp(-0.5 * x * x), r


_X, _F, _R = _ziggurat_tables()

# Everything below is inlined into the caller at numba's level (inline="always"): left to LLVM, the function is
# too big to inline, and a numba call (its array argument passed field by field, a status code checked) costs
# more than the draw: 20 ns against 6 here.


@njit(cache=True, inline="always")
def standard_normal(stream):
    """A standard normal draw: :func:`standard_normal_of` on the stream's words, stored back."""
    z, s0, s1, s2, s3 = standard_normal_of(stream[0], stream[1], stream[2], stream[3])
    stream[0], stream[1], stream[2], stream[3] = s0, s1, s2, s3
    return z


# --- the same draws on a stream held in four local variables -------------------------------------------------------
# A kernel that draws many numbers in a loop (a rollout) loads the stream's words once, draws through these, and
# stores them back at the end (:func:`load_words`, :func:`store_words`): the same numbers in the same order as the
# functions above. Drawn from the array, every draw loads and stores its four words, and a store into any other
# array between two draws (a state being written) forces them to be read back from memory, which lengthens the
# chain of dependent operations that the draws form.


@njit(cache=True, inline="always")
def load_words(stream):
    """The four words of ``stream`` as local values (s0, s1, s2, s3)."""
    return stream[0], stream[1], stream[2], stream[3]


@njit(cache=True, inline="always")
def store_words(stream, s0, s1, s2, s3):
    """Write the four words back into ``stream`` (its state after the draws made from them)."""
    stream[0], stream[1], stream[2], stream[3] = s0, s1, s2, s3


@njit(cache=True, inline="always")
def next_word_of(s0, s1, s2, s3):
    """:func:`next_word` on the words (s0, s1, s2, s3): (the word, s0, s1, s2, s3 advanced)."""
    result = _rotate_left(s0 + s3, 23) + s0
    t = s1 << uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    return result, s0, s1, s2, _rotate_left(s3, 45)


@njit(cache=True, inline="always")
def uniform_of(s0, s1, s2, s3):
    """:func:`uniform` on the words: (u, s0, s1, s2, s3 advanced)."""
    word, s0, s1, s2, s3 = next_word_of(s0, s1, s2, s3)
    return _unit(word), s0, s1, s2, s3


@njit(cache=True, inline="always")
def _rejected_of(s0, s1, s2, s3, i, x):
    """|z| when the first point (layer i, x) fell outside its layer's inner rectangle (~1.5 % of draws): the
    wedge test, Marsaglia's exponential rejection for the tail beyond R, or new points until one is accepted;
    (|z|, s0, s1, s2, s3 advanced)."""
    while True:
        if i == 0:
            while True:
                u, s0, s1, s2, s3 = uniform_of(s0, s1, s2, s3)
                a = -math.log(1.0 - u) / _R
                u, s0, s1, s2, s3 = uniform_of(s0, s1, s2, s3)
                if -2.0 * math.log(1.0 - u) > a * a:
                    return _R + a, s0, s1, s2, s3
        u, s0, s1, s2, s3 = uniform_of(s0, s1, s2, s3)
        if _F[i] + u * (_F[i + 1] - _F[i]) < math.exp(-0.5 * x * x):
            return x, s0, s1, s2, s3
        word, s0, s1, s2, s3 = next_word_of(s0, s1, s2, s3)
        i = np.int64(word & uint64(255))
        x = _unit(word) * _X[i]
        if x < _X[i + 1]:
            return x, s0, s1, s2, s3


@njit(cache=True, inline="always")
def standard_normal_of(s0, s1, s2, s3):
    """A standard normal draw on the words: (z, s0, s1, s2, s3 advanced). One 64-bit word picks the layer (bits
    0-7), the sign (bit 8) and the point (bits 11-63), accepted at once ~98.5 % of the time; the sign is
    independent of the magnitude's rejection steps, so the first word's serves."""
    word, s0, s1, s2, s3 = next_word_of(s0, s1, s2, s3)
    i = np.int64(word & uint64(255))
    x = _unit(word) * _X[i]
    # the sign as a factor, not a branch (a coin-flip branch is mispredicted half the time: 3.6 vs 7.1 ns here),
    # made on each path apart, so that the fast path keeps no value across the rejection steps' calls (log, exp),
    # which would spill it to memory at every draw
    if x < _X[i + 1]:
        return (1.0 - 2.0 * np.float64(np.int64((word >> uint64(8)) & uint64(1)))) * x, s0, s1, s2, s3
    sign = 1.0 - 2.0 * np.float64(np.int64((word >> uint64(8)) & uint64(1)))
    z, s0, s1, s2, s3 = _rejected_of(s0, s1, s2, s3, i, x)
    return sign * z, s0, s1, s2, s3
