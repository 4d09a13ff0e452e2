"""Uniform draws on [0, 1) from the caller's Generator, a block at a time, for hand-written ``step`` functions.

A solver calls a problem's ``step`` millions of times, and one ``rng.random()`` costs about as much as the rest of a
simple step (~0.3 us against ~0.05 us for the next number of a block drawn by one ``rng.random(size)`` call).
:class:`UniformBlock` keeps that block: ``self._uniform = UniformBlock()`` once, then ``u = self._uniform.draw(rng)``
in ``step``.
"""

from __future__ import annotations

import numpy as np


class UniformBlock:
    """``draw(rng)``: the next uniform on [0, 1) of a block drawn from ``rng`` with one ``rng.random(size)``.

    The block belongs to the Generator that drew it. A call with another Generator (a reseeded planner, the
    environment's) drops what is left and draws a fresh block from that one, so every number comes from the
    Generator passed in and the same seeds give the same numbers. Against one ``rng.random()`` per call only the
    order of use changes: the Generator advances a block at a time, so two callers sharing one Generator get
    other (equally distributed, independent) numbers than they would one by one, and rewinding a Generator in place
    (setting its ``bit_generator.state``) does not replay a block already drawn: replay with a new Generator from
    the same seed. A pickled or copied block starts empty. One per thread: two threads calling the same block
    concurrently may share numbers.
    """

    __slots__ = ("size", "_rng", "_numbers")

    def __init__(self, size: int = 1024):
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise ValueError(f"UniformBlock size must be an integer >= 1 (numbers drawn per refill), got {size!r}")
        self.size = size
        self._rng: np.random.Generator | None = None
        self._numbers: list[float] = []

    def draw(self, rng: np.random.Generator) -> float:
        """The next uniform on [0, 1) (a method, not ``__call__``: a method call is about half the cost)."""
        numbers = self._numbers
        if not numbers or rng is not self._rng:
            self._rng = rng
            numbers = self._numbers = rng.random(self.size).tolist()
        return numbers.pop()

    def __reduce__(self):
        return UniformBlock, (self.size,)

    def __repr__(self) -> str:
        return f"UniformBlock(size={self.size})"
