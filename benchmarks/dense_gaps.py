"""How often dense SUMO traffic offers a gap the ego can take without making anyone brake (issue 16, item 3).

For each episode of the ``density`` experiment's cell (its seeds: the same traffic as every policy meets in episode
i), the ego waits on the stop line until a departure time t0, then accelerates at the planning model's largest
acceleration (``max(ACCELERATIONS)``, 2 m/s^2, up to the speed limit) until it has crossed. Each t0 of a grid is a
separate run of the real SUMO world (libsumo, the project's network and traffic), so the other drivers react to
the ego as they do in the experiments. A departure *takes a gap* when it crosses without a collision and no car in
the scene decelerates harder than the metric's threshold (0.5 m/s^2) from t0 until the crossing (what the
episode's ``braking_time`` counts) and, stricter, until ``--tail`` seconds after it (the braking an ego that has
crossed still imposes on the drivers behind it, which the metric no longer sees; the ego keeps accelerating).

Prints one JSON line per episode ({"episode", "seed", "first_gap", "first_gap_tail", "gaps", "gaps_tail",
"departures", "collisions", "least_braking"}: the first t0 that takes a gap, or null, how many of the grid's
departures do, how many collide, and the least braking time (s, as the metric counts it) of a departure that
crosses) and a summary line: the share of episodes with a gap and the median first t0, for both criteria, and the
least braking time averaged over the episodes (over all, and over the 90 % with the least): what a policy that
departs so would impose at best, crossing in every episode or in 90 % of them.
Run: ``nice -n 10 python benchmarks/dense_gaps.py --episodes 50 --step 1`` (one SUMO run per departure).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import pomdpkit
from pomdpkit.experiment.runner import plan_tasks
from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS
from pomdpkit.problems.intersection.reward import ACCELERATIONS
from pomdpkit.problems.intersection.sumo.env import DT, EGO_ID
from pomdpkit.simulate import episode_rngs

GO = max(ACCELERATIONS)
"""m/s^2: the ego's acceleration once it leaves the stop line."""


def world_seeds(turn: str, density: float, episodes: int, base_seed: int = 0) -> list[int]:
    """The SUMO world's seeds (``env.reset(seed)``) of episodes 0..episodes-1 of the ``density`` experiment's cell
    (turn, density): ``simulate`` derives them from the episodes' seeds, as it does the policy's."""
    experiment = EXPERIMENTS["density"]
    cells = [c for c in experiment.cells if c["turn"] == turn and c["density"] == density][:1]
    if not cells:
        raise ValueError(f"the density experiment has no cell with turn {turn} and density {density}")
    return [episode_rngs(t.seed)[0] for t in plan_tasks(cells, episodes, base_seed, experiment.seed_by)]


def departure(env, seed: int, t0: float, tail: float, threshold: float) -> dict:
    """One run: the ego waits until ``t0`` (s) and then goes; what happened from t0 on.

    Returns {"collision", "crossed", "braking_steps" (steps from t0 to the crossing with a car braking harder than
    ``threshold`` m/s^2), "tail_steps" (the same over the ``tail`` seconds after the crossing), "time" (s, the
    crossing or the episode's end)}.
    """
    env.reset(seed)
    info, done, braking, step = {}, False, 0, 0
    while not done:
        moving = step * DT >= t0 - 1e-9
        _, _, done, info = env.step(GO if moving else 0.0)
        step += 1
        if not moving:
            braking = int(round(info["braking_time"] / DT))  # braking before t0: not the ego's doing
    result = {"collision": bool(info["collision"]), "crossed": bool(info["success"]),
              "braking_steps": int(round(info["braking_time"] / DT)) - braking, "time": info["time"], "tail_steps": 0}
    if result["crossed"] and tail > 0:
        result["tail_steps"] = _tail_braking(env, tail, threshold)
    return result


def _tail_braking(env, tail: float, threshold: float) -> int:
    """Steps over ``tail`` s after the crossing with a car in sensor range braking harder than ``threshold``; the
    ego keeps accelerating on its exit lane (SUMO stepped directly: the episode is over for the environment)."""
    traci = env._traci
    vehicle, steps = traci.vehicle, 0
    for _ in range(int(round(tail / DT))):
        if EGO_ID in vehicle.getIDList():
            vehicle.setSpeed(EGO_ID, min(vehicle.getSpeed(EGO_ID) + GO * DT, env.config.max_speed))
        traci.simulation.step()
        a = [vehicle.getAcceleration(i) for i in vehicle.getIDList()
             if i != EGO_ID and np.hypot(*vehicle.getPosition(i)) <= env.config.sensor_range]
        steps += bool(a) and min(a) < -threshold
    return steps


def scan(env, seed: int, departures: np.ndarray, tail: float, threshold: float) -> dict:
    """Every departure time of ``departures`` (s) in one episode: the first that takes a gap, by both criteria."""
    runs = [departure(env, seed, float(t0), tail, threshold) for t0 in departures]
    clean = [r["crossed"] and r["braking_steps"] == 0 for r in runs]
    clean_tail = [c and r["tail_steps"] == 0 for c, r in zip(clean, runs, strict=True)]
    return {"seed": seed, "first_gap": _first(departures, clean), "first_gap_tail": _first(departures, clean_tail),
            "gaps": int(sum(clean)),
            "gaps_tail": int(sum(clean_tail)), "departures": len(runs),
            "collisions": int(sum(r["collision"] for r in runs)),
            "least_braking": min((r["braking_steps"] * DT for r in runs if r["crossed"]), default=None)}


def _first(departures: np.ndarray, ok: list[bool]) -> float | None:
    return float(departures[ok.index(True)]) if True in ok else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--turn", default="right", choices=("right", "left"))
    parser.add_argument("--density", type=float, default=0.9)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0, help="the experiment's base seed")
    parser.add_argument("--step", type=float, default=1.0, help="s between departure times")
    parser.add_argument("--first", type=float, default=0.0, help="s, the first departure time")
    parser.add_argument("--latest", type=float, default=50.0,
                        help="s, the last departure time (it must leave time to cross before the 60 s time limit)")
    parser.add_argument("--tail", type=float, default=5.0, help="s watched after the crossing")
    args = parser.parse_args()
    env = pomdpkit.make_env("tjunction-sumo", turn=args.turn, density=args.density)
    threshold = env.config.braking_threshold
    departures = np.arange(args.first, args.latest + 1e-9, args.step)
    start, results = time.process_time(), []
    for episode, seed in enumerate(world_seeds(args.turn, args.density, args.episodes, args.seed)):
        results.append({"episode": episode, **scan(env, seed, departures, args.tail, threshold)})  # "seed": the world's
        print(json.dumps(results[-1]), flush=True)
    summary = {"turn": args.turn, "density": args.density, "episodes": len(results), "first": args.first,
               "step": args.step, "latest": args.latest, "tail": args.tail,
               "cpu_s": round(time.process_time() - start, 1)}
    for key in ("first_gap", "first_gap_tail"):
        firsts = [r[key] for r in results if r[key] is not None]
        summary[f"share_{key}"] = len(firsts) / len(results)
        summary[f"median_{key}"] = float(np.median(firsts)) if firsts else None
    least = sorted(r["least_braking"] for r in results if r["least_braking"] is not None)
    summary["crossable"] = len(least)
    summary["mean_least_braking"] = float(np.mean(least)) if least else None
    ninety = int(np.ceil(0.9 * len(results)))
    summary["mean_least_braking_best_90"] = float(np.mean(least[:ninety])) if len(least) >= ninety else None
    summary["open_share"] = sum(r["gaps"] for r in results) / sum(r["departures"] for r in results)
    summary["open_share_tail"] = sum(r["gaps_tail"] for r in results) / sum(r["departures"] for r in results)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
