"""The Tiger problem (Kaelbling, Littman & Cassandra 1998): listen, or open a door that may hide a tiger.

Listening costs 1 and reports the tiger's side correctly with probability 0.85; opening the tiger's door costs 100,
the other door pays 10. After a door opens the problem resets (the tiger is placed anew, uniformly), so the episode
is infinite-horizon; its optimal value from the uniform belief at discount 0.95 is 19.37.
"""

from __future__ import annotations

import attrs
import numpy as np

from pomdpkit import POMDP, Categorical, Step
from pomdpkit.uniforms import UniformBlock

LEFT, RIGHT = "tiger-left", "tiger-right"
LISTEN, OPEN_LEFT, OPEN_RIGHT = "listen", "open-left", "open-right"
HEAR_LEFT, HEAR_RIGHT = "hear-left", "hear-right"


@attrs.frozen
class Tiger(POMDP):
    """Tiger behind the left or right door; listen (noisy) or open a door."""

    listen_cost: float = -1.0
    tiger_penalty: float = -100.0
    escape_reward: float = 10.0
    listen_accuracy: float = attrs.field(default=0.85, validator=[attrs.validators.ge(0.5), attrs.validators.le(1.0)])
    discount: float = attrs.field(default=0.95, validator=[attrs.validators.gt(0.0), attrs.validators.le(1.0)])
    _uniform: UniformBlock = attrs.field(factory=UniformBlock, init=False, eq=False, repr=False)
    _heard: dict = attrs.field(init=False, eq=False, repr=False)
    _opened: dict = attrs.field(init=False, eq=False, repr=False)

    def __attrs_post_init__(self):
        # step's outcomes are few: each Step is built once here (building one costs as much as the rest of a step).
        # _heard[state] = (heard wrong, heard right) after listening; _opened[state][door] = the four equally
        # likely (tiger placed anew) x (observation noise) outcomes after opening a door.
        heard = {s: tuple(Step(s, o, self.listen_cost) for o in sides) for s, sides in
                 ((LEFT, (HEAR_RIGHT, HEAR_LEFT)), (RIGHT, (HEAR_LEFT, HEAR_RIGHT)))}
        opened = {s: {a: tuple(Step(s2, o, self.reward(s, a)) for s2 in (LEFT, RIGHT) for o in (HEAR_LEFT, HEAR_RIGHT))
                      for a in (OPEN_LEFT, OPEN_RIGHT)} for s in (LEFT, RIGHT)}
        object.__setattr__(self, "_heard", heard)
        object.__setattr__(self, "_opened", opened)

    def states(self):
        return (LEFT, RIGHT)

    def actions(self, state=None):
        return (LISTEN, OPEN_LEFT, OPEN_RIGHT)

    def observations(self):
        """The finite observations: ``(HEAR_LEFT, HEAR_RIGHT)``."""
        return (HEAR_LEFT, HEAR_RIGHT)

    def initial_state(self) -> Categorical:
        return Categorical((LEFT, RIGHT), (0.5, 0.5))

    def transition(self, state, action) -> Categorical:
        if action == LISTEN:
            return Categorical((state,), (1.0,))
        return Categorical((LEFT, RIGHT), (0.5, 0.5))  # a door opened: the problem resets

    def observation(self, action, next_state) -> Categorical:
        if action != LISTEN:
            return Categorical((HEAR_LEFT, HEAR_RIGHT), (0.5, 0.5))
        p = self.listen_accuracy
        return Categorical((HEAR_LEFT, HEAR_RIGHT), (p, 1 - p) if next_state == LEFT else (1 - p, p))

    def reward(self, state, action, next_state=None) -> float:
        if action == LISTEN:
            return self.listen_cost
        opened_tiger = (action == OPEN_LEFT) == (state == LEFT)
        return self.tiger_penalty if opened_tiger else self.escape_reward

    def step(self, state, action, rng: np.random.Generator) -> Step:
        # The same model as the explicit parts above, written out because solvers call it millions of times:
        # one uniform (from a block of rng's) picks one of the outcomes built in __attrs_post_init__.
        u = self._uniform.draw(rng)
        try:
            if action == LISTEN:
                return self._heard[state][u < self.listen_accuracy]
            return self._opened[state][action][int(u * 4.0)]
        except KeyError:
            raise ValueError(f"Tiger.step({state!r}, {action!r}): states are {self.states()}, actions "
                             f"{self.actions()}") from None
