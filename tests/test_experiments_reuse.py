"""Episodes taken from other results files (``--reuse``): the shared cells of the paper's experiments are run
once; a setting, seed or version that differs is never taken; the real SUMO records are those of a fresh run."""

import json

import attrs
import numpy as np
import pytest

import pomdpkit
from pomdpkit.experiment.executors import SerialExecutor
from pomdpkit.experiment.results import fingerprint
from pomdpkit.experiment.reuse import EpisodeStore, cell_parameters, episode_metrics, results_files
from pomdpkit.experiment.runner import EpisodeTask, run_episodes
from pomdpkit.problems.intersection.experiments.cli import experiment_command
from pomdpkit.problems.intersection.experiments.definitions import (
    EXPERIMENTS,
    experiment_config,
    run_experiment,
    select_cells,
)
from pomdpkit.problems.intersection.experiments.identity import episode_identity


def episode_of(origin, task):
    """Metrics drawn from the seed (the same episode whoever runs it), marked with who ran it."""
    rng = np.random.default_rng(task.seed)
    return {"collision": False, "success": True, "timeout": False, "time_to_cross": float(rng.uniform(5, 9)),
            "braking_time": 0.0, "waiting_time": 0.0, "steps": int(rng.integers(20, 40)),
            "discounted_return": float(rng.normal()), "origin": origin}


def source_episode(settings, task):
    return episode_of("source", task)


def target_episode(settings, task):
    return episode_of("target", task)


def run(tmp_path, name, only, episode, overrides=None, reuse=None, seed=0):
    """``name``'s cells with any of ``only``'s values (a cell without the key is left out), 2 episodes each."""
    cells = [c for c in EXPERIMENTS[name].cells
             if any(c.get(k) in (v if isinstance(v, list) else [v]) for k, v in only.items())
             and all(c.get(k) in (v if isinstance(v, list) else [v]) for k, v in only.items() if k in c)]
    experiment = attrs.evolve(EXPERIMENTS[name], cells=cells)
    return run_experiment(experiment, 2, tmp_path / name, SerialExecutor(), seed=seed, overrides=overrides,
                          episode=episode, progress=False, notify=lambda note: None, reuse=reuse)


def store_of(*paths, version=pomdpkit.__version__):
    store = EpisodeStore(episode_identity, version)
    for path in results_files(paths):
        store.add(path)
    return store


def test_the_tradeoffs_ttc_points_and_its_table_one_point_are_taken_from_the_threshold_sweep_and_the_tables(
        tmp_path):
    run(tmp_path, "threshold", {"threshold": [1.0, 4.5]}, source_episode)
    run(tmp_path, "tables", {"policy": "pomcp", "turn": "right"}, source_episode)
    store = store_of(tmp_path / "threshold", tmp_path / "tables" / "tables.jsonl")
    only = {"threshold": [1.0, 2.0, 4.5], "action_cost": [5.0, 10.0]}
    taken = run(tmp_path / "with", "tradeoff", only, target_episode, reuse=store)
    fresh = run(tmp_path / "without", "tradeoff", only, target_episode)

    origin = {(r["cell"], r["episode"]): r["origin"] for r in taken}
    shared = {"policy=ttc,turn=right,density=0.2,threshold=1.0", "policy=ttc,turn=right,density=0.2,threshold=4.5",
              "policy=pomcp,turn=right,density=0.2,action_cost=5.0"}
    assert len(origin) == 10
    assert {key for key, who in origin.items() if who == "source"} == {(c, i) for c in shared for i in range(2)}
    assert sum(store.taken.values()) == 6

    def without_origin(records):
        return sorted(json.dumps({k: v for k, v in r.items() if k != "origin"}, sort_keys=True) for r in records)

    assert without_origin(taken) == without_origin(fresh)  # the file a run without --reuse writes, but who ran it


def as_if_written_with_another_default(path):
    """Rewrite a results file as code whose TTC default was 3 consecutive checks would have written it."""
    lines = []
    for line in path.read_text().splitlines():
        record = json.loads(line)
        record["config"]["effective"]["ttc"]["consecutive_checks"] = 3
        record["fingerprint"] = fingerprint(record["config"])
        lines.append(json.dumps(record))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("change", ["setting", "default", "seed", "version"])
def test_an_episode_of_other_settings_another_base_seed_or_another_version_is_not_taken(tmp_path, change):
    overrides = {"ttc": {"consecutive_checks": 3}} if change == "setting" else None
    run(tmp_path, "threshold", {"threshold": 4.5}, source_episode, overrides=overrides,
        seed=1 if change == "seed" else 0)
    if change == "default":
        as_if_written_with_another_default(tmp_path / "threshold" / "threshold.jsonl")
    store = store_of(tmp_path / "threshold", version="0.0.0" if change == "version" else pomdpkit.__version__)
    records = run(tmp_path / "target", "tradeoff", {"threshold": 4.5}, target_episode, reuse=store)
    assert {r["origin"] for r in records} == {"target"} and not store.taken


def test_the_identity_ignores_names_but_not_the_cells_own_parameters():
    tables = experiment_config(EXPERIMENTS["tables"], 0, {})
    tradeoff = experiment_config(EXPERIMENTS["tradeoff"], 0, {})
    cell = {"policy": "pomcp", "turn": "right", "density": 0.2}
    assert episode_identity(tables, cell) == episode_identity(tradeoff, {**cell, "action_cost": 5.0})
    assert episode_identity(tables, cell) != episode_identity(tradeoff, {**cell, "action_cost": 10.0})
    assert episode_identity(tables, cell) != episode_identity(tables, {**cell, "turn": "left"})
    ttc = {"policy": "ttc", "turn": "right", "density": 0.2, "threshold": 4.5}
    assert episode_identity(tables, ttc) != episode_identity(tables, {**ttc, "threshold": 4.4})
    assert episode_identity(experiment_config(EXPERIMENTS["fidelity"], 0, {}), ttc) is None


def test_the_runner_records_known_episodes_without_running_them():
    tasks = [EpisodeTask("a", i, 10 + i, {"x": 1}) for i in range(4)]
    ran = []

    def function(task):
        ran.append(task.episode)
        return {"y": task.seed}

    records = []
    count = run_episodes(None, tasks, function, known=lambda t: {"y": -1} if t.episode % 2 else None,
                         on_record=records.append, progress=False)
    assert count == 2 and ran == [0, 2]
    assert sorted((r["episode"], r["y"]) for r in records) == [(0, 10), (1, -1), (2, 12), (3, -1)]


def test_a_records_parameters_and_metrics_are_told_apart():
    record = {"cell": "policy=ttc,threshold=4.5", "episode": 0, "seed": 3, "policy": "ttc", "threshold": 4.5,
              "steps": 30, "success": True, "config": {}, "fingerprint": "f", "version": "v"}
    assert cell_parameters(record) == {"policy": "ttc", "threshold": 4.5}
    assert episode_metrics(record) == {"steps": 30, "success": True}


def test_cli_names_a_missing_reuse_path_in_one_line(tmp_path, capsys):
    code = experiment_command(["threshold", "--out", str(tmp_path), "--workers", "0", "--episodes", "1",
                               "--reuse", str(tmp_path / "nowhere"), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "--reuse" in err and "nowhere does not exist" in err
    assert not (tmp_path / "threshold.jsonl").exists()


@pytest.mark.sumo
def test_sumo_episodes_taken_from_the_tables_equal_those_run_again(tmp_path):
    pytest.importorskip("libsumo")
    ttc = {"policy": "ttc", "turn": "right"}
    run_experiment(select_cells(EXPERIMENTS["tables"], ttc), 2, tmp_path / "tables", SerialExecutor(),
                   progress=False, notify=lambda note: None)
    point = select_cells(EXPERIMENTS["threshold"], {"threshold": [4.5, 3.0]})
    store = store_of(tmp_path / "tables")
    taken = run_experiment(point, 2, tmp_path / "taken", SerialExecutor(), progress=False,
                           notify=lambda note: None, reuse=store)
    again = run_experiment(point, 2, tmp_path / "again", SerialExecutor(), progress=False, notify=lambda note: None)
    assert sum(store.taken.values()) == 2
    assert sorted(map(json.dumps, taken)) == sorted(map(json.dumps, again))
