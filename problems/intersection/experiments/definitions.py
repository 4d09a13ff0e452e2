"""The seed paper's experiments on the T-junction, run in SUMO: definitions, the episode, running, reporting.

Each :class:`Experiment` is a list of cells (a table cell or a sweep point: policy, turn, density and the swept
parameter) and a number of episodes per cell (the paper: 1000). :func:`run_experiment` runs the episodes that
``DIR/NAME.jsonl`` does not hold yet on an executor and appends each record as it finishes (the core's episode
runner, ``pomdpkit.experiment.runner``), then :func:`write_report` writes ``DIR/NAME.md`` and the PNG figures.

- ``tables``: Tables II and III: right and left turns at density 0.2; POMCP-DPW with the paper's parameters
  (``pomcp``), the improved planner (``pomcp-improved``), POMCPOW (``pomcpow``), the courteous planner for dense
  traffic (``courteous``), TTC (4.5 s) and random.
- ``threshold``: Fig. 5: the TTC policy's metrics against its threshold, 0.1..5.0 s, right turn, density 0.2.
- ``tradeoff``: Fig. 6: collision rate against time to cross as POMCP's action cost and TTC's threshold vary.
- ``density``: Fig. 7: the four planners (pomcp, pomcp-improved, pomcpow, courteous) and TTC over densities 0.1..0.9,
  right turn (as the paper) and left turn; the right turn's cells and seeds come first, so a results file of the
  right turn alone is extended by the left turn's cells.
- ``fidelity``: the planning model's position-prediction error against SUMO by horizon (``fidelity.py``).
- ``occlusion``: TTC, the improved planner and POMCPOW behind the ``corners`` buildings and at the open junction
  (``none``), and the improved planner without the collision margin (``pomcp-occluded``) behind the buildings
  (at the open junction it is ``pomcp-improved``), both turns, density 0.2, on the same traffic: a cell's
  ``occlusion`` sets the planning model's and the SUMO world's (TTC sees only the visible cars; the planners plan
  with phantom cars where the view is hidden).

Seeds: episode i of a cell uses ``derive_seed(seed, "turn=..,density=..", i)``: every policy and parameter value
meets the same traffic in episode i (common random numbers), whatever the workers. The TTC rule's cells that
differ only in threshold therefore often play the same episode: such a group runs in one call
(:func:`run_threshold_group`), which simulates each distinct episode once (the threshold sweep's 50000 records
from a few thousand episodes) and writes the records that running each would.

The policies and their settings are the rows of ``rows.py``; the results file's configuration binds every
parameter of every policy of the experiment (:func:`effective_settings`).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs

import pomdpkit
from pomdpkit.experiment.results import plain_config
from pomdpkit.experiment.reuse import EpisodeStore
from pomdpkit.experiment.runner import Together, plan_tasks, run_into_file, task_check

from ..reward import Reward
from ..sumo.traffic import CALM
from . import paper
from .episodes import make_env, make_problem, run_task, run_threshold_group, threshold_group
from .rows import PLANNER_ROWS, POLICIES, ROWS, SETTINGS_GROUPS, configured_row


def _grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    n = round((stop - start) / step)
    return tuple(round(start + i * step, 10) for i in range(n + 1))


THRESHOLDS = _grid(0.1, 5.0, 0.1)
"""TTC thresholds of Figs. 5 and 6 (s)."""
ACTION_COSTS = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 75.0, 100.0, 150.0,
                200.0, 300.0, 500.0, 1000.0)
"""POMCP action costs of Fig. 6 (the paper shows 20 points without their costs; these span slow to reckless)."""
DENSITIES = _grid(0.1, 0.9, 0.1)
"""Traffic densities of Fig. 7 (vehicles per second, both directions together)."""
OCCLUSIONS = ("none", "corners")
"""The building layouts of the occlusion experiment (``geometry.OCCLUSION_LAYOUTS``)."""
TABLE_POLICIES = tuple(p for p in POLICIES if p != "pomcp-occluded")
"""The policies of Tables II and III: every row but ``pomcp-occluded``, which is ``pomcp-improved`` at the open
junction."""


@attrs.frozen
class Experiment:
    """One experiment: its cells, the metrics it reports, episodes per cell, the parameters that pick the
    traffic (``seed_by``: cells agreeing on them share their episodes' seeds) and ``all_cells``, the cells before
    a selection (:func:`select_cells`): the configuration covers all of them, so that a selection and the whole
    experiment share one results file."""

    name: str
    description: str
    cells: tuple = attrs.field(converter=tuple)
    metrics: tuple = paper.METRICS
    episodes: int = 1000
    seed_by: tuple = ("turn", "density")
    all_cells: tuple = attrs.field(default=attrs.Factory(lambda self: self.cells, takes_self=True), converter=tuple)

    @property
    def policies(self) -> tuple[str, ...]:
        """The policies of all its cells, in order of appearance."""
        return tuple(dict.fromkeys(c["policy"] for c in self.all_cells if "policy" in c))


def _cell(policy: str, turn: str = "right", density: float = 0.2, **swept: Any) -> dict:
    if policy == "ttc":
        swept.setdefault("threshold", paper.TTC_THRESHOLD)
    return {"policy": policy, "turn": turn, "density": density, **swept}


EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (
    Experiment("tables", "Tables II and III: POMCP-DPW (the paper's planner, pomcp, the improved one, "
               "pomcp-improved, and the courteous one, courteous), POMCPOW (pomcpow), TTC (4.5 s) and random, right "
               "and left turns, density 0.2",
               [_cell(p, turn) for turn in ("right", "left") for p in TABLE_POLICIES]),
    Experiment("threshold", "Fig. 5: TTC metrics against the threshold (0.1-5.0 s), right turn, density 0.2",
               [_cell("ttc", threshold=t) for t in THRESHOLDS],
               metrics=("collision_rate", "time_to_cross", "braking_time", "waiting_time")),
    Experiment("tradeoff", "Fig. 6: collision rate vs time to cross, POMCP action cost and TTC threshold varied",
               [_cell("ttc", threshold=t) for t in THRESHOLDS]
               + [_cell("pomcp", action_cost=c) for c in ACTION_COSTS],
               metrics=("time_to_cross", "collision_rate", "success_rate")),
    Experiment("density", "Fig. 7: POMCP-DPW (pomcp, pomcp-improved, courteous), POMCPOW (pomcpow) and TTC over "
               "traffic densities 0.1-0.9, right turn (the paper's) and left turn (--only turn=left)",
               [_cell(p, turn, d) for turn in ("right", "left") for d in DENSITIES
                for p in ("pomcp", "pomcp-improved", "pomcpow", "courteous", "ttc")],
               metrics=("success_rate", "time_to_cross", "braking_time", "waiting_time")),
    Experiment("fidelity", "Prediction error of the planning model against SUMO by horizon (paper: 2.15 m at "
               "10 steps), the ego waiting or crossing by TTC", [{"ego": "wait", "turn": "right", "density": 0.2},
                                                                 _cell("ttc", ego="ttc")], metrics=(), episodes=20),
    Experiment("occlusion", "Buildings at the corners (occlusion=corners) against the open junction (none) on the "
               "same traffic: TTC (sees only visible cars), pomcp-improved and pomcpow (phantom cars where hidden, "
               "creeping to look), and pomcp-occluded (pomcp-improved without the collision margin) behind the "
               "buildings, both turns, density 0.2",
               [_cell(p, turn, occlusion=o) for turn in ("right", "left") for o in OCCLUSIONS
                for p in ("ttc", "pomcp-improved", "pomcpow", "pomcp-occluded")
                if o != "none" or p != "pomcp-occluded"],
               metrics=("collision_rate", "success_rate", "timeout_rate", "time_to_cross", "braking_time")),
)}


def select_cells(experiment: Experiment, only: Mapping[str, Any]) -> Experiment:
    """The experiment restricted to the cells whose parameters equal ``only``'s (e.g. ``{"policy": "ttc"}``; a list
    of values: any of them, e.g. ``{"policy": ["ttc", "pomcp"]}``)."""
    unknown = sorted(set(only) - {k for cell in experiment.cells for k in cell})
    if unknown:
        known = sorted({k for cell in experiment.cells for k in cell})
        raise ValueError(f"{experiment.name} has no cell parameter {unknown}; its parameters are {known}")
    wanted = {k: v if isinstance(v, list) else [v] for k, v in only.items()}
    cells = [c for c in experiment.cells if all(k in c and c[k] in values for k, values in wanted.items())]
    if not cells:
        raise ValueError(f"no cell of {experiment.name} has {dict(only)}")
    return attrs.evolve(experiment, cells=cells)


LATER_ROWS = ("pomcp-occluded",)
"""Rows added after results files were written: an experiment that does not run one and has no settings for it
leaves its empty group out of the configuration, so that those files still resume."""

CELL_SETTINGS = {"problem": ("turn",), "env": ("turn", "density")}
"""The settings of the planning model and the SUMO world that come from each cell (its turn and density), hence
not from ``--set``."""


class SettingsError(ValueError):
    """A ``--set`` override that the planning model, the planner or the SUMO world rejects, or that would change
    nothing."""


def experiment_config(experiment: Experiment, seed: int, overrides: Mapping[str, Mapping[str, Any]]) -> dict:
    """The configuration a results file is bound to: what decides the records besides each cell's parameters.

    ``overrides`` maps the settings groups (``SETTINGS_GROUPS``: ``planner`` for every planner row, a row's name
    for that row, ``problem`` for the planning model, ``env`` for the SUMO world) to their settings;
    ``effective`` holds every resulting setting (see :func:`effective_settings`), so that a changed default is
    caught too. Episodes per cell, workers, the output directory and a selection of cells are not part of it: a
    run may be extended with more episodes or cells, or resumed on other workers.
    """
    unknown = set(overrides) - set(SETTINGS_GROUPS)
    if unknown:
        raise SettingsError(f"unknown settings groups {sorted(unknown)}: use "
                            + ", ".join(f"{g}.*" for g in SETTINGS_GROUPS))
    unused = [g for g in ROWS if overrides.get(g) and g not in experiment.policies]
    if overrides.get("planner") and not any(p in PLANNER_ROWS for p in experiment.policies):
        unused.append("planner")
    if unused:
        raise SettingsError(f"the {', '.join(g + '.*' for g in unused)} settings would change nothing: "
                            f"{experiment.name} runs the policies {', '.join(experiment.policies) or '(none)'}")
    cell_settings = {**CELL_SETTINGS, **{p: ROWS[p].per_cell for p in experiment.policies}}
    if any("occlusion" in c for c in experiment.all_cells):
        cell_settings.update({g: (*cell_settings[g], "occlusion") for g in ("problem", "env")})
    for group, names in cell_settings.items():
        clash = sorted(set(overrides.get(group, {})) & set(names))
        if clash:
            values = {k: sorted({c[k] for c in experiment.all_cells if k in c}) for k in clash}
            listed = "; ".join(f"{k} {', '.join(map(str, v))}" for k, v in values.items())
            raise SettingsError(f"--set {', '.join(f'{group}.{k}' for k in clash)}: each cell of {experiment.name} "
                                f"sets its own {' and '.join(clash)} ({listed}); pick cells with --only "
                                f"{clash[0]}=VALUE, or run one episode elsewhere with pomdpkit intersection "
                                f"--{clash[0].replace('_', '-')} VALUE")
    groups = {group: dict(sorted(overrides.get(group, {}).items())) for group in SETTINGS_GROUPS
              if group not in LATER_ROWS or overrides.get(group) or group in experiment.policies}
    return {"experiment": experiment.name, "seed": int(seed), **groups,
            "effective": effective_settings(experiment, groups)}


# --- running and reporting --------------------------------------------------------------------------------
def effective_settings(experiment: Experiment, overrides: Mapping[str, Mapping[str, Any]]) -> dict:
    """Every setting the episodes run with, as JSON: the planning model, the SUMO world and, under each policy's
    name, every parameter of its row (``rows.configured_row``, ``row.record``: for a planner all its solver's
    parameters, its rollout's and its stop-line threshold; for TTC its consecutive checks and IDM), from the first
    cell of each policy of ``experiment.all_cells`` with the overrides applied. The cells then set their own turn,
    density, threshold or action cost (recorded with each episode), so those are left out.

    Configuring the rows here also makes a bad override fail at once, as a :class:`SettingsError` with its own
    message, instead of in every worker.
    """
    occluded_cells = any("occlusion" in c for c in experiment.all_cells)
    per_cell = {"turn", "density", "threshold", "seed"} | ({"occlusion"} if occluded_cells else set())
    settings: dict[str, Any] = {}
    for params in {c.get("policy"): c for c in experiment.all_cells}.values():
        try:
            problem = make_problem(params, overrides.get("problem", {}))
            settings.setdefault("problem", _problem_settings(problem, per_cell | {"reward_model"}, occluded_cells))
            settings.setdefault("env", _env_settings(make_env(params, overrides.get("env", {})).config, per_cell))
            if "policy" in params:
                settings[params["policy"]] = _without(configured_row(params, overrides).record(problem), per_cell)
        except (TypeError, ValueError, KeyError) as error:
            raise SettingsError(f"{type(error).__name__}: {error}") from error
    if any("action_cost" not in c for c in experiment.all_cells):
        settings["problem"]["reward_model"] = plain_config(Reward())  # Table I, unless a cell sets its cost
    return settings


def _env_settings(config: Any, per_cell: set) -> dict:
    """The SUMO world's settings as JSON; the ``calm`` traffic (the default) and the open junction (``occlusion``
    none) are left out, as they run exactly the episodes of the results files written before traffic populations
    and buildings existed, which they thus still resume."""
    settings = _without(plain_config(config), per_cell)
    if config.traffic == CALM:
        del settings["traffic"]
    if settings.get("occlusion") == "none":
        del settings["occlusion"]
    return settings


PHANTOM_SETTINGS = ("occlusion", "phantom_speed", "phantom_position_std")


def _problem_settings(problem: Any, per_cell: set, occluded_cells: bool) -> dict:
    """The planning model's settings as JSON; at the open junction (``occlusion`` none, and no cell with buildings)
    its buildings' and phantoms' settings are left out: they change nothing there, so the results files written
    before they existed still resume; so is ``drop_departed_cars`` when False (the default, the model before it)."""
    settings = _without(plain_config(problem), per_cell)
    if problem.occlusion == "none" and not occluded_cells:
        settings = _without(settings, set(PHANTOM_SETTINGS))
    if not problem.drop_departed_cars:
        settings = _without(settings, {"drop_departed_cars"})
    return settings


def _without(config: dict, keys: set) -> dict:
    return {k: v for k, v in config.items() if k not in keys}


def results_path(out: str | os.PathLike, experiment: Experiment) -> Path:
    return Path(out) / f"{experiment.name}.jsonl"


def run_experiment(experiment: Experiment, episodes: int, out: str | os.PathLike, executor: Any, seed: int = 0,
                   overrides: Mapping[str, Mapping[str, Any]] | None = None, progress: bool | None = None,
                   notify: Callable[[str], None] = print, episode: Callable | None = None,
                   reuse: EpisodeStore | None = None) -> list[dict]:
    """Run the missing episodes of ``experiment`` (``episodes`` per cell) into ``out/NAME.jsonl``; return all
    records. ``notify`` receives the results file's notes (resuming, a dropped truncated line). ``episode``
    replaces the SUMO episode function ``(settings, task) -> metrics`` (for tests); it must be picklable.
    ``reuse`` (an :class:`EpisodeStore` of ``identity.episode_identity``) holds episodes of other results files: a
    missing episode found there is copied into the file instead of run."""
    config = experiment_config(experiment, seed, overrides or {})
    tasks = plan_tasks(experiment.cells, episodes, seed, seed_by=experiment.seed_by)
    function = functools.partial(episode or run_task, config)
    shared = episode is None and experiment.name != "fidelity"  # SUMO episodes of the TTC rule
    together = Together(threshold_group, functools.partial(run_threshold_group, config)) if shared else None
    return run_into_file(results_path(out, experiment), config, pomdpkit.__version__, tasks, function, executor,
                         check_record=record_check(experiment), notify=notify, label=experiment.name,
                         progress=progress, known=reuse.known(config) if reuse is not None else None,
                         together=together)


def record_check(experiment: Experiment) -> Callable[[Mapping[str, Any]], str | None]:
    """A results file's ``check_record`` for ``experiment``: a record must be of one of its cells (of
    ``all_cells``), carry that cell's parameters, and have the seed that ``plan_tasks`` gives its episode (so an
    edited episode index or seed is caught)."""
    of_its_cells = task_check(experiment.all_cells, experiment.seed_by, run=experiment.name)

    def check(record: Mapping[str, Any]) -> str | None:
        config = record.get("config", {})
        if config.get("experiment", experiment.name) != experiment.name:
            return f"a record of the experiment {config.get('experiment')!r}, not of {experiment.name}"
        return of_its_cells(record)

    return check


def write_report(experiment: Experiment, records: Sequence[Mapping], out: str | os.PathLike) -> list[Path]:
    """Write ``out/NAME.md`` (ours beside the paper's) and the experiment's figures; return the paths."""
    from .plots import plot_experiment
    from .tables import report_markdown

    out = Path(out)
    markdown = out / f"{experiment.name}.md"
    markdown.write_text(report_markdown(experiment, records))
    return [markdown, *plot_experiment(experiment, records, out)]
