"""Count how often a T-junction planner picks an action that collides with certainty (issue 16).

The scenes are ``tests/test_tjunction_policies.py``'s: the ego entering the near lane of the left turn with a car
coming, where braking or holding the speed collides on every noise-free continuation and only accelerating
escapes. For each scene and each seed in ``--seeds``, a fresh planner (``improved_planner`` with the ``--set``
settings) picks one action from the scene's belief; a pick is doomed when it is one of those actions.

Prints one JSON line per scene: {"scene": ..., "doomed": count, "overridden": how many picks the safety check
replaced, "seeds": n, "picks": {action: count}, "cpu_s": ...}.
Run: ``python benchmarks/doomed_picks.py --seeds 150`` (each pick is one 2000-query search);
``--set safety_check=False`` measures the search alone, ``--set criterion=normalized-ucb --set
exploration_constant=1`` another exploration.
"""

from __future__ import annotations

import argparse
import ast
import json
import time
from collections import Counter

from pomdpkit.problems.intersection import TJunction, improved_planner
from pomdpkit.problems.intersection.planning.scenes import certain_collision, scene_belief, scene_state

SCENES = [(13.0, 4.0, -22.0), (14.0, 5.0, -18.0), (15.0, 4.0, -18.0)]
"""(ego arc length s in m, ego speed in m/s, the car's x in m at 12 m/s on the near lane) per scene."""


def parse_settings(pairs: list[str]) -> dict:
    """``KEY=VALUE`` pairs as keywords, each value a Python literal or else a string."""
    settings = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        try:
            settings[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            settings[key] = value
    return settings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=150, help="planner seeds 0..N-1 per scene")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="an improved_planner setting, e.g. exploration_constant=5")
    args = parser.parse_args()
    problem = TJunction(turn="left")
    settings = parse_settings(args.set)
    for ego_s, ego_v, car_x in SCENES:
        scene = scene_state(ego_s, ego_v, [[car_x, 12.0, 0.0, -1.6, 0.0, 0.0]])  # driving east at 12 m/s
        doomed = {a for a in problem.actions() if certain_collision(problem, scene, a)}
        start = time.process_time()
        picks, overridden = Counter(), 0
        for seed in range(args.seeds):
            action, info = improved_planner(problem, seed=seed, **settings).action_info(scene_belief(problem, scene))
            picks[action] += 1
            overridden += "overridden" in info
        print(json.dumps({"scene": [ego_s, ego_v, car_x], "settings": args.set, "doomed_actions": sorted(doomed),
                          "doomed": sum(n for a, n in picks.items() if a in doomed), "overridden": overridden,
                          "seeds": args.seeds,
                          "picks": {str(a): n for a, n in sorted(picks.items())},
                          "cpu_s": round(time.process_time() - start, 1)}), flush=True)


if __name__ == "__main__":
    main()
