"""The ``pomdpkit`` command: ``list``, ``run``, ``tree`` and sub-commands contributed by plug-ins
(``pomdpkit.commands``).

Bad input never ends in a traceback: it is reported as one line ``error: ...`` naming the fix, with exit status 2
(:class:`UsageError`). Plug-in commands report theirs the same way by raising :class:`UsageError` inside a function
wrapped with :func:`command`. Output piped into a reader that stops early (``pomdpkit ... | head``) is dropped
quietly: the command still finishes its work (files it writes are written).
"""

from __future__ import annotations

import argparse
import ast
import functools
import math
import os
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

from . import registry
from ._version import __version__
from .experiment.evaluate import Evaluation, evaluate
from .experiment.executors import TaskError, make_executor
from .experiment.results import ResultsFileError, plain_config


class UsageError(Exception):
    """Bad input to a command: reported as the single line ``error: MESSAGE`` with exit status 2, no traceback.

    The message names what is wrong and how to fix it.
    """


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are :class:`UsageError` (one line, exit status 2) instead of a usage
    block followed by ``prog: error: ...``."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        raise UsageError(f"{message} (see {self.prog} --help)")


def report_usage_error(error: BaseException, stream: TextIO | None = None) -> int:
    """Print ``error: MESSAGE`` as one line on ``stream`` (default stderr); return the exit status 2."""
    text = " ".join(str(error).split("\n"))
    print(f"error: {text}", file=stream if stream is not None else sys.stderr)
    return 2


def command(function: Callable[[list[str]], int | None]) -> Callable[[list[str]], int]:
    """Wrap a command ``function(argv) -> exit status`` so that a :class:`UsageError` it raises is printed as one
    line ``error: ...`` and returns 2, whether the command runs through ``pomdpkit`` or is called directly."""

    @functools.wraps(function)
    def run(argv: list[str]) -> int:
        try:
            return int(function(list(argv)) or 0)
        except UsageError as error:
            return report_usage_error(error)

    return run


# --- values on the command line ------------------------------------------------------------------------------
_FLOAT_WORDS = {"inf": math.inf, "+inf": math.inf, "-inf": -math.inf, "nan": math.nan}
_WORDS = {**_FLOAT_WORDS, "true": True, "false": False, "none": None, "null": None}  # as JSON and shells write them


def parse_value(text: str) -> Any:
    """A ``--set`` value: a Python literal where the text is one, else the text itself.

    A number written with an exponent that is a whole number (``1e3``) is the integer (1000), so that it fits an
    integer parameter such as ``tree_queries``; ``inf``, ``-inf`` and ``nan`` are floats; ``true``, ``false``,
    ``none`` and ``null`` in any case are True, False and None.
    """
    if text.strip().lower() in _WORDS:
        return _WORDS[text.strip().lower()]
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return text
    if isinstance(value, float) and "e" in text.lower() and math.isfinite(value) and value.is_integer():
        return int(value)
    return value


def _whole_number(text: str) -> int | None:
    value = parse_value(text)
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def integer(minimum: int, note: str = "") -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``minimum`` (``1e3`` accepted); ``note`` explains the bound."""

    def parse(text: str) -> int:
        value = _whole_number(text)
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}{note}, got {text!r}")
        return value

    parse.__name__ = "integer"
    return parse


def number(low: float, high: float = math.inf, unit: str = "", low_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in ``[low, high]`` (``(low, high]`` with ``low_open``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        above = value > low if low_open else value >= low
        if not (math.isfinite(value) and above and value <= high):
            bound = (f"> {low:g}" if low_open else f">= {low:g}") if high == math.inf else \
                f"in {'(' if low_open else '['}{low:g}, {high:g}]"
            raise argparse.ArgumentTypeError(f"must be a number {bound}{unit}, got {text!r}")
        return value

    parse.__name__ = "number"
    return parse


def parse_settings(items: Sequence[str]) -> tuple[dict, dict]:
    """``key=value`` pairs into (problem config, solver params): ``problem.key`` / ``solver.key``; bare keys go to
    the solver. Values as in :func:`parse_value`."""
    problem, solver = {}, {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--set expects KEY=VALUE (e.g. --set tree_queries=1000), got {item!r}")
        target, _, name = key.rpartition(".")
        if target not in ("", "problem", "solver") or not name:
            raise UsageError(f"--set {item}: the key must be NAME, solver.NAME or problem.NAME")
        (problem if target == "problem" else solver)[name] = parse_value(text)
    return problem, solver


# --- the commands ---------------------------------------------------------------------------------------------
def _list(_args) -> int:
    for kind in ("problem", "solver", "environment"):
        print(f"{kind}s:")
        for name, text in registry.describe(kind).items():
            print(f"  {name:<16} {text}")
    return 0


def _build(what: str, build: Callable[[], Any]) -> Any:
    """``build()``, with a configuration error (unknown name, bad value) turned into a :class:`UsageError`."""
    try:
        return build()
    except (registry.UnknownNameError, TypeError, ValueError) as error:
        raise UsageError(f"{what}: {error}") from None


def _run(args) -> int:
    problem_config, solver_params = parse_settings(args.set or [])
    problem = _build(f"--problem {args.problem}", lambda: registry.make_problem(args.problem, **problem_config))
    solver_params.setdefault("seed", args.seed)
    solver = _build(f"--solver {args.solver}", lambda: registry.make_solver(args.solver, **solver_params))
    policy = _build(f"--solver {args.solver}", lambda: solver.solve(problem))
    try:
        executor = make_executor(0 if args.workers <= 1 else args.workers, args.scheduler)
    except (ImportError, ConnectionError, ValueError) as error:
        raise UsageError(f"--scheduler {args.scheduler}: {error}") from None
    # what the episodes depend on (the worker count does not): a results file of anything else is refused
    config = {"command": "run", "problem": args.problem, "solver": args.solver,
              "settings": {"problem": problem_config, "solver": solver_params},
              "problem_fields": plain_config(problem), "solver_fields": plain_config(solver)}
    saved = f"every finished episode is saved in {args.out}; run the same command to resume" if args.out else ""
    start = time.perf_counter()
    try:
        with executor:
            result = evaluate(problem, policy, args.episodes, args.max_steps, args.seed, executor=executor,
                              progress=False if args.no_progress else None, label=f"{args.problem}/{args.solver}",
                              out=args.out, config=config, notify=lambda note: print(note, file=sys.stderr))
    except ResultsFileError as error:
        raise UsageError(f"--out {args.out}: {error}") from None
    except TaskError as error:
        traceback.print_exception(error.__cause__, file=sys.stderr)
        print(f"error: {error}" + (f"\n{saved}" if saved else ""), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"\ninterrupted{': ' + saved if saved else ''}", file=sys.stderr)
        return 130
    _print_summary(args, result, time.perf_counter() - start)
    return 0


def _print_summary(args, result: Evaluation, wall: float) -> None:
    lo, hi = result.ci95
    steps = sum(r.steps for r in result.records) / len(result.records)
    rows = [("problem", args.problem), ("solver", args.solver), ("episodes", str(len(result.records))),
            ("mean discounted return", f"{result.mean:.3f}"), ("standard error", f"{result.stderr:.3f}"),
            ("95% CI", f"{lo:.3f} .. {hi:.3f}"), ("mean steps", f"{steps:.1f}"), ("wall time (s)", f"{wall:.1f}")]
    kw, vw = max(len(k) for k, _ in rows), max(len(v) for _, v in rows)
    print(f"| {'':<{kw}} | {'value':<{vw}} |\n|{'-' * (kw + 2)}|{'-' * (vw + 2)}|")
    for k, v in rows:
        print(f"| {k:<{kw}} | {v:<{vw}} |")


def _tree(args) -> int:
    if not (args.html or args.json or args.dot):
        raise UsageError("pomdpkit tree needs at least one of --html PATH, --json PATH, --dot PATH")
    problem_config, solver_params = parse_settings(args.set or [])
    problem = _build(f"--problem {args.problem}", lambda: registry.make_problem(args.problem, **problem_config))
    solver_params.setdefault("seed", args.seed)
    solver_params["tree_in_info"] = True
    solver = _build(f"--solver {args.solver}", lambda: registry.make_solver(args.solver, **solver_params))
    planner = _build(f"--solver {args.solver}", lambda: solver.solve(problem))
    belief = planner.updater.initialize(problem.initial_state())
    action, info = planner.action_info(belief)
    tree = info.get("tree")
    if tree is None:
        raise UsageError(f"--solver {args.solver} builds no search tree (try pomcp or pomcp-dpw)")
    title = f"{args.problem} / {args.solver}: the search tree of the first decision (chose {action!r})"
    for path, write in ((args.html, lambda p: tree.to_html(p, max_depth=args.max_depth, title=title)),
                        (args.json, lambda p: _write_text(p, tree.to_json(args.max_depth))),
                        (args.dot, lambda p: _write_text(p, tree.to_dot(args.max_depth)))):
        if path:
            write(path)
            print(f"wrote {path}")
    print(f"action {action!r} after {info.get('queries', '?')} queries")
    return 0


def _write_text(path: str, text: str) -> None:
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(text)


def build_parser(plugins: Sequence[str] = ()) -> Parser:
    """The parser of ``pomdpkit`` (``list``, ``run`` and a placeholder per plug-in command in ``plugins``)."""
    parser = Parser(prog="pomdpkit", description=__doc__.split("\n\n")[0],
                    epilog="Plug-in commands: pomdpkit COMMAND --help.")
    parser.add_argument("--version", action="version", version=f"pomdpkit {__version__}")
    sub = parser.add_subparsers(dest="command", required=True,
                                metavar="{list,run,tree," + ",".join(sorted(plugins)) + "}")
    sub.add_parser("list", help="registered problems, solvers and environments").set_defaults(func=_list)
    run = sub.add_parser("run", help="evaluate a solver on a problem and print a summary table",
                         description="Evaluate a solver on a problem and print the mean discounted return with its "
                                     "95 % confidence interval. Names: pomdpkit list.")
    run.add_argument("--problem", required=True, help="a registered problem, e.g. tiger (see pomdpkit list)")
    run.add_argument("--solver", required=True, help="a registered solver, e.g. pomcp (see pomdpkit list)")
    run.add_argument("--episodes", type=integer(1), default=100, help="episodes to run (default: %(default)s)")
    run.add_argument("--max-steps", type=integer(1), default=100, help="steps per episode (default: %(default)s)")
    run.add_argument("--seed", type=integer(0), default=0,
                     help="seed of the episodes and of the solver (default: %(default)s)")
    run.add_argument("--workers", type=integer(0, " (0 or 1 runs in this process)"),
                     default=min(2, os.cpu_count() or 1),
                     help="worker processes; results are identical for any number (default: %(default)s)")
    run.add_argument("--scheduler", metavar="ADDRESS", default=None,
                     help="run the episodes on a Dask cluster: 'local' starts one of --workers processes here, "
                          "tcp://host:8786 connects to one (needs pip install 'pomdpkit[cluster]'; default: local "
                          "worker processes)")
    run.add_argument("--out", metavar="FILE", default=None,
                     help="save each episode's record to FILE (JSON Lines) as it finishes; the same command again "
                          "resumes, skipping the episodes in FILE (default: save nothing)")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="problem.KEY=VALUE or [solver.]KEY=VALUE, repeatable; values are Python literals "
                          "(1e3 is the integer 1000), e.g. --set tree_queries=1e3 --set problem.listen_accuracy=0.9 "
                          "(default: the problem's and solver's own defaults)")
    run.add_argument("--no-progress", action="store_true",
                     help="no progress bar (default: a bar on stderr when it is a terminal)")
    run.set_defaults(func=_run)
    tree = sub.add_parser("tree", help="plan one decision and write its search tree (HTML explorer, JSON, DOT)",
                          description="Plan the first decision of a problem from its initial belief and write the "
                                      "search tree: --html a self-contained explorer to open in a browser, --json "
                                      "nested dicts, --dot Graphviz text.")
    tree.add_argument("--problem", required=True, help="a registered problem, e.g. tiger (see pomdpkit list)")
    tree.add_argument("--solver", default="pomcp", help="a tree-search solver (default: %(default)s)")
    tree.add_argument("--seed", type=integer(0), default=0, help="seed of the solver (default: %(default)s)")
    tree.add_argument("--set", action="append", metavar="KEY=VALUE",
                      help="problem.KEY=VALUE or [solver.]KEY=VALUE, repeatable, e.g. --set tree_queries=500")
    tree.add_argument("--max-depth", type=integer(0), default=None,
                      help="action levels below the root to export (default: the whole tree)")
    tree.add_argument("--html", metavar="PATH", help="write the tree explorer (one HTML file, no network)")
    tree.add_argument("--json", metavar="PATH", help="write the tree as JSON")
    tree.add_argument("--dot", metavar="PATH", help="write the tree as Graphviz DOT")
    tree.set_defaults(func=_tree)
    for name in sorted(plugins):
        sub.add_parser(name, help=f"(plug-in) see pomdpkit {name} --help", add_help=False)
    return parser


@command
def _dispatch(argv: list[str]) -> int:
    plugins = registry.registered("command")
    if argv and argv[0] in plugins:
        return int(plugins[argv[0]].load()(argv[1:]) or 0)
    args = build_parser(list(plugins)).parse_args(argv)
    return args.func(args)


class _PipeGuard:
    """A stand-in for ``sys.stdout`` that stops writing, quietly, once the reader has gone (``| head``).

    The process's stdout is then pointed at the null device, so nothing more fails, not even the final flush.
    """

    def __init__(self, stream: TextIO):
        self._stream = stream
        self.broken = False

    def write(self, text: str) -> int:
        if not self.broken:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._silence()
        return len(text)

    def flush(self) -> None:
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._silence()

    def _silence(self) -> None:
        self.broken = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):  # not a real file (e.g. captured in tests)
            pass

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    """Run ``pomdpkit`` with ``argv`` (default: ``sys.argv[1:]``); return the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    stdout = sys.stdout
    guard = _PipeGuard(stdout)
    sys.stdout = guard
    try:
        return _dispatch(argv)
    finally:
        guard.flush()
        sys.stdout = stdout


if __name__ == "__main__":
    raise SystemExit(main())
