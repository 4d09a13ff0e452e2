"""What leaving departed cars out of the search (``TJunction.drop_departed_cars``, ``planning/departed.py``) saves in
dense traffic: the beliefs of one TTC episode of the ``density`` experiment per turn (density ``--density``, seed 0,
its first episode, real SUMO), every third one up to ``--beliefs``, decided by each planner row with the option on
and off, alternating in ``--rounds`` rounds in this process (one planner reset before each decision).

Prints JSON lines: per turn the cars tracked and kept per belief, then per row the median CPU per decision (ms)
of each round, on and off, and the ratio of the medians.

Run: ``python benchmarks/departed_cars.py [--density 0.9] [--rows courteous pomcp] [--rounds 3]``.
"""

from __future__ import annotations

import argparse
import json
import time

import attrs
import numpy as np

import pomdpkit
from pomdpkit.experiment.runner import plan_tasks
from pomdpkit.problems.intersection.experiments.definitions import (
    EXPERIMENTS,
    experiment_config,
)
from pomdpkit.problems.intersection.experiments.episodes import make_env, make_problem
from pomdpkit.problems.intersection.experiments.rows import PLANNER_ROWS, ROWS, make_policy
from pomdpkit.problems.intersection.planning.departed import departed_cars


def dense_beliefs(turn: str, density: float, count: int):
    """The planning model and ``count`` beliefs (every third step) of the density experiment's first TTC episode."""
    experiment = EXPERIMENTS["density"]
    cells = [c for c in experiment.cells if c["policy"] == "ttc" and c["density"] == density and c["turn"] == turn]
    if not cells:
        raise SystemExit(f"the density experiment has no TTC cell at density {density}")
    config = experiment_config(experiment, 0, {})
    task = plan_tasks(cells, 1, 0, seed_by=experiment.seed_by)[0]
    problem = make_problem(task.params, config["problem"])
    env = make_env(task.params, config["env"])
    history = pomdpkit.simulate(env, make_policy(task.params, problem, config, task.seed),
                                updater=problem.default_updater(), max_steps=env.max_steps + 1, seed=task.seed)
    env.close()
    return problem, history.beliefs[:-1][::3][:count]


def median_ms(planner, beliefs) -> float:
    cpu = []
    for belief in beliefs:
        planner.reset()
        start = time.process_time()
        planner.action_info(belief)
        cpu.append(time.process_time() - start)
    return 1e3 * float(np.median(cpu))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--density", type=float, default=0.9)
    parser.add_argument("--turns", nargs="+", default=["right", "left"], choices=["right", "left"])
    parser.add_argument("--rows", nargs="+", default=["courteous", "pomcp"], choices=sorted(PLANNER_ROWS))
    parser.add_argument("--beliefs", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    for turn in args.turns:
        problem, beliefs = dense_beliefs(turn, args.density, args.beliefs)
        kept = [int((~departed_cars(problem, *b.tracks.combined())).sum()) for b in beliefs]  # what "on" keeps
        print(json.dumps({"kind": "beliefs", "turn": turn, "density": args.density,
                          "cars": [b.n_cars for b in beliefs], "kept": kept}), flush=True)
        models = {"on": attrs.evolve(problem, drop_departed_cars=True), "off": problem}
        for name in args.rows:
            planners = {label: ROWS[name].build(model, 1) for label, model in models.items()}
            for planner in planners.values():
                planner.action_info(beliefs[0])  # compile / load the kernels outside the timing
            rounds: dict[str, list[float]] = {"on": [], "off": []}
            for k in range(args.rounds):
                for label in ("on", "off") if k % 2 == 0 else ("off", "on"):
                    rounds[label].append(round(median_ms(planners[label], beliefs), 2))
            print(json.dumps({"kind": "row", "turn": turn, "row": name, "on_ms": rounds["on"], "off_ms": rounds["off"],
                              "off_over_on": round(float(np.median(rounds["off"]) / np.median(rounds["on"])), 2)}),
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
