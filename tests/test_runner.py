"""The one episode runner: ``evaluate``, ``pomdpkit run --out`` and the experiments share one seeding scheme, and a
run interrupted (stopped, Ctrl-C, ``kill -9``) and resumed gives the records of one that ran straight through."""

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pomdpkit as pk
from pomdpkit.cli import main
from pomdpkit.experiment.evaluate import EpisodeRecord, episode_seeds
from pomdpkit.experiment.results import ResultsFileError, read_records, sorted_records
from pomdpkit.experiment.runner import EpisodeTask, Together, derive_seed, plan_tasks, run_episodes
from pomdpkit.problems.tiger import Tiger

# A small real planner: POMCP on Tiger in plain Python (no compile time in every fresh process).
POMCP = ["--solver", "pomcp", "--set", "tree_queries=60", "--set", "depth=5", "--set", "backend=python"]
RUN = ["run", "--problem", "tiger", *POMCP, "--max-steps", "12", "--seed", "4", "--no-progress"]


def tiger_pomcp():
    """The problem and policy that RUN builds."""
    problem = pk.make_problem("tiger")
    return problem, pk.make_solver("pomcp", tree_queries=60, depth=5, backend="python", seed=4).solve(problem)


def returns_of(records):
    return [(r["episode"], r["seed"], r["discounted_return"], r["steps"]) for r in sorted_records(records)]


def test_evaluate_seeds_episodes_by_the_experiments_scheme():
    problem, policy = tiger_pomcp()
    result = pk.evaluate(problem, policy, episodes=5, max_steps=12, seed=7)
    assert episode_seeds(7, 5) == [derive_seed(7, "", i) for i in range(5)] == [r.seed for r in result.records]
    assert [t.seed for t in plan_tasks([{}], 5, 7)] == episode_seeds(7, 5)
    direct = [pk.simulate(problem, policy, max_steps=12, seed=derive_seed(7, "", i)).discounted_return
              for i in range(5)]
    assert list(result.returns) == direct
    assert len(set(direct)) > 1  # the episodes really differ


def test_run_and_evaluate_give_the_same_episodes(tmp_path, capsys):
    path = tmp_path / "run.jsonl"
    assert main([*RUN, "--episodes", "6", "--workers", "0", "--out", str(path)]) == 0
    out = capsys.readouterr().out
    problem, policy = tiger_pomcp()
    result = pk.evaluate(problem, policy, episodes=6, max_steps=12, seed=4)
    records = read_records(path)
    assert returns_of(records) == [(r.episode, r.seed, r.discounted_return, r.steps) for r in result.records]
    assert [EpisodeRecord.from_record(r) for r in sorted_records(records)] == list(result.records)
    assert f"| mean discounted return | {result.mean:.3f}" in out
    assert main([*RUN, "--episodes", "6", "--workers", "0"]) == 0  # without --out: the same summary
    assert f"| mean discounted return | {result.mean:.3f}" in capsys.readouterr().out


@pytest.mark.parametrize("executor", [["--workers", "2"], ["--workers", "2", "--scheduler", "local"]],
                         ids=["process pool", "dask"])
def test_run_on_two_workers_writes_the_records_of_a_serial_run(tmp_path, executor):
    if "local" in executor:
        pytest.importorskip("dask.distributed")
    assert main([*RUN, "--episodes", "6", "--workers", "0", "--out", str(tmp_path / "serial.jsonl")]) == 0
    assert main([*RUN, "--episodes", "6", *executor, "--out", str(tmp_path / "pool.jsonl")]) == 0
    pool, serial = (sorted_records(read_records(tmp_path / name)) for name in ("pool.jsonl", "serial.jsonl"))
    assert pool == serial


class Stop(Exception):
    """Stands for an interruption after some episodes."""


def evaluate_until(path, episodes, stop_after=None):
    """``evaluate`` Tiger's random policy into ``path``, stopped (as if interrupted) after ``stop_after`` new
    episodes; returns the Evaluation and the number of episodes run in this call."""
    problem = Tiger()
    ran = []

    def count(record):
        ran.append(record)
        if stop_after is not None and len(ran) == stop_after:
            raise Stop

    try:
        result = pk.evaluate(problem, pk.RandomPolicy(problem), episodes, max_steps=10, seed=3, out=path,
                             on_record=count)
    except Stop:
        return None, len(ran)
    return result, len(ran)


@settings(max_examples=15, deadline=None)
@given(episodes=st.integers(1, 12), data=st.data())
def test_a_stopped_and_resumed_evaluation_equals_an_uninterrupted_one(episodes, data):
    stops = data.draw(st.lists(st.integers(1, episodes), max_size=3))
    with tempfile.TemporaryDirectory() as folder:
        straight, _ = evaluate_until(Path(folder) / "straight.jsonl", episodes)
        path = Path(folder) / "resumed.jsonl"
        done = 0
        for stop in stops:
            result, ran = evaluate_until(path, episodes, stop_after=stop)
            done += ran
            if result is not None:
                break
        result, ran = evaluate_until(path, episodes)
        assert ran == episodes - min(done, episodes)  # finished episodes are never run again
        assert result == straight
        assert sorted_records(read_records(path)) == sorted_records(read_records(Path(folder) / "straight.jsonl"))
        assert pk.evaluate(Tiger(), pk.RandomPolicy(Tiger()), episodes, max_steps=10, seed=3) == straight


def test_more_episodes_extend_a_results_file_and_fewer_read_a_prefix(tmp_path):
    path = tmp_path / "tiger.jsonl"
    assert evaluate_until(path, 3)[1] == 3
    six, ran = evaluate_until(path, 6)
    assert ran == 3 and six == evaluate_until(tmp_path / "fresh.jsonl", 6)[0]
    two, ran = evaluate_until(path, 2)
    assert ran == 0 and two.records == six.records[:2]


def test_a_results_file_of_another_problem_or_an_edited_seed_is_refused_untouched(tmp_path):
    path = tmp_path / "tiger.jsonl"
    evaluate_until(path, 2)
    before = path.read_bytes()
    other = Tiger(listen_accuracy=0.9)
    with pytest.raises(ResultsFileError, match=r"problem.fields.listen_accuracy: file has 0.85, this run has 0.9"):
        pk.evaluate(other, pk.RandomPolicy(other), 2, max_steps=10, seed=3, out=path)
    with pytest.raises(ResultsFileError, match=r"seed: file has 3, this run has 4"):
        pk.evaluate(Tiger(), pk.RandomPolicy(Tiger()), 2, max_steps=10, seed=4, out=path)
    assert path.read_bytes() == before
    lines = [json.loads(line) for line in before.splitlines()]
    lines[1]["seed"] += 1  # the seed is not part of the configuration, so the fingerprint still matches
    path.write_text("".join(json.dumps(r) + "\n" for r in lines))
    edited = path.read_bytes()
    with pytest.raises(ResultsFileError, match=r"line 2: episode 1 has seed \d+, but this evaluation gives "
                                               r"it seed \d+: the episode index or seed was edited"):
        evaluate_until(path, 2)
    assert path.read_bytes() == edited



def test_tasks_run_together_give_the_records_they_give_alone_in_one_call_per_group():
    """``Together``: tasks of one key go to one call of its ``run`` (each group once, tasks in order), a task whose
    key is None to the episode function, and the records equal those of a run without groups."""
    def metrics(task: EpisodeTask) -> dict:
        return {"value": task.seed % 97 + task.params["x"]}

    calls = []

    def run(group):
        calls.append([(t.cell, t.episode) for t in group])
        return [metrics(t) for t in group]

    cells = [{"policy": "a", "x": x} for x in range(4)] + [{"policy": "b", "x": 9}]
    tasks = plan_tasks(cells, 3, 5, seed_by=("policy",))
    alone, grouped = [], []
    run_episodes(None, tasks, metrics, on_record=alone.append)
    together = Together(lambda t: t.seed if t.params["policy"] == "a" else None, run)
    assert run_episodes(None, tasks, metrics, on_record=grouped.append, together=together) == 15
    assert sorted_records(grouped) == sorted_records(alone)
    assert sorted(calls) == [[(f"policy=a,x={x}", e) for x in range(4)] for e in range(3)]
    with pytest.raises(ValueError, match="returned 1 records for 4 tasks"):
        run_episodes(None, tasks, metrics, together=Together(together.key, lambda group: [{}]))


def test_the_runner_without_a_file_gives_the_records_a_file_holds(tmp_path):
    def metrics(task: EpisodeTask) -> dict:
        return {"value": task.seed % 97}

    tasks = plan_tasks([{"policy": "a"}, {"policy": "b"}], 3, 5)
    kept = []
    assert run_episodes(None, tasks, metrics, on_record=kept.append) == 6
    with pk.ResultsFile(tmp_path / "x.jsonl", {"seed": 5}, "test") as results:
        run_episodes(results, tasks, metrics)
    reserved = ("config", "fingerprint", "version")
    on_disk = [{k: v for k, v in r.items() if k not in reserved} for r in read_records(tmp_path / "x.jsonl")]
    assert sorted_records(kept) == sorted_records(on_disk)
    assert kept[0] == {"cell": "policy=a", "episode": 0, "seed": derive_seed(5, "policy=a", 0), "policy": "a",
                       "value": derive_seed(5, "policy=a", 0) % 97}


# --- interrupting the command: kill -9 and Ctrl-C -----------------------------------------------------------------
SLOW = ["run", "--problem", "tiger", "--solver", "pomcp", "--set", "tree_queries=150", "--set", "backend=python",
        "--max-steps", "12", "--seed", "1", "--episodes", "12", "--no-progress"]


def start_and_wait_for_lines(argv, path, lines):
    """Start ``python -m pomdpkit ARGV`` (in a process group of its own) and return it once ``path`` holds
    ``lines`` complete lines."""
    process = subprocess.Popen([sys.executable, "-m", "pomdpkit", *argv], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if path.exists() and path.read_bytes().count(b"\n") >= lines:
            return process
        time.sleep(0.02)
    process.kill()
    pytest.fail(f"the run ended or stalled before writing {lines} lines: {process.communicate()}")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    path = tmp_path_factory.mktemp("straight") / "run.jsonl"
    assert main([*SLOW, "--workers", "0", "--out", str(path)]) == 0
    return sorted_records(read_records(path))


def test_a_run_killed_with_sigkill_resumes_to_the_records_of_an_uninterrupted_one(tmp_path, uninterrupted, capsys):
    path = tmp_path / "run.jsonl"
    process = start_and_wait_for_lines([*SLOW, "--workers", "2", "--out", str(path)], path, 2)
    process.kill()
    process.communicate(timeout=60)
    kept = read_records(path)
    assert 2 <= len(kept) < 12
    assert main([*SLOW, "--workers", "0", "--out", str(path)]) == 0  # the worker count is not part of the config
    assert f"resuming from {len(kept)} finished episodes" in capsys.readouterr().err
    assert sorted_records(read_records(path)) == uninterrupted


@pytest.mark.parametrize("workers", ["0", "2"])
def test_ctrl_c_saves_every_finished_episode_and_says_how_to_resume(tmp_path, uninterrupted, workers):
    path = tmp_path / "run.jsonl"
    process = start_and_wait_for_lines([*SLOW, "--workers", workers, "--out", str(path)], path, 2)
    os.killpg(process.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the command and its worker processes
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert f"interrupted: every finished episode is saved in {path}; run the same command to resume" in err
    assert "Traceback" not in err
    kept = read_records(path)
    assert path.read_bytes().endswith(b"\n") and 2 <= len(kept) < 12
    assert main([*SLOW, "--workers", "0", "--out", str(path)]) == 0
    assert sorted_records(read_records(path)) == uninterrupted
