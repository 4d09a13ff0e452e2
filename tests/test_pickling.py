"""Planners pickle: process pools and Dask send them to their workers (``pomdpkit run --workers 2``, experiments).

A compiled planner holds the problem's compiled model, whose Python parts (root sampling, the state of a vector,
the observation key) must be module-level objects, not closures. The copy must also be the same planner: from the
same belief it makes the same decision with the same statistics.
"""

from __future__ import annotations

import pickle

import pytest

import pomdpkit as pk
from pomdpkit.cli import main
from pomdpkit.experiment.results import read_records, sorted_records

SOLVERS = ("rollout", "pomcp", "pomcp-dpw", "pomcpow", "pft-dpw", "ar-despot")
PROBLEMS = ("tiger", "crying-baby", "light-dark", "rocksample", "tag")


def planner_for(problem_name: str, solver_name: str):
    problem = pk.make_problem(problem_name)
    if solver_name == "ar-despot" and problem_name == "light-dark":
        pytest.skip("AR-DESPOT needs an upper bound on Light Dark (not finite and explicit)")
    return problem, pk.make_solver(solver_name, tree_queries=40, seed=5).solve(problem)


@pytest.mark.parametrize("solver_name", SOLVERS)
@pytest.mark.parametrize("problem_name", PROBLEMS)
def test_a_planner_and_its_pickled_copy_make_the_same_decision(problem_name, solver_name):
    problem, planner = planner_for(problem_name, solver_name)
    copy = pickle.loads(pickle.dumps(planner))
    assert copy.backend == planner.backend
    belief = planner.updater.initialize(problem.initial_state())
    action, info = planner.action_info(belief)
    copy_action, copy_info = copy.action_info(belief)
    assert copy_action == action
    assert copy_info["actions"] == info["actions"]


def test_a_planner_that_has_decided_still_pickles():
    problem, planner = planner_for("tiger", "pomcp")
    belief = planner.updater.initialize(problem.initial_state())
    planner.action_info(belief)
    copy = pickle.loads(pickle.dumps(planner))
    assert copy.action_info(belief)[1]["actions"] == planner.action_info(belief)[1]["actions"]


def test_pomdpkit_run_on_two_workers_with_the_default_compiled_backend(tmp_path):
    """The default backend (compiled for Tiger) on a process pool gives the records of a serial run."""
    run = ["run", "--problem", "tiger", "--solver", "pomcp", "--set", "tree_queries=50", "--episodes", "4",
           "--max-steps", "5", "--seed", "2", "--no-progress"]
    assert main([*run, "--workers", "0", "--out", str(tmp_path / "serial.jsonl")]) == 0
    assert main([*run, "--workers", "2", "--out", str(tmp_path / "pool.jsonl")]) == 0
    pool, serial = (sorted_records(read_records(tmp_path / name)) for name in ("pool.jsonl", "serial.jsonl"))
    assert pool == serial and len(pool) == 4
