"""Compiled (numba) kernel of a car's motion step: F x + S w in the model vector's two per-axis blocks
(``model_vector.py``, ``DYNAMICS``), the step that ``kernels.py`` and the rollouts take for every car at every step.
numba's disk cache keys each kernel on its own file: after editing this one, delete the ``__pycache__/*.nbi`` and
``*.nbc`` of ``planning/`` and ``policies/`` (they inline it)."""

from __future__ import annotations

from numba import njit

from .model_vector import CV_SHAPED, DYNAMICS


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
