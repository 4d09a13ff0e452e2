"""The compiled POMCP-DPW decides as the Python one: root values and chosen-action frequencies, side by side.

For each of ``--scenes`` contested T-junction beliefs (model scenes with ``--cars`` cars, as in
``intersection_decision.py``, in which some car's TTC is within the paper's 4.5 s: elsewhere the ego just drives
and every decision is the same), ``--decisions`` decisions per backend with the paper's planner (2000 queries,
depth 15, TTC rollouts), seeds 0..D-1. Prints one JSON line per scene and backend with the mean root value
(visit-weighted mean return over the root's actions) and its 95 % confidence interval, the frequency of each
chosen action with its 95 % interval, and a line with the difference of the mean root values (numba - python)
and its interval. Run: ``python benchmarks/backend_equivalence.py`` (a few minutes: the Python backend is slow).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from intersection_decision import model_beliefs

from pomdpkit.problems.intersection import TTCPolicy, paper_planner


def decide(problem, belief, backend: str, decisions: int, queries: int) -> tuple[np.ndarray, np.ndarray]:
    """Root values (decisions,) and chosen-action indices (decisions,)."""
    values, chosen = [], []
    for seed in range(decisions):
        action, info = paper_planner(problem, seed=seed, tree_queries=queries, backend=backend).action_info(belief)
        n = np.array([x["n"] for x in info["actions"]])
        q = np.array([x["q"] for x in info["actions"]])
        values.append(float((n * q).sum() / n.sum()))
        chosen.append(problem.actions().index(action))
    return np.array(values), np.array(chosen)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cars", type=int, default=4)
    parser.add_argument("--scenes", type=int, default=3)
    parser.add_argument("--decisions", type=int, default=200)
    parser.add_argument("--queries", type=int, default=2000)
    args = parser.parse_args()
    problem, candidates = model_beliefs(args.cars, 20 * args.scenes, seed=args.cars)
    ttc = TTCPolicy(problem)
    beliefs = [b for b in candidates if ttc.min_ttc(b) <= ttc.threshold][: args.scenes]
    for scene, belief in enumerate(beliefs):
        means = {}
        for backend in ("numba", "python"):
            values, chosen = decide(problem, belief, backend, args.decisions, args.queries)
            se = values.std(ddof=1) / math.sqrt(len(values))
            means[backend] = (values.mean(), se)
            frequencies = {}
            for k, action in enumerate(problem.actions()):
                p = float((chosen == k).mean())
                half = 1.96 * math.sqrt(max(p * (1 - p), 1e-12) / len(chosen))
                frequencies[str(action)] = [round(p, 3), round(max(p - half, 0.0), 3), round(min(p + half, 1.0), 3)]
            print(json.dumps({"scene": scene, "backend": backend, "decisions": len(values),
                              "root_value": round(float(values.mean()), 3),
                              "root_value_ci95": [round(float(values.mean() - 1.96 * se), 3),
                                                  round(float(values.mean() + 1.96 * se), 3)],
                              "action_frequency_ci95": frequencies}), flush=True)
        diff = means["numba"][0] - means["python"][0]
        se = math.hypot(means["numba"][1], means["python"][1])
        print(json.dumps({"scene": scene, "root_value_difference": round(float(diff), 3),
                          "ci95": [round(float(diff - 1.96 * se), 3), round(float(diff + 1.96 * se), 3)]}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
