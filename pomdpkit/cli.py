"""The ``pomdpkit`` command: ``list``, ``run``, and sub-commands contributed by plug-ins (``pomdpkit.commands``)."""

from __future__ import annotations

import argparse
import ast
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from . import registry
from .evaluate import evaluate


def _value(text: str):
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_settings(items: list[str]) -> tuple[dict, dict]:
    """``key=value`` pairs into (problem config, solver params): ``problem.key`` / ``solver.key``; bare keys go to
    the solver. Values are Python literals when they parse as such, strings otherwise."""
    problem, solver = {}, {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set expects key=value (e.g. --set tree_queries=1000), got {item!r}")
        target, _, name = key.rpartition(".")
        if target not in ("", "problem", "solver"):
            raise SystemExit(f"--set key {key!r}: prefix must be 'problem.' or 'solver.'")
        (problem if target == "problem" else solver)[name] = _value(text)
    return problem, solver


def _list(_args) -> int:
    for kind in ("problem", "solver", "environment"):
        print(f"{kind}s:")
        for name, text in registry.describe(kind).items():
            print(f"  {name:<16} {text}")
    return 0


def _run(args) -> int:
    problem_config, solver_params = parse_settings(args.set or [])
    problem = registry.make_problem(args.problem, **problem_config)
    solver_params.setdefault("seed", args.seed)
    policy = registry.make_solver(args.solver, **solver_params).solve(problem)
    start = time.perf_counter()
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            result = evaluate(problem, policy, args.episodes, args.max_steps, args.seed, executor=pool)
    else:
        result = evaluate(problem, policy, args.episodes, args.max_steps, args.seed)
    wall = time.perf_counter() - start
    lo, hi = result.ci95
    steps = sum(r.steps for r in result.records) / len(result.records)
    rows = [("problem", args.problem), ("solver", args.solver), ("episodes", str(len(result.records))),
            ("mean discounted return", f"{result.mean:.3f}"), ("standard error", f"{result.stderr:.3f}"),
            ("95% CI", f"{lo:.3f} .. {hi:.3f}"), ("mean steps", f"{steps:.1f}"), ("wall time (s)", f"{wall:.1f}")]
    kw, vw = max(len(k) for k, _ in rows), max(len(v) for _, v in rows)
    print(f"| {'':<{kw}} | {'value':<{vw}} |\n|{'-' * (kw + 2)}|{'-' * (vw + 2)}|")
    for k, v in rows:
        print(f"| {k:<{kw}} | {v:<{vw}} |")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    plugins = registry.registered("command")
    if argv and argv[0] in plugins:
        return int(plugins[argv[0]].load()(argv[1:]) or 0)
    parser = argparse.ArgumentParser(prog="pomdpkit", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True,
                                metavar="{list,run," + ",".join(sorted(plugins)) + "}")
    sub.add_parser("list", help="registered problems, solvers and environments").set_defaults(func=_list)
    run = sub.add_parser("run", help="evaluate a solver on a problem and print a summary table")
    run.add_argument("--problem", required=True)
    run.add_argument("--solver", required=True)
    run.add_argument("--episodes", type=int, default=100)
    run.add_argument("--max-steps", type=int, default=100)
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                     help="worker processes (results are identical for any number)")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="problem.KEY=VALUE or [solver.]KEY=VALUE, repeatable")
    run.set_defaults(func=_run)
    for name in sorted(plugins):
        sub.add_parser(name, help=f"(plug-in) see pomdpkit {name} --help", add_help=False)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (registry.UnknownNameError, TypeError, ValueError) as e:
        print(f"pomdpkit: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
