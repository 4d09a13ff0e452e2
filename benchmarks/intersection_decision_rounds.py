"""Many paper-preset decisions in one process, for speed changes that must not change decisions: ``--rounds``
rounds over the 30 model scenes of ``intersection_decision.py`` (its ``model_beliefs`` and ``make_planner``, one
planner reset before each decision). Prints one JSON line per ``--cars``: mean and median CPU per decision (ms),
``median_best_cpu_ms`` (the median over the scenes of each scene's least CPU over the rounds: the same decision
each round, so its least time is the one least disturbed by other work on the machine), the first 30 actions
and a hash of all of them (equal on two checkouts: the same decisions).

Run: ``python benchmarks/intersection_decision_rounds.py [--cars 4 6] [--rounds 50]``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time

import numpy as np
from intersection_decision import make_planner, model_beliefs


def rounds(n_cars: int, count: int) -> dict:
    problem, beliefs = model_beliefs(n_cars, 30, seed=n_cars)
    planner = make_planner(problem, "preset", 2000, "numba")
    planner.action_info(beliefs[0])  # compile / load the kernels outside the timing
    actions, cpu = [], []
    for _ in range(count):
        for belief in beliefs:
            planner.reset()
            start = time.process_time()
            action, _ = planner.action_info(belief)
            cpu.append(time.process_time() - start)
            actions.append(float(action))
    digest = hashlib.sha256(np.array(actions).tobytes()).hexdigest()[:16]
    best = np.array(cpu).reshape(count, len(beliefs)).min(axis=0)
    return {"kind": "rounds", "n_cars": n_cars, "decisions": len(cpu), "mean_cpu_ms": round(1e3 * np.mean(cpu), 3),
            "median_cpu_ms": round(1e3 * np.median(cpu), 3), "median_best_cpu_ms": round(1e3 * np.median(best), 3),
            "first_30": actions[:30], "actions_sha256": digest}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cars", type=int, nargs="+", default=[4, 6])
    parser.add_argument("--rounds", type=int, default=50)
    args = parser.parse_args()
    for n in args.cars:
        print(json.dumps(rounds(n, args.rounds)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
