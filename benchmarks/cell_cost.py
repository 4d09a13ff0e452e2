"""CPU per step of one experiment cell's first episodes, and a hash of their records: for speed changes that must
not change any episode (run it on two checkouts; equal hashes, the same episodes).

The episodes are the experiment's own (``plan_tasks``, seed 0, ``definitions.run_task``: the SUMO world, the
planning model, the policy), run one after another in this process after one untimed episode of the cell (which
compiles or loads the policy's kernels). CPU is ``time.process_time`` (SUMO included: libsumo runs in this process).
Prints one JSON line: episodes, steps, CPU seconds, ms per step, and the records' hash.

Run: ``python benchmarks/cell_cost.py [--experiment density] [--cell policy=courteous,turn=right,density=0.9]
[--episodes 3]``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time

from pomdpkit.experiment.runner import plan_tasks
from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS, experiment_config, run_task


def pick_cell(experiment, spec: str) -> dict:
    """The one cell of ``experiment`` whose parameters match ``spec`` (``KEY=VALUE,...``, values compared as text)."""
    wanted = dict(item.split("=", 1) for item in spec.split(","))
    cells = [c for c in experiment.cells if all(str(c.get(k)) == v for k, v in wanted.items())]
    if len(cells) != 1:
        raise SystemExit(f"--cell {spec!r} picks {len(cells)} cells of {experiment.name}, not one")
    return cells[0]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", default="density", choices=sorted(EXPERIMENTS))
    parser.add_argument("--cell", default="policy=courteous,turn=right,density=0.9", help="KEY=VALUE,...")
    parser.add_argument("--episodes", type=int, default=3)
    args = parser.parse_args()
    experiment = EXPERIMENTS[args.experiment]
    cell = pick_cell(experiment, args.cell)
    config = experiment_config(experiment, 0, {})
    tasks = plan_tasks([cell], args.episodes + 1, 0, seed_by=experiment.seed_by)
    run_task(config, tasks[args.episodes])  # untimed: compiles or loads the kernels
    cpu, steps, records = 0.0, 0, []
    for task in tasks[: args.episodes]:
        start = time.process_time()
        record = run_task(config, task)
        cpu += time.process_time() - start
        steps += record["steps"]
        records.append(record)
    digest = hashlib.sha256(json.dumps(records, sort_keys=True, default=str).encode()).hexdigest()[:16]
    print(json.dumps({"experiment": args.experiment, "cell": cell, "episodes": args.episodes, "steps": steps,
                      "cpu_s": round(cpu, 2), "ms_per_step": round(1e3 * cpu / steps, 2),
                      "records_sha256": digest}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
