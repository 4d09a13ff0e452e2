"""Swap solvers in one changed word: the same problem, the same evaluation, three planners.

Run: python examples/swap_solvers.py
"""

import pomdpkit as pk

problem = pk.make_problem("crying-baby")
for name in ("random", "rollout", "pomcp", "pomcp-dpw"):
    params = {} if name == "random" else {"tree_queries": 200, "depth": 10}
    planner = pk.make_solver(name, seed=0, **params).solve(problem)  # <- only `name` changes
    result = pk.evaluate(problem, planner, episodes=20, max_steps=30, seed=1)
    lo, hi = result.ci95
    print(f"{name:<10} mean discounted return {result.mean:8.2f}   95% CI [{lo:7.2f}, {hi:7.2f}]")
