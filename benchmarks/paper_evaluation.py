"""The seed paper's whole evaluation, timed: its tables, Fig. 5 (threshold), Fig. 6 (tradeoff) and Fig. 7
(density), each with the paper's rows only, at ``--episodes`` per cell or point (the paper's 1000), one
``pomdpkit experiment`` command after another with ``--workers``.

The paper's rows: Tables II and III hold its POMCP-DPW, TTC and random policies on both turns (``tables --only
policy=pomcp --only policy=ttc --only policy=random``); Fig. 5 and Fig. 6 are the whole ``threshold`` and
``tradeoff`` sweeps; Fig. 7 has TTC and POMCP-DPW on the right turn (``density --only turn=right --only policy=ttc
--only policy=pomcp``). The rows this project added (the improved, courteous and POMCPOW planners, the left turn's
density sweep) are not the paper's and are left out.

Each experiment writes ``OUT/NAME/NAME.jsonl`` (and its report); a rerun resumes, so a wall time is only an
experiment's whole time when its file was empty at the start (``"resumed"`` says how many episodes were already
there). Each experiment takes the episodes the earlier ones already ran (``--reuse`` of their files,
:data:`REUSE`: the trade-off's 50 TTC points are the threshold sweep's, its point at cost 5 and density's points
at 0.2 are the tables' cells); ``--no-reuse`` runs every episode. Prints a JSON line per experiment (wall
seconds, episodes, episodes taken from the earlier ones) and one with the sum. Run:
``python benchmarks/paper_evaluation.py [--episodes 1000] [--workers 2] [--out results/paper]``.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import time

PAPER_ROWS = {
    "tables": ["policy=pomcp", "policy=ttc", "policy=random"],
    "threshold": [],
    "tradeoff": [],
    "density": ["turn=right", "policy=ttc", "policy=pomcp"],
}

REUSE = {"tables": [], "threshold": ["tables"], "tradeoff": ["tables", "threshold"], "density": ["tables"]}
"""The earlier experiments whose episodes each one takes (the files they share cells with: reading one costs ~0.2 ms
an episode, ~11 s for the threshold sweep's 50000)."""


def episodes_in(path: pathlib.Path) -> int:
    """Lines (episodes) in a results file, 0 when it does not exist."""
    if not path.exists():
        return 0
    with path.open() as lines:
        return sum(1 for _ in lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="results/paper")
    parser.add_argument("--experiments", nargs="+", default=list(PAPER_ROWS), choices=list(PAPER_ROWS))
    parser.add_argument("--no-reuse", action="store_true", help="run every episode, even those run before")
    args = parser.parse_args()
    total = 0.0
    for name in PAPER_ROWS:
        if name not in args.experiments:
            continue
        out = pathlib.Path(args.out) / name
        results = out / f"{name}.jsonl"
        before = episodes_in(results)
        command = [sys.executable, "-m", "pomdpkit.cli", "experiment", name, "--episodes", str(args.episodes),
                   "--workers", str(args.workers), "--out", str(out), "--no-progress"]
        for item in PAPER_ROWS[name]:
            command += ["--only", item]
        for source in [] if args.no_reuse else REUSE[name]:
            path = pathlib.Path(args.out) / source / f"{source}.jsonl"
            if path.exists():
                command += ["--reuse", str(path)]
        start = time.perf_counter()
        output = subprocess.run(command, check=True, stdout=subprocess.PIPE, text=True).stdout
        wall = time.perf_counter() - start
        total += wall
        taken = sum(int(line.split()[1]) for line in output.splitlines() if line.startswith("took "))
        print(json.dumps({"kind": "experiment", "experiment": name, "wall_s": round(wall, 1),
                          "episodes": episodes_in(results), "resumed": before, "taken": taken,
                          "command": " ".join(command[1:])}), flush=True)
    print(json.dumps({"kind": "total", "wall_s": round(total, 1), "wall_min": round(total / 60, 1)}), flush=True)


if __name__ == "__main__":
    main()
