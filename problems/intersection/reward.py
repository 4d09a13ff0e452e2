"""The reward of the seed paper (Table I), shared by the planning model and the SUMO world."""

from __future__ import annotations

import attrs

ACCELERATIONS: tuple[float, ...] = (-4.0, -2.0, 0.0, 2.0)
"""The ego's actions (m/s^2): strong brake, moderate brake, maintain speed, accelerate."""


def _costs_cover_actions(instance, attribute, value):
    if set(value) != set(ACCELERATIONS):
        raise ValueError(f"action_costs must give a cost for each of {ACCELERATIONS}, got keys {sorted(value)}")


@attrs.frozen
class Reward:
    """Per-step reward: an action cost each step, plus ``collision`` or ``goal`` on the terminal step.

    Action costs favour forward motion (Table I): accelerating is cheapest, strong braking dearest.

    Beyond the paper, ``imposed_braking`` (default 0: none) is the reward lost per m/s^2 of deceleration beyond
    ``comfortable_braking`` (m/s^2) that the ego makes another car need, per car and second (the planning model
    computes it, ``planning/reaction.py``; ``__call__`` gives the rest).
    """

    collision: float = -2000.0
    goal: float = 100.0
    action_costs: dict = attrs.field(
        factory=lambda: {2.0: -4.98, 0.0: -4.99, -2.0: -5.0, -4.0: -5.02}, validator=_costs_cover_actions
    )
    imposed_braking: float = attrs.field(default=0.0, converter=float, validator=attrs.validators.ge(0))
    comfortable_braking: float = attrs.field(default=1.0, converter=float, validator=attrs.validators.ge(0))

    def __call__(self, action: float, collided: bool, crossed: bool) -> float:
        """Reward (unitless) of taking ``action`` (m/s^2) in a step that ended in a collision and/or crossing."""
        r = self.action_costs[float(action)]
        if collided:
            r += self.collision
        elif crossed:
            r += self.goal
        return r
