"""One episode of an experiment's cell, in the worker process's SUMO world: the cell's planning model (built once a
process), its SUMO world (one a process, reused while the cell's turn, density and settings stay), the episode's
metrics; and the TTC cells that differ only in threshold run as one group (:func:`run_threshold_group`), each
distinct episode simulated once. ``definitions.py`` runs these on an executor."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import pomdpkit
from pomdpkit.experiment.executors import process_resource
from pomdpkit.experiment.runner import EpisodeTask
from pomdpkit.settings import build

from ..policies.baselines import same_episode_thresholds
from ..reward import ACCELERATIONS, Reward
from .rows import make_policy

EPISODE_METRICS = ("collision", "success", "timeout", "time_to_cross", "braking_time", "waiting_time")
"""The final-``info`` keys of the SUMO world recorded for every episode (definitions in ``sumo/metrics.py``)."""

TABLE_ACTION_COST = 5.0
"""The action cost of Table I: maintaining speed costs 4.99, see :func:`action_costs`."""


def action_costs(cost: float) -> dict[float, float]:
    """Per-step action rewards for the action cost ``cost`` (> 0), keeping Table I's offsets between actions.

    ``cost`` = 5 gives Table I (accelerate -4.98, maintain -4.99, moderate brake -5.0, strong brake -5.02);
    the trade-off sweep scales the cost of time with it while forward motion stays the cheapest.
    """
    if not cost > 0.03:
        raise ValueError(f"action cost must exceed 0.03 so that every action costs something, got {cost}")
    table = Reward().action_costs
    return {a: table[a] + TABLE_ACTION_COST - cost for a in ACCELERATIONS}


def make_problem(params: Mapping[str, Any], problem_overrides: Mapping[str, Any]):
    """The planning model for a cell: its turn (and buildings, ``occlusion``), Table I's reward or the cell's
    ``action_cost``."""
    from ..planning.model import TJunction

    return build(TJunction, _problem_config(params, problem_overrides), "tjunction")


def _problem_config(params: Mapping[str, Any], problem_overrides: Mapping[str, Any]) -> dict:
    config = {"turn": params["turn"], **problem_overrides, **_occlusion(params)}
    if "action_cost" in params:
        config["reward_model"] = Reward(action_costs=action_costs(params["action_cost"]))
    return config


def make_env(params: Mapping[str, Any], env_overrides: Mapping[str, Any]):
    return pomdpkit.make_env("tjunction-sumo", turn=params["turn"], density=params["density"], **env_overrides,
                             **_occlusion(params))


def _occlusion(params: Mapping[str, Any]) -> dict:
    return {"occlusion": params["occlusion"]} if "occlusion" in params else {}


_PROBLEMS: dict = {}


def cell_problem(params: Mapping[str, Any], problem_overrides: Mapping[str, Any]):
    """:func:`make_problem`, built once per worker process for each cell's planning model: a ``TJunction`` is
    immutable, and building one (path, motion arrays, model vector; ~2 ms) cost more than a short episode's
    planning at density 0.2."""
    key = repr(sorted(_problem_config(params, problem_overrides).items()))  # what make_problem builds from
    if key not in _PROBLEMS:
        if len(_PROBLEMS) >= 64:  # a sweep's cells, not an unbounded number
            _PROBLEMS.clear()
        _PROBLEMS[key] = make_problem(params, problem_overrides)
    return _PROBLEMS[key]


def sumo_episode(task: EpisodeTask, env: Any, settings: Mapping[str, Any]) -> dict:
    """Run ``task`` in ``env`` (a SUMO world reset with the task's seed); return the episode's metrics."""
    return _simulated(task, env, settings)[0]


def _simulated(task: EpisodeTask, env: Any, settings: Mapping[str, Any]) -> tuple[dict, pomdpkit.History]:
    """:func:`sumo_episode`'s metrics and the episode's history."""
    problem = cell_problem(task.params, settings["problem"])
    policy = make_policy(task.params, problem, settings, task.seed)
    history = pomdpkit.simulate(env, policy, updater=problem.default_updater(), max_steps=env.max_steps + 1,
                                seed=task.seed, keep_beliefs=False)
    info = history.final_info
    missing = [k for k in EPISODE_METRICS if k not in info]
    if missing:
        raise RuntimeError(f"the environment's final info lacks the metrics {missing}")
    return {**{k: info[k] for k in EPISODE_METRICS}, "steps": history.steps,
            "discounted_return": history.discounted_return}, history


def run_task(settings: Mapping[str, Any], task: EpisodeTask) -> dict:
    """One episode in this worker process's SUMO world, which is reused while the turn, density and settings
    stay the same (libsumo allows one simulation per process)."""
    episode = fidelity_episode if settings["experiment"] == "fidelity" else sumo_episode
    with _world(settings, task) as env:
        return episode(task, env, settings)


def _world(settings: Mapping[str, Any], task: EpisodeTask):
    """This worker process's SUMO world for ``task`` (a context manager)."""
    key = (task.params["turn"], task.params["density"], task.params.get("occlusion"),
           repr(sorted(settings["env"].items())))
    return process_resource("sumo", key, lambda: make_env(task.params, settings["env"]))


def threshold_group(task: EpisodeTask) -> tuple | None:
    """What a TTC task shares with those of other thresholds that :func:`run_threshold_group` runs with it: its
    seed (its traffic) and every other parameter; None for the other policies."""
    if task.params.get("policy") != "ttc" or "threshold" not in task.params:
        return None
    return task.seed, tuple((k, v) for k, v in task.params.items() if k != "threshold")


def run_threshold_group(settings: Mapping[str, Any], tasks: Sequence[EpisodeTask]) -> list[dict]:
    """The metrics of TTC tasks that differ only in their threshold (:func:`threshold_group`), each distinct
    episode simulated once: its record is every threshold's that decides as it did at each step
    (``baselines.same_episode_thresholds``; in the same traffic, the same actions give the same episode). The 50
    thresholds of Fig. 5 make a few distinct episodes per traffic seed."""
    found: dict[int, dict] = {}
    with _world(settings, tasks[0]) as env:
        while len(found) < len(tasks):
            first = next(i for i in range(len(tasks)) if i not in found)
            metrics, history = _simulated(tasks[first], env, settings)
            low, high = same_episode_thresholds(history.action_infos, tasks[first].params["threshold"])
            for i, task in enumerate(tasks):
                if i not in found and low <= task.params["threshold"] < high:
                    found[i] = metrics
    return [found[i] for i in range(len(tasks))]


def fidelity_episode(task: EpisodeTask, env: Any, settings: Mapping[str, Any]) -> dict:
    from .fidelity import prediction_errors

    problem = make_problem(task.params, settings["problem"])
    policy = make_policy(task.params, problem, settings, task.seed) if "policy" in task.params else None
    return prediction_errors(env, problem, task.seed, policy=policy)


