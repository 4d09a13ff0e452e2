"""The Crying Baby problem (Kochenderfer, *Decision Making under Uncertainty*, 2015).

A baby is hungry or sated; you only hear whether it cries. Feeding costs 5 and sates it; a hungry baby costs 10 per
step; a sated baby becomes hungry with probability 0.1 when not fed. It cries with probability 0.8 when hungry and
0.1 when sated (the cry depends on the state after the action). Discount 0.9.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from pomdpkit import POMDP, Categorical, Step
from pomdpkit.uniforms import UniformBlock

HUNGRY, SATED = "hungry", "sated"
FEED, IGNORE = "feed", "ignore"
CRY, QUIET = "crying", "quiet"


def _probability(instance, attribute, value):
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{attribute.name} must be a probability in [0, 1], got {value}")


@attrs.frozen
class CryingBaby(POMDP):
    """Feed or ignore a baby whose hunger you infer from its crying."""

    feed_cost: float = -5.0
    hungry_cost: float = -10.0
    p_become_hungry: float = attrs.field(default=0.1, validator=_probability)
    p_cry_hungry: float = attrs.field(default=0.8, validator=_probability)
    p_cry_sated: float = attrs.field(default=0.1, validator=_probability)
    discount: float = attrs.field(default=0.9, validator=[attrs.validators.gt(0.0), attrs.validators.le(1.0)])
    _uniform: UniformBlock = attrs.field(factory=UniformBlock, init=False, eq=False, repr=False)
    _outcomes: dict = attrs.field(init=False, eq=False, repr=False)

    def __attrs_post_init__(self):
        # step draws (next state, observation) from their joint distribution under the explicit parts below,
        # tabulated here once: _outcomes[state][action] = ((cumulative probability, Step), ...), likeliest first.
        outcomes: dict = {HUNGRY: {}, SATED: {}}
        for s in (HUNGRY, SATED):
            for a in (FEED, IGNORE):
                t = self.transition(s, a)
                joint = [(p * self.observation(a, s2).pdf(o), Step(s2, o, self.reward(s, a)))
                         for s2, p in zip(t.values, t.probabilities, strict=True) for o in (CRY, QUIET)]
                joint = sorted((pair for pair in joint if pair[0] > 0.0), key=lambda pair: -pair[0])
                cumulative = np.cumsum([p for p, _ in joint]).tolist()
                cumulative[-1] = math.inf  # rounding must never leave a uniform past the last outcome
                outcomes[s][a] = tuple(zip(cumulative, (step for _, step in joint), strict=True))
        object.__setattr__(self, "_outcomes", outcomes)

    def states(self):
        return (HUNGRY, SATED)

    def actions(self, state=None):
        return (FEED, IGNORE)

    def observations(self):
        """The finite observation set: crying or quiet."""
        return (CRY, QUIET)

    def initial_state(self) -> Categorical:
        return Categorical((SATED,), (1.0,))

    def transition(self, state, action) -> Categorical:
        if action == FEED:
            return Categorical((SATED,), (1.0,))
        if state == HUNGRY:
            return Categorical((HUNGRY,), (1.0,))
        return Categorical((HUNGRY, SATED), (self.p_become_hungry, 1 - self.p_become_hungry))

    def observation(self, action, next_state) -> Categorical:
        p = self.p_cry_hungry if next_state == HUNGRY else self.p_cry_sated
        return Categorical((CRY, QUIET), (p, 1 - p))

    def reward(self, state, action, next_state=None) -> float:
        return (self.hungry_cost if state == HUNGRY else 0.0) + (self.feed_cost if action == FEED else 0.0)

    def step(self, state, action, rng: np.random.Generator) -> Step:
        # A draw from the explicit parts above, tabulated in __attrs_post_init__ because solvers call step millions
        # of times: one uniform (from a block of rng's) picks the outcome.
        u = self._uniform.draw(rng)
        try:
            outcomes = self._outcomes[state][action]
        except KeyError:
            raise ValueError(f"CryingBaby.step({state!r}, {action!r}): states are {self.states()}, actions "
                             f"{self.actions()}") from None
        for cumulative, outcome in outcomes:
            if u < cumulative:
                return outcome
