"""Experiments in the real SUMO world: reproducible on any workers, resumable after kill -9, one episode printed,
exported and rendered, and the prediction-error study."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import attrs
import numpy as np
import pytest

from pomdpkit.experiment.executors import SerialExecutor, make_executor
from pomdpkit.experiment.results import read_records, sorted_records
from pomdpkit.problems.intersection import TJunction
from pomdpkit.problems.intersection.experiments.cli import episode_command
from pomdpkit.problems.intersection.experiments.definitions import (
    EXPERIMENTS,
    make_env,
    run_experiment,
    run_task,
    select_cells,
    write_report,
)
from pomdpkit.problems.intersection.experiments.fidelity import prediction_errors
from pomdpkit.problems.intersection.experiments.render import render_episode
from pomdpkit.problems.intersection.sumo.export import load_episode

pytest.importorskip("libsumo")
pytestmark = pytest.mark.sumo

TTC_TABLES = select_cells(EXPERIMENTS["tables"], {"policy": "ttc"})  # TTC, both turns: fast real episodes


def test_ttc_records_are_identical_in_this_process_and_on_two_workers(tmp_path):
    serial = run_experiment(TTC_TABLES, 3, tmp_path / "serial", SerialExecutor(), progress=False)
    with make_executor(2) as pool:
        parallel = run_experiment(TTC_TABLES, 3, tmp_path / "pool", pool, progress=False)
    assert sorted_records(serial) == sorted_records(parallel)
    assert all(r["success"] or r["collision"] or r["timeout"] for r in serial)
    assert len({r["time_to_cross"] for r in serial}) > 1  # different traffic in different episodes


def test_the_improved_planner_row_runs_in_sumo_and_is_compared_on_the_same_traffic(tmp_path):
    tables = EXPERIMENTS["tables"]
    cells = [c for c in tables.cells if c["turn"] == "left" and c["policy"] in ("pomcp-improved", "ttc")]
    small = attrs.evolve(tables, cells=cells)
    records = run_experiment(small, 2, tmp_path, SerialExecutor(), progress=False,
                             overrides={"pomcp-improved": {"tree_queries": 200}})
    improved = [r for r in records if r["policy"] == "pomcp-improved"]
    assert len(improved) == 2 and all(r["success"] for r in improved)
    effective = improved[0]["config"]["effective"]["pomcp-improved"]
    assert effective["tree_queries"] == 200 and effective["rollout"]["kind"] == "YieldingRolloutEstimator"
    text = write_report(small, records, tmp_path)[0].read_text()
    assert "| TTC (ours) | 2 |" in text and "| POMCP-DPW (paper: 10.3735 s) | unpaired |" in text



def test_the_threshold_sweep_simulates_each_distinct_episode_once_and_records_what_each_threshold_would(
        tmp_path, monkeypatch):
    """Thresholds that decide alike on one traffic seed share one simulated episode: the sweep's records equal
    those of every threshold run on its own (``episode=run_task``: no groups), record for record."""
    from pomdpkit.problems.intersection.experiments import episodes

    sweep = select_cells(EXPERIMENTS["threshold"], {"threshold": [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0]})
    alone = run_experiment(sweep, 8, tmp_path / "alone", SerialExecutor(), progress=False, episode=run_task)
    simulated = []
    original = episodes._simulated
    monkeypatch.setattr(episodes, "_simulated", lambda task, *a: simulated.append(task) or original(task, *a))
    shared = run_experiment(sweep, 8, tmp_path / "shared", SerialExecutor(), progress=False)
    reserved = ("config", "fingerprint", "version")
    assert [{k: v for k, v in r.items() if k not in reserved} for r in sorted_records(shared)] == \
        [{k: v for k, v in r.items() if k not in reserved} for r in sorted_records(alone)]
    assert len(simulated) < len(shared) == 80
    metrics = ("steps", "time_to_cross", "waiting_time", "braking_time", "discounted_return")
    outcomes = {e: {tuple(r[k] for k in metrics) for r in alone if r["episode"] == e} for e in range(8)}
    assert sum(len(o) > 1 for o in outcomes.values()) >= 2, outcomes  # thresholds that decide otherwise: a copy
    # of another's episode would be caught


KILLED_RUN = """
import sys
from pomdpkit.problems.intersection.experiments.cli import experiment_command
sys.exit(experiment_command(sys.argv[1:]))
"""


def test_a_killed_experiment_resumes_without_losing_or_repeating_episodes(tmp_path):
    out = tmp_path / "killed"
    argv = ["tables", "--only", "policy=ttc", "--episodes", "12", "--workers", "1", "--out", str(out),
            "--no-progress"]
    process = subprocess.Popen([sys.executable, "-c", KILLED_RUN, *argv], stdout=subprocess.DEVNULL)
    path = out / "tables.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not path.exists() or path.read_bytes().count(b"\n") < 4):
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    survived = len(read_records(path))
    assert 4 <= survived < 24, "kill the run mid-way"
    resumed = run_experiment(TTC_TABLES, 12, out, SerialExecutor(), progress=False, notify=lambda note: None)
    fresh = run_experiment(TTC_TABLES, 12, tmp_path / "fresh", SerialExecutor(), progress=False)
    assert len(resumed) == 24 and sorted_records(resumed) == sorted_records(fresh)
    assert sorted_records(read_records(path)) == sorted_records(fresh)


def test_one_episode_is_printed_exported_and_rendered(tmp_path, capsys, monkeypatch):
    export, gif = tmp_path / "episode.json", tmp_path / "episode.gif"
    code = episode_command(["--policy", "ttc", "--turn", "right", "--seed", "1", "--export", str(export),
                            "--gif", str(gif)])
    assert code == 0
    out = capsys.readouterr().out.splitlines()
    steps = [line for line in out if line.lstrip()[:1].isdigit()]
    data = load_episode(export)
    assert len(steps) == len(data["actions"]) == len(data["time"]) - 1
    assert "min TTC=" in steps[0] and out[-3].startswith("outcome: collision=")
    assert len(data["beliefs"]) == len(data["time"])
    tracked = [track for frame in data["beliefs"] for track in frame.values()]
    assert tracked and all(len(t["mean"]) == 6 and abs(sum(t["modes"]) - 1) < 1e-3 for t in tracked)
    from PIL import Image

    with Image.open(gif) as image:
        assert image.n_frames == len(data["time"])
    from matplotlib.animation import PillowWriter

    monkeypatch.setattr(PillowWriter, "isAvailable", classmethod(lambda cls: False))  # no GIF writer: a strip
    strip = render_episode(data, tmp_path / "strip.gif")
    assert strip.suffix == ".png" and strip.read_bytes()[:4] == b"\x89PNG"


POMDPKIT = str(pathlib.Path(sys.executable).parent / "pomdpkit")  # the console script of this environment


def test_output_piped_into_a_reader_that_has_gone_loses_nothing(tmp_path):
    export = tmp_path / "episode.json"
    with open(tmp_path / "stderr.txt", "w") as stderr:
        process = subprocess.Popen([POMDPKIT, "intersection", "--policy", "ttc", "--turn", "right", "--seed", "1",
                                    "--export", str(export)], stdout=subprocess.PIPE, stderr=stderr)
        process.stdout.close()  # like `| head -0`: every write to stdout fails with a broken pipe
        code = process.wait(timeout=300)
    err = (tmp_path / "stderr.txt").read_text()
    assert code == 0 and err == ""  # no BrokenPipeError traceback, no "Exception ignored" at exit
    assert len(load_episode(export)["actions"]) > 0  # the export after the printing is written all the same


def test_experiment_workers_leave_no_temporary_folder_behind(tmp_path):
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    out = tmp_path / "out"
    done = subprocess.run([POMDPKIT, "experiment", "tables", "--only", "policy=ttc", "--episodes", "1", "--workers",
                           "2", "--out", str(out), "--no-progress"], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "TMPDIR": str(temporary)})
    assert done.returncode == 0, done.stderr
    assert len(read_records(out / "tables.jsonl")) == 2  # the episodes ran in SUMO, on worker processes
    assert sorted(p.name for p in temporary.iterdir()) == []


def test_prediction_error_grows_with_the_horizon_and_is_small_one_step_ahead():
    problem = TJunction(turn="right")
    with make_env({"turn": "right", "density": 0.4}, {"timeout": 20.0}) as env:
        result = prediction_errors(env, problem, seed=5)
    errors = np.array(result["error_sum"]) / np.array(result["count"])
    assert result["horizons"] == list(range(1, 16)) and min(result["count"]) > 50
    assert errors[0] < 0.3  # one step: about the sensor noise (0.1 m per axis)
    assert np.all(np.diff(errors) > 0)  # the error grows with every step of prediction
    json.dumps(result)  # a results record
