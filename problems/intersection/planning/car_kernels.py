"""Compiled (numba) kernels of a car's step: its noise drawn (the columns of S its mode uses) and its motion F x + S w
in the model vector's two per-axis blocks (``model_vector.py``, ``DYNAMICS``), the step that ``kernels.py`` and the
rollouts take for every car at every step.
numba's disk cache keys each kernel on its own file: after editing this one, delete the ``__pycache__/*.nbi`` and
``*.nbc`` of ``planning/`` and ``policies/`` (they inline it)."""

from __future__ import annotations

from numba import njit

from pomdpkit.compiled_random import standard_normal_of

from .model_vector import CV_SHAPED, DYNAMICS, NOISE_COLUMNS


@njit(cache=True, inline="always")
def _row(model, at, a0, a1, a2, b0, b1, b2):
    """Row ``at`` of an axis block: F[r] . (a0, a1, a2) + S[r] . (b0, b1, b2), S 36 entries after F."""
    return (model[at] * a0 + model[at + 1] * a1 + model[at + 2] * a2
            + (model[at + 36] * b0 + model[at + 37] * b1 + model[at + 38] * b2))


@njit(cache=True, inline="always")
def _cv_axis(model, at, p, v, b1, b2):
    """:func:`_row`'s three rows of an axis block for a CV-shaped block (``model_vector.cv_shaped``), noise ``b1``,
    ``b2`` in S's columns 1 and 2: the same sums in the same order without their zero terms (so the same values,
    an exact zero's sign aside), acceleration 0."""
    return (model[at] * p + model[at + 1] * v + (model[at + 37] * b1 + model[at + 38] * b2),
            model[at + 7] * v + (model[at + 43] * b1 + model[at + 44] * b2), 0.0)


@njit(cache=True, inline="always")
def next_car(state, base, mode, model, w0, w1, w2, w3, w4, w5):
    """The next physical state F x + S w (six values) of the car at ``base`` in ``mode``: two 3 x 3 axis blocks
    (a CV-shaped mode 0 by its 12 terms that are not zero, of the 36: most cars are CV most of the time)."""
    f = DYNAMICS + 72 * mode
    x0, x1, x2 = state[base], state[base + 1], state[base + 2]
    y0, y1, y2 = state[base + 3], state[base + 4], state[base + 5]
    if mode == 0 and model[CV_SHAPED] != 0.0:
        x, vx, ax = _cv_axis(model, f, x0, x1, w1, w2)
        y, vy, ay = _cv_axis(model, f + 21, y0, y1, w4, w5)
        return x, vx, ax, y, vy, ay
    return (_row(model, f, x0, x1, x2, w0, w1, w2), _row(model, f + 6, x0, x1, x2, w0, w1, w2),
            _row(model, f + 12, x0, x1, x2, w0, w1, w2), _row(model, f + 21, y0, y1, y2, w3, w4, w5),
            _row(model, f + 27, y0, y1, y2, w3, w4, w5), _row(model, f + 33, y0, y1, y2, w3, w4, w5))


# The six columns in a loop, not written out: each written-out draw inlined the ziggurat (its rejection steps
# included) once more into every kernel stepping the model, and numba's compile time grows with that code.
@njit(cache=True, inline="always")
def draw_car_noise(s0, s1, s2, s3, used, out, base):
    """A car step's six noise values into ``out[base:base + 6]`` (where its next state goes next): a standard
    normal from the stream's words (``compiled_random.standard_normal_of``) where bit k of ``used`` is set (the
    mode's S uses column k), else 0; returns the words advanced."""
    for k in range(6):
        z = 0.0
        if (used >> k) & 1:
            z, s0, s1, s2, s3 = standard_normal_of(s0, s1, s2, s3)
        out[base + k] = z
    return s0, s1, s2, s3


@njit(cache=True, inline="always")
def used_columns(model, mode):
    """The columns of mode ``mode``'s S that are not zero, as bits (bit k: column k)."""
    used = 0
    for k in range(6):
        if model[NOISE_COLUMNS + 6 * mode + k] != 0.0:
            used |= 1 << k
    return used
