"""benchmarks/dense_gaps.py in the real SUMO world: the experiment's seeds, and departures into free and dense
traffic."""

import importlib.util
import pathlib

import numpy as np
import pytest

import pomdpkit
from pomdpkit.experiment.runner import plan_tasks
from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS, make_env, make_problem, select_cells
from pomdpkit.problems.intersection.experiments.rows import make_policy

pytest.importorskip("libsumo")
pytestmark = pytest.mark.sumo

_spec = importlib.util.spec_from_file_location(
    "dense_gaps", pathlib.Path(__file__).parents[1] / "benchmarks" / "dense_gaps.py")
dense_gaps = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dense_gaps)


def test_the_scan_meets_the_traffic_of_the_density_experiment():
    """The scan's world seeds give the episodes that ``simulate`` (the experiments' runner) gives from the
    experiment's episode seeds: the same cars, positions and noise, step by step."""
    cell = select_cells(EXPERIMENTS["density"], {"policy": "ttc", "turn": "right", "density": 0.9}).cells[0]
    task = plan_tasks([cell], 2, 0, EXPERIMENTS["density"].seed_by)[1]
    env = make_env(cell, {})
    policy = make_policy(cell, make_problem(cell, {}), {}, task.seed)
    history = pomdpkit.simulate(env, policy, max_steps=8, seed=task.seed, keep_beliefs=False)
    env.reset(dense_gaps.world_seeds("right", 0.9, 2)[1])
    for action, seen in zip(history.actions, history.observations, strict=True):
        again = env.step(action)[0]
        assert again.ids == seen.ids and np.array_equal(again.cars, seen.cars)


def test_an_empty_road_is_a_gap_at_once_and_dense_traffic_is_not():
    free = pomdpkit.make_env("tjunction-sumo", turn="right", density=0.0)
    result = dense_gaps.scan(free, 3, np.array([0.0, 2.0]), tail=5.0, threshold=0.5)
    assert result["first_gap"] == result["first_gap_tail"] == 0.0 and result["gaps_tail"] == 2
    assert result["least_braking"] == 0.0 and result["collisions"] == 0
    gone = dense_gaps.departure(free, 3, 0.0, tail=0.0, threshold=0.5)
    assert gone["crossed"] and not gone["collision"] and gone["braking_steps"] == 0
    dense = pomdpkit.make_env("tjunction-sumo", turn="right", density=0.9)
    seed = dense_gaps.world_seeds("right", 0.9, 1)[0]
    now = dense_gaps.departure(dense, seed, 0.0, tail=5.0, threshold=0.5)
    # Episode 0 of density 0.9: going at once makes a driver brake for 20 steps before the ego has crossed.
    assert now["crossed"] and now["braking_steps"] == 20 and now["tail_steps"] == 17
    late = dense_gaps.departure(dense, seed, 60.0, tail=5.0, threshold=0.5)
    assert not late["crossed"] and late["braking_steps"] == 0 and late["time"] == pytest.approx(60.0)
    both = dense_gaps.scan(dense, seed, np.array([0.0, 60.0]), tail=5.0, threshold=0.5)
    assert both["first_gap"] is None and both["gaps"] == 0 and both["least_braking"] == 5.0  # only t0 = 0 crosses
