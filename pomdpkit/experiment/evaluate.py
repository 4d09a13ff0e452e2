"""Many episodes of a policy, each with its own seed, on any executor, summarized with a 95 % CI; optionally saved
to a results file that the same call resumes.

The episodes run through the one episode runner (:mod:`pomdpkit.experiment.runner`) as the single cell ``""``:
episode i has the seed ``derive_seed(seed, "", i)`` (:func:`episode_seeds`), whatever the executor and whether the
run was resumed.
"""

from __future__ import annotations

import functools
import math
import numbers
import os
from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from typing import Any

import attrs
import numpy as np

from .._version import __version__
from ..simulate import check_policy, check_seed, simulate
from .results import plain_config
from .runner import EpisodeTask, plan_tasks, run_episodes, run_into_file, task_check


@attrs.frozen
class EpisodeRecord:
    """The outcome of one episode: its index and seed, discounted and undiscounted return, steps, final info."""

    episode: int
    seed: int
    discounted_return: float
    undiscounted_return: float
    steps: int
    info: dict = attrs.field(factory=dict)

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> EpisodeRecord:
        """The episode of a runner record (a results file's line, as written by :func:`evaluate`)."""
        return cls(record["episode"], record["seed"], record["discounted_return"], record["undiscounted_return"],
                   record["steps"], dict(record["info"]))


def _summary(values: np.ndarray) -> tuple[float, float]:
    mean = float(np.mean(values)) if len(values) else math.nan
    stderr = float(np.std(values, ddof=1) / math.sqrt(len(values))) if len(values) > 1 else math.nan
    return mean, stderr


@attrs.frozen
class Evaluation:
    """Records of many episodes and the statistics of their discounted return."""

    records: tuple[EpisodeRecord, ...]

    @property
    def returns(self) -> np.ndarray:
        """The discounted return of every episode, in episode order: shape (episodes,)."""
        return np.array([r.discounted_return for r in self.records])

    @property
    def mean(self) -> float:
        """The mean discounted return (NaN with no record)."""
        return _summary(self.returns)[0]

    @property
    def stderr(self) -> float:
        """The standard error of the mean discounted return: sample standard deviation / sqrt(n) (NaN below 2
        records)."""
        return _summary(self.returns)[1]

    @property
    def ci95(self) -> tuple[float, float]:
        """Normal-approximation 95 % confidence interval of the mean discounted return."""
        mean, se = _summary(self.returns)
        return mean - 1.96 * se, mean + 1.96 * se

    def metric(self, key: str) -> np.ndarray:
        """The final-info value ``key`` of every episode (e.g. ``"collision"``), as floats."""
        return np.array([float(r.info[key]) for r in self.records])

    def __str__(self) -> str:
        lo, hi = self.ci95
        return f"{len(self.records)} episodes: mean discounted return {self.mean:.3f} (95% CI {lo:.3f} .. {hi:.3f})"


CELL: dict = {}
"""The parameters of evaluate's one cell: none, so the cell is named ``""``."""


def episode_seeds(seed: int, episodes: int) -> list[int]:
    """The seeds :func:`evaluate` gives its episodes: ``derive_seed(seed, "", i)`` for episode i."""
    return [task.seed for task in plan_tasks([CELL], episodes, seed)]


def episode_metrics(env: Any, policy: Any, updater: Any, max_steps: int, task: EpisodeTask) -> dict:
    """One episode's metrics for the runner: returns, steps and the final info's plain values (a module-level
    function so that process pools can pickle it)."""
    h = simulate(env, policy, updater=updater, max_steps=max_steps, seed=task.seed, keep_beliefs=False)
    info = {k: v for k, v in h.final_info.items() if isinstance(v, bool | int | float | str)}
    return {"discounted_return": h.discounted_return, "undiscounted_return": h.undiscounted_return,
            "steps": h.steps, "info": info}


def describe(value: Any) -> dict:
    """A JSON identity of a problem, policy or updater for a results file's configuration: its class and (for
    attrs classes) its fields."""
    kind = type(value)
    return {"class": f"{kind.__module__}.{kind.__qualname__}", "fields": plain_config(value)}


def evaluate(problem_or_env: Any, policy: Any, episodes: int = 100, max_steps: int = 100, seed: int = 0,
             updater: Any = None, executor: Executor | None = None,
             on_record: Callable[[EpisodeRecord], None] | None = None, progress: bool | None = False,
             label: str = "evaluate", out: str | os.PathLike | None = None, config: Mapping[str, Any] | None = None,
             notify: Callable[[str], None] | None = None) -> Evaluation:
    """Run ``episodes`` episodes of ``policy``; episode i uses the seed ``episode_seeds(seed, episodes)[i]``.

    With an ``executor`` (e.g. ``make_executor(2)``, a ``ProcessPoolExecutor`` or Dask) episodes run in parallel;
    the problem, policy and updater are pickled to the workers, and the records are identical to a serial run.
    ``on_record`` is called as each episode finishes (in completion order); the returned records are in episode
    order. ``progress=True`` draws a progress bar (episodes done, rate, ETA) on stderr, ``None`` only when stderr
    is a terminal; ``label`` heads it.

    ``out`` (a path) saves every episode as it finishes to that results file (JSON Lines, see
    :mod:`pomdpkit.experiment.results`). The same call again resumes: episodes already in the file are read back,
    not run, and the result equals an uninterrupted run. The file is bound to ``config`` (default: the classes and
    attrs fields of the problem, policy and updater) plus ``seed`` and ``max_steps``; a file of another
    configuration is refused (:class:`~pomdpkit.experiment.results.ResultsFileError`, naming the differing keys)
    and left as it was. ``notify`` receives the file's notes (e.g. ``resuming from 40 finished episodes``).
    """
    if isinstance(episodes, bool) or not isinstance(episodes, numbers.Integral) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, numbers.Integral) or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    check_seed(seed)
    check_policy(policy)
    tasks = plan_tasks([CELL], episodes, seed)
    function = functools.partial(episode_metrics, problem_or_env, policy, updater, max_steps)
    records: dict[int, EpisodeRecord] = {}

    def keep(record: Mapping[str, Any]) -> None:
        records[record["episode"]] = EpisodeRecord.from_record(record)
        if on_record is not None:
            on_record(records[record["episode"]])

    if out is None:
        run_episodes(None, tasks, function, executor, label=label, progress=progress, on_record=keep)
    else:
        if config is None:
            config = {"problem": describe(problem_or_env), "policy": describe(policy), "updater": describe(updater)}
        config = {**config, "seed": int(seed), "max_steps": int(max_steps)}
        saved = run_into_file(out, config, __version__, tasks, function, executor,
                              check_record=task_check([CELL], run="this evaluation"), notify=notify,
                              elsewhere="another --out file", label=label, progress=progress, on_record=keep)
        for record in saved:  # the episodes finished earlier; this run's are already kept
            if record["episode"] < episodes and record["episode"] not in records:
                records[record["episode"]] = EpisodeRecord.from_record(record)
    return Evaluation(tuple(records[i] for i in range(episodes)))
