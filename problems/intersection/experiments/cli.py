"""The T-junction's command-line plug-ins: ``pomdpkit experiment NAME ...`` and ``pomdpkit intersection ...``.

``pomdpkit experiment tables --episodes 100 --workers 2 --out results`` runs (or resumes) an experiment of
``definitions.py`` and writes ``results/tables.jsonl``, ``results/tables.md`` and ``results/tables.png``;
``pomdpkit intersection --policy ttc --turn left --seed 3`` runs one SUMO episode and prints it step by step.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import textwrap
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pomdpkit
from pomdpkit.cli import Parser, UsageError, command, integer, number, parse_value
from pomdpkit.experiment.executors import TaskError, make_executor
from pomdpkit.experiment.results import ResultsFileError, read_records
from pomdpkit.experiment.reuse import EpisodeStore, results_files

from ..geometry import OCCLUSION_LAYOUTS
from .definitions import (
    CELL_SETTINGS,
    EXPERIMENTS,
    SettingsError,
    record_check,
    results_path,
    run_experiment,
    select_cells,
)
from .definitions import write_report as write_experiment_report
from .episodes import EPISODE_METRICS, make_env, make_problem
from .identity import episode_identity
from .rows import PLANNER_ROWS, POLICIES, ROWS, SETTINGS_GROUPS, make_policy

SETTINGS_HELP = ("override a setting, GROUP.KEY=VALUE with GROUP planner (every planner row: pomcp, "
                 "pomcp-improved, pomcpow, pomcp-occluded, courteous), a policy's name (that row only, over "
                 "planner.*), problem (the planning model) or env (the SUMO world). A planner KEY is a parameter "
                 "of its solver (POMCP-DPW or POMCPOW), stop_line_threshold (None: no stop-line rule), "
                 "safety_check (False: no replacing of a doomed action), occluded_collision_margin (m, the "
                 "collision margin it plans with where the cell has buildings; None: problem.collision_margin) or "
                 "rollout.NAME, a parameter of the row's rollout (pomcp: threshold, max_acceleration, "
                 "desired_speed, delta; pomcp-improved, pomcpow, pomcp-occluded and courteous: the "
                 "YieldingParameters fields and rollout_steps), and for courteous imposed_braking, "
                 "comfortable_braking and reaction.NAME (the DriverReaction fields); a ttc KEY consecutive_checks "
                 "or idm.NAME. A bad KEY is refused naming the valid ones. E.g. --set planner.tree_queries=500 "
                 "--set pomcp-improved.rollout.lookahead=40 --set env.timeout=30")
POLICIES_HELP = {
    "pomcp": "POMCP-DPW with the paper's parameters (paper_planner)",
    "pomcp-improved": "the planner beyond the paper (improved_planner: yielding rollout with a free-road tail, "
                      "depth 40, stop-line yield rule, safety check of its action); the report adds its paired "
                      "difference in time to cross "
                      "against ttc and pomcp on the same traffic (the paper has no numbers for it)",
    "pomcpow": "POMCPOW with the improved planner's configuration (pomcpow_planner: 2000 queries, yielding rollout, "
               "depth 40, stop-line yield rule; observation nodes hold weighted beliefs); the report adds its "
               "paired difference in time to cross against pomcp-improved and pomcp on the same traffic",
    "pomcp-occluded": "pomcp-improved without the planning model's collision margin behind buildings "
                      "(occluded_planner, occluded_collision_margin 0; at the open junction it is pomcp-improved); "
                      "the report adds its paired difference in time to cross against pomcp-improved and ttc on the "
                      "same traffic",
    "courteous": "for dense traffic (courteous_planner): the improved planner's search in a model whose drivers "
                 "brake for an ego in their way, at a cost per m/s^2 of the braking it imposes beyond a comfortable "
                 "level, without the stop-line rule; the report adds its paired difference in time to cross "
                 "against ttc, pomcp-improved and pomcp on the same traffic",
    "ttc": "the paper's time-to-collision baseline (threshold 4.5 s unless swept)",
    "random": "uniformly random accelerations",
}


def _listing(title: str, entries: dict[str, str]) -> str:
    width = max(len(name) for name in entries) + 2
    lines = [f"{title}:"]
    for name, text in entries.items():
        lines.append(textwrap.fill(text, 100, initial_indent=f"  {name:<{width}}", subsequent_indent=" " * (width + 2),
                                   break_on_hyphens=False))
    return "\n".join(lines)


def parse_only(items: Sequence[str]) -> dict[str, Any]:
    """``["policy=ttc", "turn=left"]`` -> ``{"policy": "ttc", "turn": "left"}`` (values as in parse_settings); a key
    given twice keeps both values, any of which a cell may have: ``["policy=ttc", "policy=pomcp"]`` ->
    ``{"policy": ["ttc", "pomcp"]}``."""
    only: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--only expects KEY=VALUE (e.g. --only policy=ttc), got {item!r}")
        value = parse_value(text)
        if key not in only:
            only[key] = value
        else:
            only[key] = [*only[key], value] if isinstance(only[key], list) else [only[key], value]
    return only


def parse_settings(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``["planner.tree_queries=500", "pomcp.rollout.threshold=4"]`` -> ``{"planner": {"tree_queries": 500},
    "pomcp": {"rollout": {"threshold": 4}}, ...}`` (every group present); values as in
    ``pomdpkit.cli.parse_value``: Python literals where they parse as one (``1e3`` is the integer 1000), strings
    otherwise."""
    settings: dict[str, dict[str, Any]] = {group: {} for group in SETTINGS_GROUPS}
    for item in items:
        key, sep, text = item.partition("=")
        group, dot, name = key.partition(".")
        if not sep or not dot or not name or group not in settings:
            raise UsageError(f"--set expects GROUP.KEY=VALUE with GROUP one of {', '.join(SETTINGS_GROUPS)}, "
                             f"got {item!r}")
        *parents, leaf = name.split(".")
        target = settings[group]
        for part in parents:
            target = target.setdefault(part, {})
            if not isinstance(target, dict):
                raise UsageError(f"--set {item}: {group}.{part} is set to a value already, not a group of settings")
        target[leaf] = parse_value(text)
    return settings


def experiment_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="pomdpkit experiment",
        description="Run (or resume) one of the seed paper's experiments in SUMO; write NAME.jsonl as episodes "
                    "finish, then NAME.md and NAME.png. Interrupt at any time: the same command resumes.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=_listing("experiments", {e.name: e.description for e in EXPERIMENTS.values()}) + "\n\n"
        + _listing("policies (the cells' policy, e.g. --only policy=pomcp-improved)", POLICIES_HELP))
    parser.add_argument("name", choices=sorted(EXPERIMENTS), help="the experiment")
    parser.add_argument("--episodes", type=integer(1), help="episodes per table cell or sweep point (default: "
                        "the paper's 1000; fidelity: 20 SUMO runs)")
    parser.add_argument("--workers", type=integer(0, " (0 runs in this process)"), default=os.cpu_count() or 1,
                        help="worker processes (default: the number of CPUs; 0 runs in this process)")
    parser.add_argument("--out", default="results", help="output directory (default: results)")
    parser.add_argument("--scheduler", help="a Dask scheduler address (tcp://host:8786), or 'local' for a Dask "
                        "cluster on this machine (needs pip install 'pomdpkit[cluster]')")
    parser.add_argument("--seed", type=integer(0), default=0, help="base seed (default 0)")
    parser.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE", help=SETTINGS_HELP)
    parser.add_argument("--only", action="append", default=[], metavar="KEY=VALUE",
                        help="run only the cells with this parameter value, e.g. --only policy=pomcp-improved "
                        "--only turn=left; a KEY given twice, either value (--only policy=ttc --only policy=pomcp); "
                        "the results file is the whole experiment's: a selection adds to it")
    parser.add_argument("--reuse", action="append", default=[], metavar="PATH",
                        help="take the episodes that these results files (NAME.jsonl, or a directory of them) "
                        "already hold instead of running them again: same seed and the same settings of the "
                        "planning model, SUMO world and policy, whatever the experiment or cell name (the trade-off's "
                        "TTC points are the threshold sweep's), written by this version; copied into NAME.jsonl")
    parser.add_argument("--report-only", action="store_true",
                        help="only rewrite NAME.md and NAME.png from the episodes already in NAME.jsonl")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def check_output_directory(out: str | os.PathLike, option: str = "--out") -> None:
    """Raise a UsageError naming the fix unless ``out`` is, or can be created as, a directory this process may
    write to (nothing is created here)."""
    path = Path(out)
    existing = next((p for p in (path, *path.parents) if p.exists()), Path("."))
    if not existing.is_dir():
        what = f"{option} {out} is a file" if existing == path else f"{option} {out}: {existing} is a file"
        raise UsageError(f"{what}, not a directory; choose a directory (it is created if need be)")
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "" if existing == path else f" ({existing} is the nearest folder that exists)"
        raise UsageError(f"{option} {out}: no permission to write there{where}; choose a directory you may write to")


def check_output_file(path: str | os.PathLike, option: str, suffix: str = "") -> None:
    """Raise a UsageError naming the fix unless the file ``path`` can be written: its folder exists, is a folder
    and is writable, and ``path`` is not a folder (``suffix``: the file kind, for the example name)."""
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        raise UsageError(f"{option} {path} is a folder; give a file name, e.g. {path / ('episode' + suffix)}")
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{option} {path}: {folder} is a file, not a folder; choose another path")
    if not folder.is_dir():
        raise UsageError(f"{option} {path}: the folder {folder} does not exist; create it first (mkdir -p {folder}) "
                         "or choose another path")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path}: no permission to write in {folder}; choose a folder you may write to")


@command
def experiment_command(argv: list[str]) -> int:
    """``pomdpkit experiment NAME [--episodes N] [--workers W] [--out DIR] [--scheduler ADDRESS] [--seed K]``.

    Bad input (an unknown setting, an unusable ``--out``, a results file that cannot be resumed) is one line
    ``error: ...`` and exit status 2, before any episode runs."""
    args = experiment_parser().parse_args(argv)
    experiment = EXPERIMENTS[args.name]
    if args.only:
        try:
            experiment = select_cells(experiment, parse_only(args.only))
        except ValueError as error:
            raise UsageError(f"--only: {error}") from None
    episodes = args.episodes if args.episodes is not None else experiment.episodes
    path = results_path(args.out, experiment)
    try:
        if args.report_only:
            if not path.exists():
                raise UsageError(f"{path} does not exist: run the experiment first (without --report-only)")
            records = read_records(path, check_record=record_check(EXPERIMENTS[args.name]))
        else:
            check_output_directory(args.out)
            settings = parse_settings(args.set)
            try:
                executor = make_executor(args.workers, args.scheduler)
            except (ImportError, ConnectionError, ValueError) as error:
                raise UsageError(f"--scheduler {args.scheduler}: {error}") from None
            reuse = _episode_store(args.reuse, path)
            print(f"{experiment.name}: {len(experiment.cells)} cells x {episodes} episodes -> {path}")
            with executor:
                records = run_experiment(experiment, episodes, args.out, executor, args.seed, settings,
                                         progress=False if args.no_progress else None,
                                         notify=lambda note: print(note, file=sys.stderr), reuse=reuse)
            for source, count in (reuse.taken.items() if reuse is not None else ()):
                print(f"took {count} episodes from {source} (--reuse)")
    except (ResultsFileError, SettingsError) as error:
        raise UsageError(str(error)) from None
    except TaskError as error:
        traceback.print_exception(error.__cause__, file=sys.stderr)
        print(f"error: {error}\nevery episode finished before is saved in {path}; once fixed, the same command "
              "resumes", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"\ninterrupted: every finished episode is saved in {path}; run the same command to resume",
              file=sys.stderr)
        return 130
    for written in write_experiment_report(experiment, records, args.out):
        print(f"wrote {written}")
    report = path.with_suffix(".md").read_text()
    print(report.split("<details>")[0].rstrip())  # the configuration block stays in the file
    print(f"\n(full configuration in {path.with_suffix('.md')})")
    return 0


def _episode_store(paths: Sequence[str], target: Path) -> EpisodeStore | None:
    """The episodes of the ``--reuse`` results files, ``target`` (the run's own file) left out."""
    if not paths:
        return None
    try:
        files = results_files(paths)
    except ValueError as error:
        raise UsageError(f"--reuse: {error}") from None
    store = EpisodeStore(episode_identity, pomdpkit.__version__)
    for file in files:
        if file.resolve() != target.resolve():
            store.add(file)
    return store


# --- one episode, step by step ------------------------------------------------------------------------------
def episode_parser() -> argparse.ArgumentParser:
    from ..sumo.env import MAX_DENSITY

    parser = Parser(prog="pomdpkit intersection",
                    description="Run one T-junction episode in SUMO and print it step by step.")
    parser.add_argument("--policy", choices=POLICIES, default="pomcp",
                        help="default: pomcp (POMCP-DPW, the paper's parameters); pomcp-improved: the improved "
                        "planner; pomcpow: POMCPOW with the improved configuration; courteous: the planner for dense "
                        "traffic")
    parser.add_argument("--turn", choices=("left", "right"), default="left", help="default: left")
    parser.add_argument("--density", type=number(0, MAX_DENSITY, " vehicles per second"), default=0.2,
                        help=f"vehicles per second, both directions together, 0..{MAX_DENSITY:g} (default 0.2)")
    parser.add_argument("--occlusion", choices=tuple(OCCLUSION_LAYOUTS), default="none",
                        help="buildings hiding the main road, for the SUMO world and the planning model alike "
                        "(default none: the open junction)")
    parser.add_argument("--threshold", type=number(0, unit=" s", low_open=True),
                        help="TTC threshold in s, for --policy ttc (default 4.5)")
    parser.add_argument("--action-cost", type=number(0.03, unit="", low_open=True),
                        help="the planners' action cost, for --policy pomcp, pomcp-improved, pomcpow or courteous "
                        "(default: Table I's, 5)")
    parser.add_argument("--seed", type=integer(0), default=0, help="episode seed (default 0)")
    parser.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE", help=SETTINGS_HELP)
    parser.add_argument("--export", metavar="PATH.json", help="save the episode export (with the beliefs)")
    parser.add_argument("--html", metavar="PATH.html", help="write the episode viewer: one self-contained HTML file "
                        "playing the scene back with each car's belief, the action and the Q values per step")
    parser.add_argument("--gif", metavar="PATH.gif", help="render the episode as an animated GIF (needs the plot "
                        "extra: pip install 'pomdpkit[plot]')")
    return parser


def _format_step(t: int, observation: Any, action: float, reward: float, info: dict) -> str:
    ego = observation.ego
    line = (f"{t:4d}  t={observation.time:6.2f} s  a={action:+.0f}  s={ego.s:6.2f} m  v={ego.v:5.2f} m/s  "
            f"cars={len(observation.ids):2d}  r={reward:8.2f}")
    if "ttc" in info:
        line += f"  min TTC={info['ttc']:6.2f} s"
    if "queries" in info:
        line += f"  queries={info['queries']}"
    if "search_time" in info:
        line += f"  search={info['search_time'] * 1000:.0f} ms"
    if info.get("creeping"):
        line += f"  creeping (phantom TTC={info['phantom_ttc']:5.2f} s)"
    return line


OPTIONS_OF_CELL_SETTINGS = {"turn": "--turn", "density": "--density", "threshold": "--threshold",
                            "occlusion": "--occlusion"}


def _episode_settings(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """The ``--set`` settings of one episode, refusing those that would change nothing or that an option sets."""
    settings = parse_settings(args.set)
    read = {"planner", args.policy} if args.policy in PLANNER_ROWS else {args.policy}
    unused = [g for g in ("planner", *ROWS) if settings[g] and g not in read]
    if unused:
        raise UsageError(f"the {', '.join(g + '.*' for g in unused)} settings would change nothing for the "
                         f"{args.policy} policy")
    cell_settings = {**CELL_SETTINGS, args.policy: ROWS[args.policy].per_cell}
    cell_settings.update({g: (*cell_settings[g], "occlusion") for g in ("problem", "env")})
    for group, names in cell_settings.items():
        for name in names:
            if name in settings[group]:
                option = OPTIONS_OF_CELL_SETTINGS[name]
                raise UsageError(f"--set {group}.{name}: use the option {option} instead")
    if args.threshold is not None and args.policy != "ttc":
        raise UsageError(f"--threshold is the TTC policy's and would change nothing for the {args.policy} policy; "
                         "use --policy ttc, or drop --threshold")
    if args.action_cost is not None and args.policy not in PLANNER_ROWS:
        raise UsageError(f"--action-cost is the planners' and would change nothing for the {args.policy} policy; "
                         f"use --policy {' or '.join(PLANNER_ROWS)}, or drop --action-cost")
    if args.export:
        check_output_file(args.export, "--export", ".json")
    if args.html:
        check_output_file(args.html, "--html", ".html")
    if args.gif:
        check_output_file(args.gif, "--gif", ".gif")
        if importlib.util.find_spec("matplotlib") is None:
            raise UsageError("--gif needs matplotlib: pip install 'pomdpkit[plot]', or drop --gif")
    return settings


@command
def episode_command(argv: list[str]) -> int:
    """``pomdpkit intersection [--policy pomcp|ttc|random] [--turn left|right] [--seed K] ...``.

    Every bad input is one line ``error: ...`` and exit status 2, before the episode runs."""
    args = episode_parser().parse_args(argv)
    settings = _episode_settings(args)
    params: dict[str, Any] = {"policy": args.policy, "turn": args.turn, "density": args.density,
                              "occlusion": args.occlusion}
    if args.policy == "ttc":
        params["threshold"] = 4.5 if args.threshold is None else args.threshold
    if args.action_cost is not None:
        params["action_cost"] = args.action_cost
    try:
        problem = make_problem(params, settings["problem"])
    except (TypeError, ValueError) as error:
        raise UsageError(f"--set problem.*: {error}") from None
    try:
        policy = make_policy(params, problem, settings, args.seed)
    except (TypeError, ValueError, KeyError) as error:
        raise UsageError(f"--set: {error}") from None
    try:
        env = make_env(params, settings["env"])
    except (TypeError, ValueError) as error:
        raise UsageError(f"--set env.*: {error}") from None
    with env:
        history = pomdpkit.simulate(env, policy, updater=problem.default_updater(),
                                    max_steps=env.max_steps + 1, seed=args.seed)
        print(f"{args.policy} policy, {args.turn} turn, density {args.density}, occlusion {args.occlusion}, "
              f"seed {args.seed}")
        for t, (obs, a, r, info) in enumerate(zip(history.observations, history.actions, history.rewards,
                                                  history.action_infos, strict=True), start=1):
            print(_format_step(t, obs, a, r, info))
        final = history.final_info
        print("outcome: " + ", ".join(f"{k}={final[k]}" for k in EPISODE_METRICS if k in final))
        if args.export or args.gif or args.html:
            from ..sumo.export import decision_frames
            from .render import belief_frames, render_episode

            data = env.export(belief_frames(history.beliefs), decision_frames(history.action_infos))
            if args.html:
                from .viewer import write_episode_html

                print(f"wrote {write_episode_html(data, args.html)}")
            if args.export:
                from ..sumo.export import save_episode

                print(f"wrote {save_episode(data, args.export)}")
            if args.gif:
                print(f"wrote {render_episode(data, args.gif)}")
    return 0
