"""The T-junction's planners as data: :class:`PlannerRow` (a solver configuration, its leaf estimator inside, and
the stop-line rule), :class:`CourteousRow` (a planner row planning with drivers who react to the ego and a cost of
the braking it imposes on them) and the five configured ones, :data:`PAPER` (POMCP-DPW with the paper's
parameters), :data:`IMPROVED` (the planner beyond the paper), :data:`POMCPOW` (POMCPOW with the improved
configuration), :data:`OCCLUDED` (the improved planner without the collision margin behind buildings) and
:data:`COURTEOUS` (for dense traffic), with their builders :func:`paper_planner`, :func:`improved_planner`,
:func:`pomcpow_planner`, :func:`occluded_planner`, :func:`courteous_planner` and :data:`PLANNER_PRESETS`, the
builders by name.
"""

from __future__ import annotations

from math import inf
from typing import Any

import attrs

import pomdpkit

from ..planning.reaction import DriverReaction
from .baselines import StopLineYield
from .parameters import INLINE, Row
from .rollouts import TTCRolloutEstimator, YieldingRolloutEstimator
from .safety import SafetyCheck


def _optional_margin(instance, attribute, value) -> None:
    if value is not None and not (isinstance(value, int | float) and not isinstance(value, bool) and 0 <= value < inf):
        raise ValueError(
            f"{attribute.name} must be a collision margin in m >= 0 or None (the cell's model's), got {value!r}"
        )


def _optional_threshold(instance, attribute, value) -> None:
    if value is not None and not (isinstance(value, int | float) and not isinstance(value, bool) and 0 < value < inf):
        raise ValueError(
            f"stop_line_threshold must be a time to collision in s > 0 or None (no stop-line rule), got {value!r}"
        )


@attrs.frozen
class PlannerRow(Row):
    """A planner as data: ``solver``, a solver configuration (``make_solver``'s value) whose ``rollout`` is a
    leaf estimator not yet bound to a problem, and ``stop_line_threshold`` (s), the TTC gap check of
    :class:`StopLineYield` around the planner (None: none), ``safety_check``, whether the planner's action goes
    through :class:`SafetyCheck` (an action that collides on every noise-free continuation is replaced), and
    ``occluded_collision_margin`` (m), the collision margin the row plans with where the cell's model has buildings
    (its ``occlusion`` is not ``none``; None: the model's margin everywhere). Its settings are the solver's
    parameters (its seed aside), ``rollout`` (the estimator's parameters), ``stop_line_threshold``,
    ``safety_check`` and ``occluded_collision_margin`` (see ``parameters.py``)."""

    per_episode = ("seed", "rng")  # from each episode's seed

    solver: Any = attrs.field(metadata=INLINE)
    stop_line_threshold: float | None = attrs.field(default=None, validator=_optional_threshold)
    safety_check: bool = attrs.field(default=False, validator=attrs.validators.instance_of(bool))
    occluded_collision_margin: float | None = attrs.field(default=None, validator=_optional_margin)

    def planning_model(self, problem):
        """``problem`` (a ``TJunction``, the cell's model) as this row plans in it: with
        ``occluded_collision_margin`` where it has buildings."""
        if self.occluded_collision_margin is None or problem.occlusion == "none":
            return problem
        return attrs.evolve(problem, collision_margin=float(self.occluded_collision_margin))

    def record(self, problem) -> dict[str, Any]:
        """The row's parameters with ``backend`` as the planner on ``problem`` runs it ("numba" or "python", what
        "auto" resolves to: the backends draw different random streams). ``occluded_collision_margin`` is left out
        when None (the cell's model's margin, recorded with the model), so results files written before it
        existed still resume."""
        parameters = self.parameters()
        if self.occluded_collision_margin is None:
            del parameters["occluded_collision_margin"]
        problem = self.planning_model(problem)
        return {**parameters, "backend": self.bound(problem).backend_for(problem)}

    def bound(self, problem, seed: int | None = None):
        """The solver configuration for ``problem``: its rollout bound to it, its seed ``seed``."""
        rollout = self.solver.rollout
        bind = getattr(rollout, "bind", None)
        return attrs.evolve(self.solver, rollout=bind(problem) if bind else rollout, seed=seed)

    def build(self, problem, seed: int | None = None):
        """The planner (a ``pomdpkit.Policy``) for ``problem``, seeded with ``seed``, planning in
        :meth:`planning_model` of ``problem`` (the belief is ``problem``'s updater's)."""
        problem = self.planning_model(problem)
        planner = self.bound(problem, seed).solve(problem)
        if self.safety_check:
            planner = SafetyCheck(planner, problem)
        if self.stop_line_threshold is None:
            return planner
        return StopLineYield(planner, problem, self.stop_line_threshold)


@attrs.frozen
class CourteousRow(PlannerRow):
    """A :class:`PlannerRow` that plans in the cell's model with drivers who react to the ego (``reaction``, the
    IDM of ``planning/reaction.py``) and a reward of -``imposed_braking`` per m/s^2 of deceleration beyond
    ``comfortable_braking`` (m/s^2) that the ego makes a car need, per car and second (``reward.Reward``'s
    fields). Its settings are a planner row's, those three and ``reaction.NAME``."""

    reaction: DriverReaction = attrs.field(factory=DriverReaction,
                                           validator=attrs.validators.instance_of(DriverReaction))
    imposed_braking: float = attrs.field(default=100.0, validator=attrs.validators.ge(0))
    comfortable_braking: float = attrs.field(default=2.5, validator=attrs.validators.ge(0))

    def planning_model(self, problem):
        """``problem`` (a ``TJunction``) with this row's reacting drivers and cost of imposed braking (and a
        planner row's margin behind buildings); the planner's belief is ``problem``'s: the same IMM."""
        problem = super().planning_model(problem)
        reward = attrs.evolve(problem.reward_model, imposed_braking=self.imposed_braking,
                              comfortable_braking=self.comfortable_braking)
        return attrs.evolve(problem, reaction=self.reaction, reward_model=reward)


PAPER = PlannerRow(
    pomdpkit.make_solver(
        "pomcp-dpw",
        depth=15,
        exploration_constant=20.0,
        tree_queries=2000,
        rollout=TTCRolloutEstimator(),
        k_observation=4.0,
        alpha_observation=0.2,
    )
)
"""POMCP-DPW with the paper's parameters (Table II) and the compiled TTC rollout; the experiments' ``pomcp`` row."""

IMPROVED = PAPER.with_settings({"depth": 40, "rollout": YieldingRolloutEstimator(), "stop_line_threshold": 4.5,
                                "safety_check": True}, "IMPROVED")
"""POMCP-DPW beyond the paper (issue 6): the paper's planner (Table II's k, alpha, c, 2000 queries) with

- the yielding rollout and its free-road tail as the leaf value (``YieldingRolloutEstimator``): the goal,
  35 m away on the left turn, lies beyond the paper's 15 steps from rest, so without the tail every action
  had the same value and ties decided;
- depth 40, so that every simulation ends in the tail (the search stops at depth without a leaf value);
- the stop-line yield rule (:class:`StopLineYield`, 4.5 s);
- the safety check of its action (:class:`SafetyCheck`, issue 16): with c = 20 each alternative root action gets
  about one simulation, and one noisy simulation made it pick braking in the lane of a car about to hit it.

The experiments' ``pomcp-improved`` row; its measured results against TTC and :data:`PAPER` are in the README
(Reproducing the paper)."""

POMCPOW = PlannerRow(
    pomdpkit.make_solver(
        "pomcpow", depth=40, exploration_constant=20.0, tree_queries=2000, rollout=YieldingRolloutEstimator()
    ),
    stop_line_threshold=4.5,
)
"""POMCPOW with the improved planner's configuration (yielding rollout and free-road tail, depth 40, c 20, 2000
queries, the stop-line rule) and POMCPOW's observation widening (k 5, alpha 1/15): observation nodes hold weighted
beliefs (the compiled model's observe and observation log-likelihood kernels; the exact heading is left out of the
weights). The experiments' ``pomcpow`` row."""


OCCLUDED = IMPROVED.with_settings({"occluded_collision_margin": 0.0}, "OCCLUDED")
"""The improved planner without the planning model's collision margin behind buildings (issue 16): there the 0.5 m
margin made it wait for a car standing for it at the near lane (README, Occluded views); at the open junction it
is :data:`IMPROVED`. The experiments' ``pomcp-occluded`` row."""


COURTEOUS = CourteousRow(IMPROVED.solver, stop_line_threshold=None)
"""For dense traffic (issue 16): the improved planner's search (depth 40, yielding rollout and free-road tail, 2000
queries) in a model whose drivers brake for an ego in their way, without the stop-line rule, at a cost of 100 per
m/s^2 and second of the braking it makes a car need beyond 2.5 m/s^2 (below that, free): it enters a gap that the
approaching drivers close by braking at most about 2.5 m/s^2, instead of waiting for a gap whose TTC exceeds 4.5 s
(the improved planner) or forcing its way in (the paper's). The values were picked on 10 episodes at density 0.9
(README, Dense traffic). The experiments' ``courteous`` row."""


def paper_planner(problem, seed: int | None = None, **settings: Any):
    """The :data:`PAPER` planner for ``problem``; keywords set any of its settings (a POMCP-DPW parameter,
    ``rollout`` as an estimator or a mapping of its parameters, ``stop_line_threshold``)."""
    return PAPER.with_settings(settings, "paper_planner").build(problem, seed)


def improved_planner(problem, seed: int | None = None, **settings: Any):
    """The :data:`IMPROVED` planner for ``problem``; keywords set any of its settings (``stop_line_threshold=None``
    drops the stop-line rule)."""
    return IMPROVED.with_settings(settings, "improved_planner").build(problem, seed)


def pomcpow_planner(problem, seed: int | None = None, **settings: Any):
    """The :data:`POMCPOW` planner for ``problem``; keywords set any of its settings (any POMCPOW parameter)."""
    return POMCPOW.with_settings(settings, "pomcpow_planner").build(problem, seed)


def occluded_planner(problem, seed: int | None = None, **settings: Any):
    """The :data:`OCCLUDED` planner for ``problem``; keywords set any of its settings."""
    return OCCLUDED.with_settings(settings, "occluded_planner").build(problem, seed)


def courteous_planner(problem, seed: int | None = None, **settings: Any):
    """The :data:`COURTEOUS` planner for ``problem``; keywords set any of its settings (``imposed_braking``,
    ``reaction`` as a ``DriverReaction`` or a mapping of its fields, any of the improved planner's)."""
    return COURTEOUS.with_settings(settings, "courteous_planner").build(problem, seed)


PLANNER_PRESETS = {"paper": paper_planner, "improved": improved_planner, "pomcpow": pomcpow_planner,
                   "occluded": occluded_planner, "courteous": courteous_planner}
"""The planners' builders by name: ``builder(problem, seed, **settings)``."""
