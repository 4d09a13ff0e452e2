"""Rollout-only planning (Monte Carlo): no tree, just the mean simulated return of each first action.

The ``tree_queries`` simulations of a decision go to the actions in turn; each draws a state from the belief,
takes its action, then continues with the rollout (random by default) to the depth limit. The action with the best
mean discounted return is chosen.
"""

from __future__ import annotations

import time
from typing import Any

import attrs

from pomdpkit import POMDP

from .estimators import has_terminal_states
from .params import SearchParams
from .planner import OnlinePlanner, state_sampler


@attrs.frozen(init=False, eq=False)
class RolloutSolver(SearchParams):
    """Rollout-only Monte Carlo planning. Defaults: depth 20, 1000 simulations per decision, random rollouts."""

    description = "rollout-only Monte Carlo: each action valued by the mean return of rollouts from belief samples"

    def solve(self, problem: POMDP) -> RolloutPlanner:
        """A planner for ``problem`` (needs finite actions and ``step``)."""
        return RolloutPlanner(self, problem)


class RolloutPlanner(OnlinePlanner):
    """``action_info(belief)`` simulates every action from belief samples; ``info["max_depth"]`` is 1 (no tree)."""

    def __init__(self, solver: SearchParams, problem: POMDP):
        super().__init__(solver, problem)
        if self.actions is None:
            raise TypeError(
                f"rollout-only planning compares a finite set of actions but {type(problem).__name__}.actions() is a "
                "space: use DPWSolver, whose action progressive widening samples it"
            )

    def _search(self, belief: Any, queries: int, deadline: float | None):
        actions, depth, rng, leaf = self.actions, self.solver.depth, self.rng, self.estimate_leaf
        step = self.problem.step
        is_terminal = self.problem.is_terminal if has_terminal_states(self.problem) else None
        gamma = float(self.problem.discount)
        draw = state_sampler(belief, rng)
        counts = [0] * len(actions)
        means = [0.0] * len(actions)
        clock = time.perf_counter
        done = 0
        while done < queries:
            i = done % len(actions)
            state = draw()
            if is_terminal is None or not is_terminal(state):
                next_state, _, reward = step(state, actions[i], rng)
                value = reward
                if depth > 1 and (is_terminal is None or not is_terminal(next_state)):
                    value += gamma * leaf(next_state, depth - 1, rng)
                counts[i] += 1
                means[i] += (value - means[i]) / counts[i]
            done += 1
            if deadline is not None and clock() > deadline:
                break
        return list(zip(actions, counts, means, strict=True)), done, 1 if any(counts) else 0, {}

    def reset(self) -> None:
        """Nothing to forget: rollout-only planning keeps no state between decisions."""

