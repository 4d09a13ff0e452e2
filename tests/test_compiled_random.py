"""The compiled random streams: bit-exact xoshiro256++ and SplitMix64, and the ziggurat's normal distribution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit
from scipy import stats

from pomdpkit import compiled_random as cr

MASK = (1 << 64) - 1


def splitmix64_reference(seed: int, count: int) -> list[int]:
    """SplitMix64 in Python integers (Steele, Lea and Flood's mixing constants)."""
    out, x = [], seed
    for _ in range(count):
        x = (x + 0x9E3779B97F4A7C15) & MASK
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        out.append(z ^ (z >> 31))
    return out


def xoshiro256pp_reference(state: list[int], count: int) -> list[int]:
    """xoshiro256++ in Python integers, from its definition."""
    def rotl(x, k):
        return ((x << k) | (x >> (64 - k))) & MASK
    s0, s1, s2, s3 = state
    out = []
    for _ in range(count):
        out.append((rotl((s0 + s3) & MASK, 23) + s0) & MASK)
        t = (s1 << 17) & MASK
        s2 ^= s0
        s3 ^= s1
        s1 ^= s2
        s0 ^= s3
        s2 ^= t
        s3 = rotl(s3, 45)
    return out


@njit
def _words(stream, count):
    out = np.empty(count, np.uint64)
    for k in range(count):
        out[k] = cr.next_word(stream)
    return out


@njit
def _draws(rng, count, draw):
    """``count`` numbers ``draw(stream)`` from one stream seeded by ``rng``."""
    stream = cr.new_stream(rng)
    out = np.empty(count)
    for k in range(count):
        out[k] = draw(stream)
    return out


@njit
def _tail(stream):
    z, s0, s1, s2, s3 = cr._rejected_of(stream[0], stream[1], stream[2], stream[3], 0, cr._R)  # the tail sampler
    cr.store_words(stream, s0, s1, s2, s3)
    return z


def _normals(rng, count):
    return _draws(rng, count, cr.standard_normal)


def _uniforms(rng, count):
    return _draws(rng, count, cr.uniform)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**63 - 1))
def test_stream_is_splitmix64_seeded_xoshiro256pp_bit_for_bit(seed):
    stream = cr.seeded_stream(seed)
    expected_state = splitmix64_reference(seed, 4)
    assert [int(w) for w in stream] == expected_state
    assert any(int(w) for w in stream)  # xoshiro's one forbidden state is all zeros
    assert [int(w) for w in _words(stream, 20)] == xoshiro256pp_reference(expected_state, 20)


def test_known_answers_of_splitmix64_and_xoshiro256pp():
    # literals, independent of the Python references above: SplitMix64 from seed 0, xoshiro256++ from (1, 2, 3, 4)
    assert [int(w) for w in cr.seeded_stream(0)[:2]] == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4]
    words = _words(np.array([1, 2, 3, 4], np.uint64), 4)
    assert [int(w) for w in words] == [41943041, 58720359, 3588806011781223, 3591011842654386]


def test_ziggurat_top_layer_closes_with_the_256_layer_edge():
    # the recursion makes layers 0..254 of area V by construction; the top one [0, x[255]] x [f(x[255]), 1] has
    # area V only if r is right for 256 layers
    x, f, r = cr._ziggurat_tables()
    area = r * math.exp(-r * r / 2) + math.sqrt(math.pi / 2) * math.erfc(r / math.sqrt(2))
    assert x[1] == r and x[-1] == 0.0 and np.all(np.diff(x) < 0)
    assert x[255] * (1.0 - f[255]) == pytest.approx(area, rel=1e-10)
    # and the check can fail: r off by 1e-4 leaves the top layer 41 % too large
    r_off = r * 1.0001
    x_off, f_off, _ = cr._ziggurat_tables(r=r_off)
    area_off = r_off * math.exp(-r_off * r_off / 2) + math.sqrt(math.pi / 2) * math.erfc(r_off / math.sqrt(2))
    assert x_off[255] * (1.0 - f_off[255]) > 1.3 * area_off


def test_standard_normal_has_the_normal_distribution_with_its_tails():
    z = _normals(np.random.default_rng(0), 2_000_000)
    n = len(z)
    assert abs(z.mean()) < 4 / math.sqrt(n)
    assert abs(z.var() - 1.0) < 4 * math.sqrt(2 / n)
    assert stats.kstest(z, "norm").pvalue > 1e-3
    # beyond the base layer's edge R every draw comes from the tail sampler (1 in 3900): its share and shape
    tail = np.abs(z[np.abs(z) > cr._R])
    expected = 2 * stats.norm.sf(cr._R)
    assert abs(len(tail) / n - expected) < 4 * math.sqrt(expected / n)
    conditional = stats.truncnorm(cr._R, np.inf)
    assert stats.kstest(tail, conditional.cdf).pvalue > 1e-3
    assert abs((z > 0).mean() - 0.5) < 4 * 0.5 / math.sqrt(n)


def test_uniform_is_uniform_on_the_unit_interval():
    u = _uniforms(np.random.default_rng(1), 1_000_000)
    assert u.min() >= 0.0 and u.max() < 1.0
    assert stats.kstest(u, "uniform").pvalue > 1e-3


def test_same_generator_seed_same_numbers_and_the_generator_advances_by_one_draw():
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    np.testing.assert_array_equal(_normals(a, 1000), _normals(b, 1000))
    assert not np.array_equal(_normals(np.random.default_rng(6), 1000), _normals(np.random.default_rng(5), 1000))
    c = np.random.default_rng(5)
    c.integers(0, 2**63 - 1)
    assert a.random() == c.random()


@njit
def _moments(rng, count, edge):
    """Sum, sum of squares and count beyond ``edge`` of ``count`` normals (no array: tens of millions are cheap)."""
    stream = cr.new_stream(rng)
    total, squares, beyond = 0.0, 0.0, 0
    for _ in range(count):
        z = cr.standard_normal(stream)
        total += z
        squares += z * z
        beyond += abs(z) > edge
    return total, squares, beyond


def test_the_tail_sampler_draws_the_normal_beyond_r():
    tail = _draws(np.random.default_rng(2), 200_000, _tail)
    assert tail.min() > cr._R
    assert stats.kstest(tail, stats.truncnorm(cr._R, np.inf).cdf).pvalue > 1e-3


def test_twenty_million_normals_put_the_right_mass_beyond_r():
    """Tight enough to see the rare paths: a retry that skipped its fast accept moved ~3e-5 of the mass into the
    tail; 4 standard errors here are 1.4e-5."""
    n = 20_000_000
    total, squares, beyond = _moments(np.random.default_rng(3), n, cr._R)
    expected = 2 * stats.norm.sf(cr._R)
    assert abs(beyond / n - expected) < 4 * math.sqrt(expected / n)
    assert abs(total / n) < 4 / math.sqrt(n)
    assert abs(squares / n - 1.0) < 4 * math.sqrt(2 / n)


@njit
def _integer_counts(stream, n, count):
    """How often each of 0 .. n - 1 came out of ``count`` draws of ``integers(stream, n)``; the last entry counts
    draws outside the range."""
    counts = np.zeros(n + 1, np.int64)
    for _ in range(count):
        i = cr.integers(stream, n)
        counts[i if 0 <= i < n else n] += 1
    return counts


@pytest.mark.parametrize("n", [1, 2, 3, 7, 1000])
def test_integers_is_uniform_on_zero_to_n_minus_one(n):
    count = 200 * n if n > 7 else 140_000
    counts = _integer_counts(cr.stream_from(np.random.default_rng(n)), n, count)
    assert counts[n] == 0  # never outside 0 .. n - 1
    if n > 1:  # chi-square goodness of fit to the uniform distribution, fixed seed
        assert stats.chisquare(counts[:n]).pvalue > 1e-3
    # and the test can fail: the classic off-by-one floor(u (n - 1)) never gives n - 1
    if n > 2:
        skewed = np.bincount((_uniforms(np.random.default_rng(n), count) * (n - 1)).astype(int), minlength=n)
        assert stats.chisquare(skewed).pvalue < 1e-6


@njit
def _scaled_top(n):
    """``integers``' arithmetic at the largest uniform, 1 - 2^-53."""
    return np.int64((1.0 - 2.0 ** -53) * n)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 2**53))
def test_integers_never_reaches_n_even_at_the_largest_uniform(n):
    assert _scaled_top(n) == n - 1


def test_stream_from_python_equals_new_stream_inside_numba():
    a, b = np.random.default_rng(11), np.random.default_rng(11)
    np.testing.assert_array_equal(cr.stream_from(a), _stream_of(b))
    assert a.random() == b.random()  # both took exactly one draw


@njit
def _stream_of(rng):
    return cr.new_stream(rng)


@njit
def _mixed_from_stream(stream, kinds):
    """Draws of the kinds given (0 uniform, 1 normal, 2 word as a float) from ``stream`` in place."""
    out = np.empty(kinds.shape[0])
    for k in range(kinds.shape[0]):
        if kinds[k] == 0:
            out[k] = cr.uniform(stream)
        elif kinds[k] == 1:
            out[k] = cr.standard_normal(stream)
        else:
            out[k] = np.float64(cr.next_word(stream) >> np.uint64(11))
    return out


@njit
def _mixed_from_words(stream, kinds):
    """:func:`_mixed_from_stream` through the four words held in variables, stored back at the end."""
    out = np.empty(kinds.shape[0])
    s0, s1, s2, s3 = cr.load_words(stream)
    for k in range(kinds.shape[0]):
        if kinds[k] == 0:
            out[k], s0, s1, s2, s3 = cr.uniform_of(s0, s1, s2, s3)
        elif kinds[k] == 1:
            out[k], s0, s1, s2, s3 = cr.standard_normal_of(s0, s1, s2, s3)
        else:
            word, s0, s1, s2, s3 = cr.next_word_of(s0, s1, s2, s3)
            out[k] = np.float64(word >> np.uint64(11))
    cr.store_words(stream, s0, s1, s2, s3)
    return out


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**63 - 2), st.integers(0, 2**32 - 1))
def test_draws_on_words_equal_draws_on_the_stream(seed, order_seed):
    """The draws on the words held in variables are the stream's, bit for bit, in any mix of kinds (20000 draws:
    the ziggurat's rejections and tail are met), and leave the stream in the same state."""
    kinds = np.random.default_rng(order_seed).integers(0, 3, 20000)
    a, b = cr.seeded_stream(seed), cr.seeded_stream(seed)
    np.testing.assert_array_equal(_mixed_from_stream(a, kinds), _mixed_from_words(b, kinds))
    np.testing.assert_array_equal(a, b)
