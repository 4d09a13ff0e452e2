"""A safety check of the planner's chosen action: :class:`SafetyCheck` replaces an action that collides on every
noise-free continuation from the belief's mean (a doomed action) by the best one that does not.

Why: the improved planner searches with UCB1 at c = 20 against a collision cost of 2000, so once one action's
first simulations went well, every other root action keeps about one simulation, and one noisy simulation decides
it. In the planning model even a doomed action escapes in a share of its simulations (the cars' motion noise), and
the action that escapes may collide in its one sample; the planner then picks braking or holding the speed in the
lane of a car that will hit it (``tests/test_tjunction_policies.py``). Tuning the exploration alone did not remove
this (README, "A planner that does not pick doomed actions").

An action is *doomed* in a state when every continuation collides within ``horizon`` steps of the model without
noise (the cars on their mean motion): ``free_steps`` steps of any actions after it, then one action held to the
horizon (so braking to a stop and waiting, holding the speed and accelerating through are all among them). A
continuation that crosses, or is still running at the horizon, escapes. The check runs on the belief's mean state
(its cars at their combined means in their most probable modes, phantoms included), compiled.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ..planning.kernels import pack_model, transition_into
from ..planning.state import CAR_FIELDS, COLLIDED, HEADER, RUNNING, STATUS, TRANSITION_NOISE
from ..reward import ACCELERATIONS
from .baselines import PlannerWrapper


@njit(cache=True)
def doomed(state, first, free_steps, horizon, n_actions, model):
    """Whether action index ``first`` collides on every continuation of the noise-free model from ``state``:
    ``free_steps`` steps of any of the ``n_actions`` actions, then one action held until ``horizon`` steps after
    ``first`` (module docstring)."""
    n = (state.shape[0] - HEADER) // CAR_FIELDS
    zero = np.zeros((n, TRANSITION_NOISE))
    after = np.empty_like(state)
    transition_into(state, first, zero, model, after)
    if after[STATUS] != RUNNING:
        return after[STATUS] == COLLIDED
    current, spare = after.copy(), np.empty_like(state)
    for code in range(n_actions ** (free_steps + 1)):
        current[:] = after
        rest = code
        for t in range(horizon):
            action = rest % n_actions if t < free_steps else rest
            if t < free_steps:
                rest //= n_actions
            transition_into(current, action, zero, model, spare)
            current, spare = spare, current
            if current[STATUS] != RUNNING:
                break
        if current[STATUS] != COLLIDED:
            return False
    return True


class SafetyCheck(PlannerWrapper):
    """``planner``'s action unless it is doomed (module docstring) in the belief's mean state while another action
    is not: then the action that is not doomed with the highest root value of the planner's search (visited
    ones first; among unvisited ones the closest acceleration to the planner's). ``action_info`` reports the
    planner's info, with ``"overridden": planner's action`` when it replaced it.

    ``free_steps`` (>= 0) and ``horizon`` (steps of ``problem.dt`` after the first action, >= 1) set the
    continuations; the defaults (3 and 16: 4 s) follow the cars from 60 m away at the speed limit."""

    def __init__(self, planner, problem, free_steps: int = 3, horizon: int = 16):
        if not (isinstance(free_steps, int) and 0 <= free_steps < horizon):
            raise ValueError(f"free_steps must be an integer in [0, horizon), got {free_steps!r} (horizon "
                             f"{horizon!r})")
        super().__init__(planner, problem)
        self.free_steps = free_steps
        self.horizon = int(horizon)
        self._model = pack_model(problem)

    def doomed_actions(self, belief) -> set[float]:
        """The doomed actions (m/s^2) in ``belief``'s mean state."""
        vector = belief.mean_state().vector
        return {a for k, a in enumerate(ACCELERATIONS)
                if doomed(vector, k, self.free_steps, self.horizon, len(ACCELERATIONS), self._model)}

    def action_info(self, belief) -> tuple[Any, dict]:
        action, info = self.planner.action_info(belief)
        bad = self.doomed_actions(belief)
        if action not in bad or len(bad) == len(ACCELERATIONS):
            return action, info
        values = {row["action"]: row["q"] for row in info.get("actions", ()) if row["n"] > 0}
        safe = [a for a in ACCELERATIONS if a not in bad]
        visited = [a for a in safe if a in values and not math.isnan(values[a])]
        choice = max(visited, key=values.__getitem__) if visited else min(safe, key=lambda a: abs(a - action))
        return choice, {**info, "overridden": action}
