"""Where compiled work spends its time, by function and (``--annotate NAME``) by instruction: ``perf record`` of
this process over T-junction decisions, POMCP episodes or an experiment's SUMO episodes, numba's functions named.

perf cannot name JIT code by itself. This script writes ``/tmp/perf-PID.map`` (the perf map convention: start,
size, name per line) from numba's own dispatchers (every compiled overload's LLVM functions and their addresses),
then runs ``perf record -e cpu-clock -p PID`` over the decisions and prints ``perf report``'s top lines. With
``--annotate NAME``, it also dumps the machine code of the first function whose name contains NAME and prints its
hottest instructions with their share of that function's samples (objdump's disassembly, perf's sample addresses).

Run: ``python benchmarks/perf_numba.py [--workload tjunction|tiger|crying-baby|experiment] [--cars 6] [--queries
2000] [--cell policy=courteous,turn=right,density=0.9] [--seconds 20] [--annotate ttc_leaf_ignoring] [--listing F]``
(needs ``perf`` and ``objdump``; as root, or with ``kernel.perf_event_paranoid`` <= 1). A function's size in the
map is the gap to the next one's address, so samples in code numba did not compile (its C helpers) can be given
to the function just before them: read a small share of an unexpected name with care.
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import gc
import os
import re
import subprocess
import tempfile
import time

from intersection_decision import make_planner, model_beliefs


def jit_functions() -> list[tuple[int, int, str]]:
    """(address, size bound, name) of every function numba has compiled in this process, sorted by address; a
    size is the gap to the next function's address (at most 1 MB), as numba does not say where one ends."""
    from numba.core.registry import CPUDispatcher

    found = {}
    for obj in gc.get_objects():
        if not isinstance(obj, CPUDispatcher):
            continue
        for cres in obj.overloads.values():
            library = cres.library
            for fn in library._final_module.functions:
                if fn.is_declaration:
                    continue
                address = library.get_pointer_to_function(fn.name)
                if address:
                    found[address] = fn.name
    starts = sorted(found)
    return [(a, min((starts[k + 1] if k + 1 < len(starts) else a + 65536) - a, 1 << 20), found[a])
            for k, a in enumerate(starts)]


def short_name(symbol: str) -> str:
    """numba's mangled name cut to its module path and function (``_ZN8pomdpkit7solvers...6searchB2v2...``
    -> ``pomdpkit.solvers.compiled.engine.search``); other symbols as they are."""
    parts, rest = [], symbol[symbol.find("_ZN") + 3:] if "_ZN" in symbol else ""
    while rest and rest[0].isdigit():
        digits = re.match(r"\d+", rest).group()
        parts.append(rest[len(digits):len(digits) + int(digits)])
        rest = rest[len(digits) + int(digits):]
    return ".".join(parts) if parts else symbol


def write_perf_map(functions) -> str:
    path = f"/tmp/perf-{os.getpid()}.map"
    with open(path, "w") as out:
        for address, size, name in functions:
            out.write(f"{address:x} {size:x} {name}\n")
    return path


def annotate(functions, pattern: str, samples: list[int], top: int, listing_out: str | None = None) -> None:
    """Print the ``top`` hottest instructions of the first function whose name contains ``pattern``."""
    named = re.compile(rf"\d+_*{re.escape(pattern)}B")  # the function's own name in numba's mangling, not an argument's
    match = next(((a, s, n) for a, s, n in functions if named.search(n)), None)
    if match is None:
        print(f"no compiled function named like {pattern!r}")
        return
    address, size, name = match
    inside = collections.Counter(ip for ip in samples if address <= ip < address + size)
    total = sum(inside.values())
    print(f"\n{name}: {total} samples of {len(samples)} ({100 * total / max(len(samples), 1):.1f} %), "
          f"{size} bytes at most")
    with tempfile.NamedTemporaryFile(suffix=".bin") as blob:
        blob.write(ctypes.string_at(address, size))
        blob.flush()
        listing = subprocess.run(["objdump", "-D", "-b", "binary", "-mi386:x86-64", "--no-show-raw-insn",
                                  f"--adjust-vma={address:#x}", blob.name], capture_output=True, text=True).stdout
    if listing_out:
        with open(listing_out, "w") as out:
            out.write(listing)
    lines = {}
    for line in listing.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(.*)", line)
        if m:
            lines[int(m.group(1), 16)] = m.group(2).strip()
    if listing_out:  # samples per 64-byte block, in address order: where the hot regions are
        blocks = collections.Counter((ip - address) // 64 for ip in inside.elements())
        with open(listing_out + ".blocks", "w") as out:
            for b in sorted(blocks):
                out.write(f"{64 * b:6x} {100 * blocks[b] / max(total, 1):5.1f} %\n")
    # a sample's address is the instruction after the one that was stalled on as often as the one itself: list both
    order = sorted(lines)
    for ip, count in inside.most_common(top):
        k = order.index(ip) if ip in lines else None
        before = lines[order[k - 1]] if k else "?"
        print(f"{100 * count / max(total, 1):5.1f} %  {ip - address:6x}  {lines.get(ip, '?'):44s}  after: {before}")


def workload(args):
    """(a function of a counter that runs one unit of work, the unit's name)."""
    if args.workload == "tjunction":
        problem, beliefs = model_beliefs(args.cars, 30, seed=args.cars)
        planner = make_planner(problem, "preset", args.queries, "numba")

        def decide(k: int) -> None:
            planner.reset()
            planner.action_info(beliefs[k % len(beliefs)])
        return decide, f"decisions at {args.cars} cars, {args.queries} queries"
    if args.workload == "experiment":
        from cell_cost import pick_cell

        from pomdpkit.experiment.runner import plan_tasks
        from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS, experiment_config, run_task

        experiment = EXPERIMENTS[args.experiment]
        config = experiment_config(experiment, 0, {})
        tasks = plan_tasks([pick_cell(experiment, args.cell)], 1000, 0, seed_by=experiment.seed_by)
        # the warm-up call (k = -1) runs the last task, so that the profile starts with the cell's first episode
        return (lambda k: run_task(config, tasks[k % len(tasks)]),
                f"SUMO episodes of {args.experiment} {args.cell}")
    import pomdpkit
    from pomdpkit.solvers import POMCPSolver
    from solvers import problem_cases

    problem, settings, _, _ = problem_cases()[args.workload]
    planner = POMCPSolver(tree_queries=args.queries, backend="numba", seed=0, **settings).solve(problem)
    # the warm-up call (k = -1) runs an episode of its own seed, past every seed the profile runs
    return (lambda k: pomdpkit.simulate(problem, planner, max_steps=20, seed=k % 10**9, keep_beliefs=False),
            f"20-step {args.workload} episodes, {args.queries} queries")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workload", choices=("tjunction", "tiger", "crying-baby", "experiment"),
                        default="tjunction",
                        help="paper-preset T-junction decisions on model beliefs, POMCP (numba) 20-step episodes at "
                             "the settings of solvers.py's speed section, or SUMO episodes of an experiment's cell")
    parser.add_argument("--experiment", default="density", help="with --workload experiment: its name")
    parser.add_argument("--cell", default="policy=courteous,turn=right,density=0.9",
                        help="with --workload experiment: KEY=VALUE,... picking one cell of it")
    parser.add_argument("--cars", type=int, default=6, help="T-junction cars")
    parser.add_argument("--queries", type=int, default=2000)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--annotate", default=None, help="a compiled function's name, or part of it")
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--listing", default=None, help="write the annotated function's disassembly to this file")
    args = parser.parse_args()
    work, label = workload(args)
    work(-1)  # compile or load every kernel before the map is written
    functions = jit_functions()
    write_perf_map(functions)
    data = tempfile.mktemp(suffix=".perf")
    recorder = subprocess.Popen(["perf", "record", "-q", "-e", "cpu-clock", "-o", data, "-p", str(os.getpid())],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.5)
    decisions, end = 0, time.monotonic() + args.seconds
    while time.monotonic() < end:
        work(decisions)
        decisions += 1
    recorder.send_signal(2)
    recorder.wait()
    print(f"{decisions} {label}")
    report = subprocess.run(["perf", "report", "-i", data, "--stdio", "--sort", "symbol", "--percent-limit", "0.5"],
                            capture_output=True, text=True).stdout
    for line in report.splitlines():
        if line.strip() and not line.startswith("#"):
            share, _, symbol = line.split(maxsplit=2)
            print(f"{share:>8s}  {short_name(symbol.split()[0])}")
    if args.annotate:
        ips = subprocess.run(["perf", "script", "-i", data, "-F", "ip"], capture_output=True, text=True).stdout
        annotate(functions, args.annotate, [int(x, 16) for x in ips.split()], args.top, args.listing)
    os.unlink(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
