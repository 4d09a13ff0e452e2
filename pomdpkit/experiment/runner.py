"""The one episode runner: many episodes on any executor, with a progress bar and an optional resumable file.

:func:`evaluate <pomdpkit.experiment.evaluate.evaluate>`, ``pomdpkit run`` and the T-junction experiments all run
their episodes through :func:`run_episodes`, and all seed them the same way: episode i of a cell has the seed
``derive_seed(base_seed, key, i)``, where the key is the cell's name (or the name of its ``seed_by`` parameters).
A seed depends on nothing else (not on the executor, the number of workers, the order episodes finish in, the
other cells, or whether the run was resumed), so a run interrupted and resumed gives the records of one that ran
straight through. Tasks whose episodes can share work (a sweep whose values often give the same episode) can run
as groups, one call each (:class:`Together`), with the records that running them one by one gives.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import attrs
import numpy as np

from .executors import SerialExecutor, map_unordered
from .progress import Progress
from .results import RecordCheck, ResultsFile, canonical_json


def derive_seed(base_seed: int, *key: int | str) -> int:
    """An episode seed (0 <= seed < 2**32) from the base seed and a key such as ``(cell, episode)``.

    It depends only on its arguments, so a run gives the same seeds whatever the number, kind or order of
    workers, and adding cells or episodes leaves the existing seeds unchanged.
    """
    words = [int(base_seed)]
    for part in key:
        words.append(int(part) if isinstance(part, int) else int.from_bytes(hashlib.sha256(part.encode()).digest()[:8]))
    return int(np.random.SeedSequence(words).generate_state(1)[0])


@attrs.frozen
class EpisodeTask:
    """One episode to run: its ``cell`` (table cell or sweep point), index, seed and parameters (JSON values)."""

    cell: str
    episode: int
    seed: int
    params: dict = attrs.field(factory=dict, hash=False)


def cell_name(params: Mapping[str, Any]) -> str:
    """A cell's name from its parameters, in the given order: ``"policy=ttc,turn=right,threshold=4.5"``."""
    return ",".join(f"{k}={v}" for k, v in params.items())


def _seed_key(params: Mapping[str, Any], seed_by: Sequence[str] | None) -> str:
    return cell_name(params) if seed_by is None else cell_name({k: params[k] for k in seed_by})


def plan_tasks(cells: Iterable[Mapping[str, Any]], episodes: int, base_seed: int,
               seed_by: Sequence[str] | None = None) -> list[EpisodeTask]:
    """``episodes`` tasks per cell, cell by cell; episode i of a cell has seed ``derive_seed(base, key, i)``.

    The seed key is the cell's name, or with ``seed_by`` the name of just those parameters: cells that agree on
    them share their seeds (common random numbers: e.g. every policy faces the same traffic in episode i, so
    their differences are measured more precisely).
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    tasks = []
    for params in cells:
        cell = cell_name(params)
        missing = [k for k in seed_by or () if k not in params]
        if missing:
            raise ValueError(f"cell {cell} lacks the seed parameters {missing}")
        key = _seed_key(params, seed_by)
        tasks.extend(EpisodeTask(cell, i, derive_seed(base_seed, key, i), dict(params)) for i in range(episodes))
    return tasks


def task_check(cells: Iterable[Mapping[str, Any]], seed_by: Sequence[str] | None = None,
               run: str = "this run") -> RecordCheck:
    """A results file's ``check_record`` for a run of ``cells``: a record must be of one of them, carry that
    cell's parameters, and have the seed :func:`plan_tasks` gives its episode from the base seed in its config
    (``config["seed"]``, default 0), so an edited episode index or seed is caught. ``run`` names the run in the
    reasons given."""
    known = {cell_name(c): dict(c) for c in cells}

    def check(record: Mapping[str, Any]) -> str | None:
        params = known.get(record["cell"])
        if params is None:
            return f"cell {record['cell']!r} is not one of the {len(known)} cells of {run}"
        wrong = [f"{k}={record.get(k, '<missing>')!r}" for k, v in params.items() if k not in record or record[k] != v]
        if wrong:
            return f"its {', '.join(wrong)} contradict its cell {record['cell']!r}"
        expected = derive_seed(record.get("config", {}).get("seed", 0), _seed_key(params, seed_by), record["episode"])
        if record.get("seed") != expected:
            episode = f"episode {record['episode']}" + (f" of {record['cell']}" if record["cell"] else "")
            return (f"{episode} has seed {record.get('seed')!r}, but {run} gives it seed {expected}: the episode "
                    "index or seed was edited")
        return None

    return check


def run_episodes(results: ResultsFile | None, tasks: Iterable[EpisodeTask], function: Callable[[EpisodeTask], dict],
                 executor: Any = None, label: str = "", progress: bool | None = None,
                 on_record: Callable[[dict], None] | None = None,
                 known: Callable[[EpisodeTask], Mapping[str, Any] | None] | None = None,
                 together: Together | None = None) -> int:
    """Run the tasks that ``results`` does not hold yet; append each record to it as it finishes.

    ``function(task) -> dict`` of metrics (JSON values) runs on ``executor`` (default: in this process; it must
    be picklable for process pools). A record is ``{cell, episode, seed, **params, **metrics}`` (plus the file's
    ``config``, ``fingerprint`` and ``version`` with a ``results`` file; ``results=None`` writes nothing), read
    back as JSON, so a record run now equals the same record resumed from the file. ``known(task)`` (optional)
    gives the metrics of an episode already run elsewhere (:mod:`.reuse`), or None: those are recorded first,
    without running. ``on_record(record)`` is called as each finishes (completion order); ``progress`` draws a
    bar on stderr (None: only on a terminal). ``together`` (a :class:`Together`) runs groups of tasks in one call
    each, to share the work of episodes that are the same. Returns the number of tasks run (not taken).
    """
    tasks = list(tasks)
    todo = [t for t in tasks if results is None or not results.is_done(t.cell, t.episode)]
    executor = executor if executor is not None else SerialExecutor()
    name = getattr(function, "__name__", type(function).__name__)
    with Progress(len(tasks), label=label, done=len(tasks) - len(todo), enabled=progress) as bar:

        def record(task: EpisodeTask, metrics: Mapping[str, Any], sync: bool = True) -> None:
            clash = set(task.params) & set(metrics)
            if clash:
                raise ValueError(f"{name} returned metrics named like parameters: {sorted(clash)}")
            fields = {**task.params, **metrics}
            if results is not None:
                saved = results.append(task.cell, task.episode, task.seed, fields, sync=sync)
            else:
                saved = json.loads(canonical_json({"cell": task.cell, "episode": task.episode, "seed": task.seed,
                                                   **fields}))
            bar.update()
            if on_record is not None:
                on_record(saved)

        to_run = []
        for task in todo:
            metrics = known(task) if known is not None else None
            if metrics is None:
                to_run.append(task)
            else:
                record(task, metrics, sync=False)  # one fsync for them all, below: tens of thousands at once
        if results is not None and len(to_run) < len(todo):
            results.sync()
        for group, all_metrics in map_unordered(executor, _Group(function, together), _groups(to_run, together)):
            if len(all_metrics) != len(group):
                raise ValueError(f"{together.run!r} returned {len(all_metrics)} records for {len(group)} tasks")
            for k, (task, metrics) in enumerate(zip(group, all_metrics, strict=True)):
                record(task, metrics, sync=k == len(group) - 1)  # one fsync a group: they came at once
    return len(to_run)


@attrs.frozen
class Together:
    """Tasks that one call runs together: those with the same ``key(task)`` (None: the task runs alone) go to
    ``run(tasks) -> [metrics, ...]`` (one per task, in their order), which must give each task the metrics the
    episode function would. For sweeps whose values often give the same episode: the TTC threshold sweep's 50
    thresholds on one traffic seed take a few distinct episodes, which ``run`` simulates once each. ``key`` runs in
    this process; ``run`` on the executor (picklable, for process pools)."""

    key: Callable[[EpisodeTask], Any]
    run: Callable[[Sequence[EpisodeTask]], list[dict]]


def _groups(tasks: Sequence[EpisodeTask], together: Together | None) -> list[tuple[EpisodeTask, ...]]:
    """The tasks as the calls that run them: one task each, but ``together``'s groups, each where its first is."""
    if together is None:
        return [(task,) for task in tasks]
    groups: dict[Any, list[EpisodeTask]] = {}
    for i, task in enumerate(tasks):
        key = together.key(task)
        groups.setdefault(("alone", i) if key is None else ("key", key), []).append(task)
    return [tuple(group) for group in groups.values()]


@attrs.frozen
class _Group:
    """The call that runs one group of tasks (picklable): the episode function on a task alone, else ``run``."""

    function: Callable[[EpisodeTask], dict]
    together: Together | None

    def __call__(self, group: tuple[EpisodeTask, ...]) -> list[dict]:
        if len(group) == 1:
            return [self.function(group[0])]
        return self.together.run(group)


def run_into_file(path: str | os.PathLike, config: Mapping[str, Any], version: str, tasks: Iterable[EpisodeTask],
                  function: Callable[[EpisodeTask], dict], executor: Any = None,
                  check_record: RecordCheck | None = None, notify: Callable[[str], None] | None = None,
                  elsewhere: str = "another --out directory", **options: Any) -> list[dict]:
    """Open (or resume) the results file ``path`` of ``config``, run the tasks it does not hold yet into it, and
    return all its records (resumed ones first, in file order).

    ``notify`` receives the file's notes (resuming, a dropped truncated line); ``check_record`` and ``elsewhere``
    are :class:`~pomdpkit.experiment.results.ResultsFile`'s; ``options`` (``label``, ``progress``,
    ``on_record``) go to :func:`run_episodes`.
    """
    with ResultsFile(path, config, version, check_record=check_record, elsewhere=elsewhere) as results:
        for note in results.notes:
            if notify is not None:
                notify(note)
        run_episodes(results, tasks, function, executor, **options)
        return list(results.records)
