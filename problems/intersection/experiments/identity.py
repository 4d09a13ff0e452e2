"""When two cells' episodes are the same: :func:`episode_identity`, the ``identity`` of the core's
:class:`~pomdpkit.experiment.reuse.EpisodeStore` for ``pomdpkit experiment NAME --reuse PATH``.

The paper's experiments share episodes: TTC at 4.5 s on the right turn at density 0.2 is a cell of Tables II-III, a
point of the threshold sweep (Fig. 5) and one of the trade-off's (Fig. 6), whose 50 TTC points are the threshold
sweep's; POMCP-DPW at Table I's action cost is the tables' right-turn cell and the trade-off's point at cost 5. All
of them meet the same traffic in episode i (the seed depends on turn and density only), so their records are equal.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pomdpkit.experiment.results import fingerprint, plain_config

from .episodes import make_env, make_problem
from .rows import SETTINGS_GROUPS, configured_row


def episode_identity(config: Mapping[str, Any], params: Mapping[str, Any]) -> str | None:
    """What decides an episode of the cell ``params`` under a results file's ``config`` besides its seed (the
    ``identity`` of :mod:`pomdpkit.experiment.reuse`): the settings the file records as in effect for the planning
    model, the SUMO world and the cell's policy (as the code that wrote it resolved them), and those of the cell
    itself (its planning model, world and policy with its turn, density, threshold or action cost applied). Not the
    cell's name nor the experiment's: the trade-off's point ``action_cost=5.0`` is the tables' cell with Table I's
    reward, and its TTC points are the threshold sweep's. None for fidelity records (other metrics)."""
    effective = config.get("effective", {})
    policy = params.get("policy")
    if config.get("experiment") == "fidelity" or policy not in effective:
        return None
    settings = {group: config.get(group, {}) for group in SETTINGS_GROUPS}
    problem = make_problem(params, settings["problem"])
    return fingerprint({
        "recorded": {group: effective.get(group) for group in ("problem", "env", policy)},
        "problem": plain_config(problem),
        "env": plain_config(make_env(params, settings["env"]).config),
        "policy": policy,
        "row": configured_row(params, settings).record(problem),
    })
