"""benchmarks/dense_gaps.py in the real SUMO world: the experiment's seeds, and departures into free and dense
traffic."""

import importlib.util
import pathlib

import attrs
import numpy as np
import pytest

import pomdpkit
from pomdpkit.experiment.executors import SerialExecutor
from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS, run_experiment, select_cells

pytest.importorskip("libsumo")
pytestmark = pytest.mark.sumo

_spec = importlib.util.spec_from_file_location(
    "dense_gaps", pathlib.Path(__file__).parents[1] / "benchmarks" / "dense_gaps.py")
dense_gaps = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dense_gaps)


def test_the_scan_meets_the_traffic_of_the_density_experiment(tmp_path):
    cell = select_cells(EXPERIMENTS["density"], {"policy": "ttc", "turn": "right", "density": 0.9})
    records = run_experiment(attrs.evolve(cell, cells=cell.cells), 2, tmp_path, SerialExecutor(), progress=False)
    by_episode = {r["episode"]: r["seed"] for r in records}
    assert dense_gaps.episode_seeds("right", 0.9, 2) == [by_episode[0], by_episode[1]]


def test_an_empty_road_is_a_gap_at_once_and_dense_traffic_is_not():
    free = pomdpkit.make_env("tjunction-sumo", turn="right", density=0.0)
    result = dense_gaps.scan(free, 3, np.array([0.0, 2.0]), tail=5.0, threshold=0.5)
    assert result["first_gap"] == result["first_gap_tail"] == 0.0 and result["gaps_tail"] == 2
    assert result["least_braking"] == 0.0 and result["collisions"] == 0
    gone = dense_gaps.departure(free, 3, 0.0, tail=0.0, threshold=0.5)
    assert gone["crossed"] and not gone["collision"] and gone["braking_steps"] == 0
    dense = pomdpkit.make_env("tjunction-sumo", turn="right", density=0.9)
    seed = dense_gaps.episode_seeds("right", 0.9, 1)[0]
    now = dense_gaps.departure(dense, seed, 0.0, tail=5.0, threshold=0.5)
    # Episode 0 of density 0.9: going at once makes a driver brake for 20 steps before the ego has crossed.
    assert now["crossed"] and now["braking_steps"] == 20 and now["tail_steps"] == 3
    late = dense_gaps.departure(dense, seed, 60.0, tail=5.0, threshold=0.5)
    assert not late["crossed"] and late["braking_steps"] == 0 and late["time"] == pytest.approx(60.0)
    both = dense_gaps.scan(dense, seed, np.array([0.0, 60.0]), tail=5.0, threshold=0.5)
    assert both["first_gap"] is None and both["gaps"] == 0 and both["least_braking"] == 5.0  # only t0 = 0 crosses
