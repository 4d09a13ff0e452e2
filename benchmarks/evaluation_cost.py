"""Cost of the paper's whole evaluation (``pomdpkit experiment tables|threshold|tradeoff|density``) at its 1000
episodes per cell or point, estimated from a sample of episodes run in this process.

For each experiment and each policy in it, ``--cells`` of that policy's cells (spread evenly over its list, so over
turns, densities, thresholds or action costs) each run their first ``--episodes`` episodes (the experiment's own
seeds, ``plan_tasks``; after one untimed episode of the policy, which compiles its kernels), one after another in
this process with the experiment's episode function (``definitions.run_task``: the SUMO world, the planning
model, the policy). Each episode's CPU time (``time.process_time``, SUMO included: libsumo runs in this process)
and wall time are recorded. The estimate of an
experiment is, per policy, the mean CPU time per sampled episode times that policy's episodes at 1000 per cell,
summed; the wall estimate with ``--workers`` W is that CPU total over W (the episodes are independent and CPU-bound;
it assumes W free cores). A SUMO world is built once per (turn, density) in a process, so its start-up is counted
once per sampled cell here and once per worker and cell in a real run: negligible at 1000 episodes.

Prints JSON lines: ``{"kind": "policy", ...}`` per experiment and policy, ``{"kind": "experiment", ...}`` per
experiment and ``{"kind": "total", ...}``. Run:
``python benchmarks/evaluation_cost.py [--experiments tables threshold tradeoff density] [--episodes 5] [--cells 4]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pomdpkit.experiment.runner import plan_tasks
from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS, experiment_config, run_task

PAPER_EPISODES = 1000


def spread(items: list, count: int) -> list:
    """``count`` items of ``items`` at evenly spaced indices (first and last included), all when fewer."""
    if len(items) <= count:
        return list(items)
    return [items[round(k * (len(items) - 1) / (count - 1))] for k in range(count)] if count > 1 else [items[0]]


def sample_policy(name: str, policy: str, cells: int, episodes: int, seed: int) -> dict:
    """Run the sampled episodes of ``policy`` in experiment ``name``; its per-episode CPU and wall times."""
    experiment = EXPERIMENTS[name]
    own = [c for c in experiment.cells if c.get("policy") == policy]
    config = experiment_config(experiment, seed, {})
    cpu, wall, steps, picked = [], [], [], spread(own, cells)
    # one untimed episode first: it compiles (or loads) the policy's kernels, which a run does once per worker
    run_task(config, plan_tasks([picked[0]], episodes + 1, seed, seed_by=experiment.seed_by)[episodes])
    for cell in picked:
        for task in plan_tasks([cell], episodes, seed, seed_by=experiment.seed_by):
            start, cpu_start = time.perf_counter(), time.process_time()
            record = run_task(config, task)
            cpu.append(time.process_time() - cpu_start)
            wall.append(time.perf_counter() - start)
            steps.append(record["steps"])
    total_episodes = len(own) * PAPER_EPISODES
    return {"kind": "policy", "experiment": name, "policy": policy, "cells": len(own),
            "sampled_cells": [{k: v for k, v in c.items() if k != "policy"} for c in picked],
            "sampled_episodes": len(cpu), "mean_cpu_s": round(float(np.mean(cpu)), 4),
            "mean_wall_s": round(float(np.mean(wall)), 4), "mean_steps": round(float(np.mean(steps)), 1),
            "cpu_ms_per_step": round(1e3 * float(np.sum(cpu) / np.sum(steps)), 2),
            "episodes_at_1000": total_episodes,
            "estimated_cpu_h": round(total_episodes * float(np.mean(cpu)) / 3600, 3)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiments", nargs="+", default=["tables", "threshold", "tradeoff", "density"],
                        choices=["tables", "threshold", "tradeoff", "density"])
    parser.add_argument("--policies", nargs="+", default=None, help="only these policies (default: all)")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per sampled cell")
    parser.add_argument("--cells", type=int, default=4, help="sampled cells per policy and experiment")
    parser.add_argument("--workers", type=int, default=2, help="workers the wall estimate assumes")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    total_cpu_h = 0.0
    for name in args.experiments:
        cpu_h = 0.0
        for policy in EXPERIMENTS[name].policies:
            if args.policies and policy not in args.policies:
                continue
            line = sample_policy(name, policy, args.cells, args.episodes, args.seed)
            cpu_h += line["estimated_cpu_h"]
            print(json.dumps(line), flush=True)
        total_cpu_h += cpu_h
        print(json.dumps({"kind": "experiment", "experiment": name, "estimated_cpu_h": round(cpu_h, 3),
                          "estimated_wall_min": round(60 * cpu_h / args.workers, 1), "workers": args.workers}),
              flush=True)
    print(json.dumps({"kind": "total", "experiments": args.experiments, "estimated_cpu_h": round(total_cpu_h, 3),
                      "estimated_wall_min": round(60 * total_cpu_h / args.workers, 1), "workers": args.workers}),
          flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
