"""The experiments' rows as data: a cell's ``policy`` names a row of :data:`ROWS`, a frozen attrs value whose class
is the policy's kind and whose fields are its parameters (``policies/parameters.py``):

- ``pomcp``: POMCP-DPW with the paper's parameters (``presets.PAPER``);
- ``pomcp-improved``: the planner beyond the paper (``presets.IMPROVED``);
- ``pomcpow``: POMCPOW with the improved configuration (``presets.POMCPOW``);
- ``pomcp-occluded``: the improved planner without the collision margin behind buildings (``presets.OCCLUDED``);
- ``courteous``: for dense traffic, planning with drivers who react to the ego (``presets.COURTEOUS``);
- ``ttc``: the paper's TTC baseline (:class:`TTCRow`), with the cell's threshold;
- ``random``: uniformly random accelerations (:class:`RandomRow`).

Settings, ``--set GROUP.KEY=VALUE``: ``planner.KEY`` applies to every planner row, ``ROW.KEY`` to that row only (and
wins over ``planner.KEY``). KEY is any setting of the row: for a planner a parameter of its solver (``tree_queries``,
``depth``, ...), ``stop_line_threshold`` (None: no stop-line rule), ``safety_check`` (False: no replacing of a
doomed action, ``safety.SafetyCheck``), ``occluded_collision_margin`` (m, the margin it plans with where the cell has
buildings; None: the planning model's, ``problem.collision_margin``) or ``rollout.NAME``, a parameter of its leaf
estimator (the paper's TTC rollout: ``threshold`` and the IDM's; the yielding rollout: the ``YieldingParameters``
fields and ``rollout_steps``); for TTC ``consecutive_checks`` or an IDM parameter. A bad KEY is refused naming the
valid ones. In Python the settings are nested: ``{"pomcp-improved": {"rollout": {"lookahead": 40}}}``.

:func:`configured_row` turns a cell and the settings into its row in one pass; ``row.build(problem, seed)`` builds
the policy once, and ``row.record(problem)`` lists every parameter that decides its actions under the names the
settings use, for the results file's configuration (``pomcp-improved.rollout.lookahead`` is set by ``--set
pomcp-improved.rollout.lookahead=40`` and recorded as ``effective.pomcp-improved.rollout.lookahead``), so that
changing any of them, by a setting or by a new default in the code, makes the same command refuse an old file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import attrs

from ..policies.baselines import IDMParameters, RandomTJunctionPolicy, TTCPolicy
from ..policies.parameters import Row
from ..policies.presets import COURTEOUS, IMPROVED, OCCLUDED, PAPER, POMCPOW, PlannerRow


@attrs.frozen
class TTCRow(Row):
    """The paper's TTC baseline (``baselines.TTCPolicy``): ``threshold`` (s, each cell's own),
    ``consecutive_checks`` and the crossing phase's ``idm``."""

    per_cell = ("threshold",)

    threshold: float = attrs.field(default=4.5, validator=[attrs.validators.gt(0), attrs.validators.lt(math.inf)])
    consecutive_checks: int = attrs.field(default=2, validator=attrs.validators.ge(1))
    idm: IDMParameters = attrs.field(default=IDMParameters(), validator=attrs.validators.instance_of(IDMParameters))

    def build(self, problem, seed: int | None = None) -> TTCPolicy:
        """The TTC policy on ``problem`` (deterministic: ``seed`` is unused)."""
        return TTCPolicy(problem, threshold=self.threshold, consecutive_checks=self.consecutive_checks, idm=self.idm)


@attrs.frozen
class RandomRow(Row):
    """Uniformly random accelerations (``baselines.RandomTJunctionPolicy``); no parameters."""

    def build(self, problem, seed: int | None = None) -> RandomTJunctionPolicy:
        """The random policy on ``problem``, drawing from a Generator seeded with ``seed``."""
        return RandomTJunctionPolicy(problem, seed)


ROWS: dict[str, Row] = {
    "pomcp": PAPER,
    "pomcp-improved": IMPROVED,
    "pomcpow": POMCPOW,
    "pomcp-occluded": OCCLUDED,
    "courteous": COURTEOUS,
    "ttc": TTCRow(),
    "random": RandomRow(),
}
"""The experiments' policies by name, with their default parameters."""
POLICIES = tuple(ROWS)
PLANNER_ROWS = tuple(name for name, row in ROWS.items() if isinstance(row, PlannerRow))
"""The rows the ``planner.*`` settings apply to."""
SETTINGS_GROUPS = ("planner", *ROWS, "problem", "env")
"""The ``--set GROUP.KEY=VALUE`` groups: every planner row, one row, the planning model, the SUMO world."""


def configured_row(params: Mapping[str, Any], settings: Mapping[str, Mapping[str, Any]]) -> Row:
    """The row of the cell ``params`` (its ``policy``, and its own parameters of the row, as TTC's ``threshold``)
    with ``settings`` (groups of :data:`SETTINGS_GROUPS` to their ``{KEY: value}``; the row groups are read)."""
    policy = params["policy"]
    row = ROWS.get(policy)
    if row is None:
        raise ValueError(f"unknown policy {policy!r}; choose one of {', '.join(POLICIES)}")
    if policy in PLANNER_ROWS:
        try:
            row = row.with_settings(settings.get("planner", {}), "planner")
        except ValueError as error:
            raise ValueError(
                f"{error}, in the {policy} row: planner.* applies to every planner row; scope the "
                "setting to the rows that have it with --set ROW.KEY=VALUE"
            ) from None
    row = row.with_settings(settings.get(policy, {}), policy)
    return row.with_settings({k: v for k, v in params.items() if k in row.per_cell}, "cell")


def make_policy(params: Mapping[str, Any], problem: Any, settings: Mapping[str, Mapping[str, Any]], seed: int):
    """The cell's policy on ``problem`` (see :func:`configured_row`), seeded with ``seed``."""
    return configured_row(params, settings).build(problem, seed)
