"""RockSample(n, k) (Smith & Simmons 2004): a rover on an n x n grid samples k rocks of unknown value.

The rover knows its position; each rock is good or bad (independently, probability 1/2 each at the start). Moving
north, south, east or west costs nothing (a move off the grid leaves the rover where it is), except that moving east
off the grid ends the episode with ``exit_reward`` (+10). ``sample`` on a rock's cell earns ``good_reward`` (+10) if
it is good and ``bad_reward`` (-10) if bad, and the rock becomes bad; elsewhere it does nothing. ``check-i`` reads
rock i's value through a noisy sensor: correct with probability (1 + eta) / 2, where the efficiency
``eta = 2 ** (-d / half_efficiency_distance)`` falls with the Euclidean distance d to the rock (half-efficiency
distance 20). Other actions observe ``"none"``. Discount 0.95.

The default is the standard RockSample(7, 8) layout: rocks at (2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5),
(1, 6) as (x, y) with x growing east, start at (0, 3); 7 * 7 * 2^8 + 1 = 12,545 states (the last one, ``"exit"``,
terminal), 13 actions, 3 observations. Other sizes place the rocks at distinct cells drawn with
``numpy.random.default_rng(layout_seed)`` unless ``rock_positions`` is given, and start at (0, n // 2).

A state is ``(x, y, rocks)`` with ``rocks`` a tuple of k booleans (True = good); ``states()`` lists them
position-major (so a belief's support is one contiguous block), then ``"exit"``.
"""

from __future__ import annotations

import itertools
import math

import attrs
import numpy as np

from pomdpkit import POMDP, Categorical, Deterministic, Step
from pomdpkit.uniforms import UniformBlock

EXIT = "exit"
NORTH, SOUTH, EAST, WEST, SAMPLE = "north", "south", "east", "west", "sample"
NONE, GOOD, BAD = "none", "good", "bad"
MOVES = {NORTH: (0, 1), SOUTH: (0, -1), EAST: (1, 0), WEST: (-1, 0)}
STANDARD_7_8 = ((2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6))


def _layout(instance) -> tuple:
    n, k = instance.size, instance.rocks
    if (n, k) == (7, 8):
        return STANDARD_7_8
    cells = np.random.default_rng(instance.layout_seed).choice(n * n, size=k, replace=False)
    return tuple((int(c) // n, int(c) % n) for c in cells)


def _positive(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{attribute.name} must be an integer >= 1, got {value!r}")


@attrs.frozen
class RockSample(POMDP):
    """RockSample(size, rocks); the default is the standard RockSample(7, 8)."""

    size: int = attrs.field(default=7, validator=_positive)
    rocks: int = attrs.field(default=8, validator=_positive)
    rock_positions: tuple = attrs.field(default=None, converter=lambda v: None if v is None else
                                        tuple(tuple(int(c) for c in p) for p in v))
    start: tuple = attrs.field(default=None, converter=lambda v: None if v is None else tuple(int(c) for c in v))
    layout_seed: int = 0
    half_efficiency_distance: float = attrs.field(default=20.0, validator=attrs.validators.gt(0.0))
    good_reward: float = 10.0
    bad_reward: float = -10.0
    exit_reward: float = 10.0
    discount: float = attrs.field(default=0.95, validator=[attrs.validators.gt(0.0), attrs.validators.le(1.0)])
    _uniform: UniformBlock = attrs.field(factory=UniformBlock, init=False, eq=False, repr=False)
    _rock_at: dict = attrs.field(init=False, eq=False, repr=False)  # cell -> rock index
    _checked: dict = attrs.field(init=False, eq=False, repr=False)  # "check-i" -> i
    _accuracies: dict = attrs.field(init=False, eq=False, repr=False)  # (x, y) -> accuracy of each rock's check

    def __attrs_post_init__(self):
        if self.rocks > 16:
            raise ValueError(f"rocks must be <= 16 (2^rocks states per cell), got {self.rocks}")
        positions = _layout(self) if self.rock_positions is None else self.rock_positions
        if len(positions) != self.rocks or len(set(positions)) != self.rocks:
            raise ValueError(f"rock_positions must be {self.rocks} distinct cells, got {positions}")
        for x, y in positions:
            if not (0 <= x < self.size and 0 <= y < self.size):
                raise ValueError(f"rock position {(x, y)} is off the {self.size} x {self.size} grid")
        start = ((0, 3) if (self.size, self.rocks) == (7, 8) else (0, self.size // 2)) if self.start is None \
            else self.start
        if not (0 <= start[0] < self.size and 0 <= start[1] < self.size):
            raise ValueError(f"start {start} is off the grid")
        object.__setattr__(self, "rock_positions", tuple(positions))
        object.__setattr__(self, "start", tuple(start))
        # lookups that step would otherwise recompute millions of times
        object.__setattr__(self, "_rock_at", {cell: i for i, cell in enumerate(self.rock_positions)})
        object.__setattr__(self, "_checked", {f"check-{i}": i for i in range(self.rocks)})
        cells = [(x, y) for x in range(self.size) for y in range(self.size)]
        object.__setattr__(self, "_accuracies", {(x, y): tuple(self.accuracy((x, y, ()), i) for i in range(self.rocks))
                                                 for x, y in cells})

    # --- spaces -------------------------------------------------------------------------------------------
    def states(self):
        values = list(itertools.product((False, True), repeat=self.rocks))
        return tuple((x, y, r) for x in range(self.size) for y in range(self.size) for r in values) + (EXIT,)

    def actions(self, state=None):
        return (NORTH, SOUTH, EAST, WEST, SAMPLE) + tuple(f"check-{i}" for i in range(self.rocks))

    def observations(self):
        """The finite observations."""
        return (NONE, GOOD, BAD)

    def initial_state(self) -> Categorical:
        x, y = self.start
        values = list(itertools.product((False, True), repeat=self.rocks))
        return Categorical(tuple((x, y, r) for r in values), np.full(len(values), 1.0 / len(values)))

    def is_terminal(self, state) -> bool:
        return state == EXIT

    # --- model --------------------------------------------------------------------------------------------
    def accuracy(self, state, rock: int) -> float:
        """Probability that ``check-rock`` reads the rock's value correctly from ``state``'s cell."""
        x, y, _ = state
        rx, ry = self.rock_positions[rock]
        efficiency = 2.0 ** (-math.hypot(x - rx, y - ry) / self.half_efficiency_distance)
        return 0.5 * (1.0 + efficiency)

    def _next(self, state, action):
        """(next state, reward) of the deterministic dynamics."""
        if state == EXIT:
            return EXIT, 0.0
        x, y, rocks = state
        move = MOVES.get(action)
        if move is not None:
            dx, dy = move
            if x + dx >= self.size:
                return EXIT, self.exit_reward
            nx, ny = x + dx, y + dy
            if 0 <= nx < self.size and 0 <= ny < self.size:
                return (nx, ny, rocks), 0.0
            return state, 0.0
        if action == SAMPLE:
            i = self._rock_at.get((x, y))
            if i is not None:
                reward = self.good_reward if rocks[i] else self.bad_reward
                return (x, y, rocks[:i] + (False,) + rocks[i + 1:]), reward
            return state, 0.0
        if action in self._checked:
            return state, 0.0
        raise ValueError(f"unknown action {action!r}; actions are {self.actions()}")

    def transition(self, state, action) -> Deterministic:
        return Deterministic(self._next(state, action)[0])

    def reward(self, state, action, next_state=None) -> float:
        return self._next(state, action)[1]

    def observation(self, action, next_state) -> Categorical:
        if next_state == EXIT or not action.startswith("check-"):
            return Categorical((NONE,), (1.0,))
        rock = int(action[len("check-"):])
        p = self.accuracy(next_state, rock)
        good = next_state[2][rock]
        return Categorical((GOOD, BAD), (p, 1.0 - p) if good else (1.0 - p, p))

    def step(self, state, action, rng: np.random.Generator) -> Step:
        next_state, reward = self._next(state, action)
        rock = self._checked.get(action)
        if rock is None or next_state == EXIT:
            return Step(next_state, NONE, reward)
        x, y, rocks = next_state
        correct = self._uniform.draw(rng) < self._accuracies[x, y][rock]  # a uniform from a block of rng's
        return Step(next_state, GOOD if rocks[rock] == correct else BAD, reward)
