"""Solver benchmarks: speed (tree queries per CPU-second) and returns, with pomdp_py measured in the same run.

Sections (``--sections``, comma separated, default all), each printing JSON lines with a ``"bench"`` key:

- ``speed``: POMCP (numba and python backends) on Tiger and Crying Baby at 1000 and 10000 queries per decision,
  plus POMCP-DPW and rollout-only (python) at 1000: median search CPU time per decision, queries per CPU-second,
  and the mean discounted return of the same closed-loop episodes. Tiger uses the peer's settings (depth 20,
  c 50, one prior visit per action as pomdp_py's ``num_visits_init=1``, random rollouts, 20-step episodes). Then
  POMCP (python) on RockSample(7, 8) at 1000 queries with the peer script's settings (``ROCKSAMPLE_SETTINGS``).
- ``peer``: ``/work/shared/peers/pomdp_py_bench.py`` (POMCP on pomdp_py's bundled Tiger, same settings) and
  ``benchmarks/peer_crying_baby.py`` (pomdp_py's POMCP on Crying Baby written against its API, at
  ``CRYING_BABY_SETTINGS``: zero leaf values, depth 30, c 10, no prior visits) run as subprocesses at 1000 and 10000
  simulations (RockSample(7, 8): 1000, the peer script's settings and its 200-particle belief), in ``--rounds``
  rounds (default 3) of our POMCP block then the peer's, the order alternating, so that a load change between
  rounds hits both: a ``"bench": "ratio-round"`` line per round (our queries per CPU-second over its), then a
  ``"bench": "ratio"`` line whose ``ratio`` is the median of the rounds' (``round_ratios``, ``ratio_min``,
  ``ratio_max``; ``ours_per_cpu_s`` and ``peer_per_cpu_s`` the median rates). With ``peer``, ``speed`` leaves
  its POMCP cases to it (their ``speed`` lines carry the ``round``).
  Skipped with a note when pomdp_py is not importable.
- ``peer-returns``: mean discounted return at the peer's Tiger settings (1000 simulations, 20-step episodes) of
  pomdp_py's POMCP (``--peer-episodes``, run in a subprocess with the peer script's own problem and planner) and
  of ours with both ``root_states`` (``--episodes`` x 3): the "equal or better return" check of the speed ratio.
- ``crying-baby-peer-returns``: mean discounted return at ``CRYING_BABY_SETTINGS``, 1000 simulations, 20-step
  episodes, of pomdp_py's POMCP (``--peer-episodes``) and of ours (numba, both ``root_states``, ``--episodes`` x 3),
  with the difference ours - pomdp_py and its 95 % CI.
- ``tiger``: POMCP's mean discounted return over ``--tiger-episodes`` (default 1000) 100-step episodes against the
  optimal value 19.37 (0.95^100 < 0.006, so truncation is negligible).
- ``crying-baby``: POMCP against the random and the always-feed policies (100-step episodes, discount 0.9).
- ``light-dark``: rollout-only, POMCP and POMCP-DPW with 95 % CIs beside the POMCPOW paper's numbers
  (Sunberg & Kochenderfer 2018, 1000 runs).

Run: ``python benchmarks/solvers.py`` (all, tens of minutes on 2 cores); ``--quick`` for a smoke run of a minute.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib.util
import io
import json
import pathlib
import statistics
import subprocess
import sys
import time

import pomdpkit
from pomdpkit.problems.crying_baby import CryingBaby
from pomdpkit.problems.light_dark import LightDark1D
from pomdpkit.problems.rocksample import RockSample
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import DPWSolver, POMCPSolver, RolloutSolver

PEER = pathlib.Path("/work/shared/peers/pomdp_py_bench.py")
PEER_CRYING_BABY = pathlib.Path(__file__).with_name("peer_crying_baby.py")
TIGER_OPTIMUM = 19.37
PEER_SETTINGS = dict(depth=20, exploration_constant=50.0, init_n=1)  # pomdp_py_bench.py's Tiger settings
TIGER_SETTINGS = dict(depth=30, exploration_constant=30.0, rollout=0.0)  # the return section's POMCP
CRYING_BABY_SETTINGS = dict(depth=30, exploration_constant=10.0, rollout=0.0)
ROCKSAMPLE_SETTINGS = dict(depth=30, exploration_constant=5.0, init_n=1, rollout="random")  # the peer script's
LIGHT_DARK_SETTINGS = dict(depth=20, exploration_constant=100.0)
LIGHT_DARK_PAPER = {"POMCP": -7.10, "POMCP-DPW": -7.26, "QMDP": -6.37, "POMCPOW": 56.11}


def emit(**fields) -> None:
    print(json.dumps(fields), flush=True)


def summary(evaluation: pomdpkit.Evaluation) -> dict:
    lo, hi = evaluation.ci95
    return {"mean_discounted_return": round(evaluation.mean, 3), "stderr": round(evaluation.stderr, 3),
            "ci95": [round(lo, 3), round(hi, 3)], "episodes": len(evaluation.records)}


def timed_episodes(problem, solver, episodes: int, max_steps: int, seed: int = 1) -> tuple[list[float], dict]:
    """Closed-loop episodes; returns the search CPU time of every decision and the return summary."""
    planner = solver.solve(problem)
    cpu: list[float] = []
    returns = []
    for i, episode_seed in enumerate(pomdpkit.episode_seeds(seed, episodes)):
        h = pomdpkit.simulate(problem, planner, max_steps=max_steps, seed=episode_seed, keep_beliefs=False)
        cpu.extend(info["cpu_time"] for info in h.action_infos)
        returns.append(pomdpkit.EpisodeRecord(i, episode_seed, h.discounted_return, h.undiscounted_return, h.steps))
    return cpu, summary(pomdpkit.Evaluation(tuple(returns))) | {"backend": getattr(planner, "backend", "python")}


def speed_case(problem_name: str, problem, solver_name: str, solver, episodes: int, **more) -> float:
    """Time ``episodes`` 20-step episodes of ``solver``; print one line (with ``more``, e.g. the round); return
    queries per CPU-second."""
    cpu, result = timed_episodes(problem, solver, episodes, max_steps=20)
    median = statistics.median(cpu)
    rate = solver.tree_queries / median
    emit(bench="speed", problem=problem_name, solver=solver_name, queries=solver.tree_queries,
         queries_per_cpu_s=round(rate), median_decision_cpu_s=round(median, 6), decisions=len(cpu), max_steps=20,
         depth=solver.depth, **result, **more)
    return rate


@functools.cache
def problem_cases() -> dict:
    """Each problem of the speed section: (problem, POMCP settings, backends, query budgets)."""
    return {"tiger": (Tiger(), PEER_SETTINGS, ("numba", "python"), (1000, 10000)),
            "crying-baby": (CryingBaby(), CRYING_BABY_SETTINGS, ("numba", "python"), (1000, 10000)),
            # RockSample(7, 8), written in plain Python: its 12,545 states make no small table: python only
            "rocksample": (RockSample(), ROCKSAMPLE_SETTINGS, ("python",), (1000,))}


def pomcp_block(args, name: str, queries: int, **more) -> dict:
    """POMCP's queries per CPU-second on problem ``name`` at ``queries``, by backend (one speed line each). The
    python backend runs fewer episodes (about 2000 decisions' worth of 1000-query searches in all)."""
    problem, settings, backends, _ = problem_cases()[name]
    rates = {}
    for backend in backends:
        if name == "rocksample":
            episodes = max(1, args.episodes // 4)
        else:
            episodes = args.episodes if backend == "numba" else max(1, args.episodes // (4 * queries // 1000))
        solver = POMCPSolver(tree_queries=queries, backend=backend, seed=0, **settings)
        rates[backend] = speed_case(name, problem, "pomcp", solver, episodes, **more)
    return rates


def speed(args, pomcp: bool) -> None:
    """Every speed case; POMCP's (the peer ratios' cases) only when ``pomcp`` (else ``peer`` runs them, in
    rounds beside the peer)."""
    for name, (problem, settings, _, budgets) in problem_cases().items():
        for queries in budgets if pomcp else ():
            pomcp_block(args, name, queries)
        if name == "rocksample":
            continue
        few = max(1, args.episodes // 4)
        speed_case(name, problem, "pomcp-dpw", DPWSolver(tree_queries=1000, seed=0, **settings), few)
        rollout = {k: v for k, v in settings.items() if k in ("depth", "rollout")}
        speed_case(name, problem, "rollout", RolloutSolver(tree_queries=1000, seed=0, **rollout), few)


def crying_baby_peer_command(queries: int, *extra: str) -> list[str]:
    """The command running ``peer_crying_baby.py`` at ``CRYING_BABY_SETTINGS`` with ``queries`` simulations."""
    solver = POMCPSolver(**CRYING_BABY_SETTINGS)
    if solver.rollout not in (None, 0.0):
        raise ValueError(f"peer_crying_baby.py has zero leaves (rollout=0.0) or random rollouts (rollout=None), "
                         f"not rollout={solver.rollout!r}: change CRYING_BABY_SETTINGS or the peer script")
    return [sys.executable, str(PEER_CRYING_BABY), "--sims", str(queries), "--depth", str(solver.depth),
            "--c", str(solver.exploration_constant), "--leaf", "random" if solver.rollout is None else "zero",
            "--num-visits-init", str(solver.init_n), *extra]


def peer_available(bench: str, script: pathlib.Path) -> bool:
    if script.exists() and importlib.util.find_spec("pomdp_py") is not None:
        return True
    emit(bench=bench, skipped=f"pomdp_py or {script} not available: pip install pomdp-py to compare")
    return False


def peer_rate(command: list[str], **more) -> float:
    """Run one peer measurement; print its line (with ``more``); return its simulations per CPU-second."""
    out = subprocess.run(command, capture_output=True, text=True, check=True)
    line = json.loads(out.stdout.strip().splitlines()[-1])
    rate = line["num_sims"] / line["median_plan_cpu_s"]
    emit(bench="peer", **(line | {"sims_per_cpu_s": round(rate)}), **more)
    return rate


def peer(args) -> None:
    """For each (problem, budget): ``--rounds`` rounds of our POMCP block (every backend) and the peer's, the
    order alternating (ours first in even rounds), so that a change of the machine's load between rounds hits
    both; a ``ratio-round`` line per round and backend, then a ``ratio`` line: the median of the rounds' ratios
    (``ratio``) beside each round's (``round_ratios``) and the median rates."""
    def bench(problem):
        return lambda q: [sys.executable, str(PEER), "--sims", str(q), "--decisions", str(args.decisions),
                          "--problems", problem]

    commands = {"tiger": (PEER, bench("tiger")),
                "crying-baby": (PEER_CRYING_BABY, lambda q: crying_baby_peer_command(q, "--decisions",
                                                                                     str(args.decisions))),
                "rocksample": (PEER, bench("rocksample"))}
    for problem, (script, command) in commands.items():
        budgets = problem_cases()[problem][3]
        if not peer_available("peer", script):
            for queries in budgets:
                pomcp_block(args, problem, queries)
            continue
        for queries in budgets:
            ours: dict[str, list[float]] = {}
            theirs: list[float] = []
            for r in range(args.rounds):
                if r % 2 == 1:
                    theirs.append(peer_rate(command(queries), round=r))
                rates = pomcp_block(args, problem, queries, round=r)
                if r % 2 == 0:
                    theirs.append(peer_rate(command(queries), round=r))
                for backend, rate in rates.items():
                    ours.setdefault(backend, []).append(rate)
                    emit(bench="ratio-round", problem=problem, queries=queries, backend=backend, round=r,
                         ours_per_cpu_s=round(rate), peer_per_cpu_s=round(theirs[-1]),
                         ratio=round(rate / theirs[-1], 2))
            for backend, rates in ours.items():
                per_round = [mine / peer for mine, peer in zip(rates, theirs, strict=True)]
                emit(bench="ratio", problem=problem, queries=queries, backend=backend,
                     ours_per_cpu_s=round(statistics.median(rates)), peer_per_cpu_s=round(statistics.median(theirs)),
                     ratio=round(statistics.median(per_round), 2), rounds=args.rounds,
                     round_ratios=[round(x, 2) for x in per_round], ratio_min=round(min(per_round), 2),
                     ratio_max=round(max(per_round), 2))


def peer_returns_subprocess(episodes: int, sims: int, seed: int) -> None:
    """(Runs in a subprocess.) Discounted returns of pomdp_py's POMCP on its Tiger, with the peer script's own
    problem, planner and loop (tree reuse, belief update, particle-deprivation fallback), 20-step episodes."""
    import random

    spec = importlib.util.spec_from_file_location("pomdp_py_bench", PEER)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    import pomdp_py

    random.seed(seed)  # pomdp_py draws from the global random module
    settings = bench.SETTINGS["tiger"]
    returns = []
    with contextlib.redirect_stdout(io.StringIO()):  # pomdp_py prints on reinvigoration
        for _ in range(episodes):
            problem = bench.make_problem("tiger", "pomcp")
            agent, env = problem.agent, problem.env
            planner = bench.make_planner("pomcp", sims, settings, agent.policy_model)
            total, weight = 0.0, 1.0
            for _ in range(settings["max_steps"]):
                action = planner.plan(agent)
                previous = agent.belief
                reward = env.state_transition(action, execute=True)
                observation = env.provide_observation(agent.observation_model, action)
                agent.update_history(action, observation)
                try:
                    planner.update(agent, action, observation)
                except ValueError:  # as the peer script does on particle deprivation
                    agent.tree = None
                    agent.set_belief(pomdp_py.update_particles_belief(previous, action, observation,
                                                                      agent.observation_model,
                                                                      agent.transition_model))
                total += weight * reward
                weight *= bench.GAMMA
            returns.append(total)
    mean = statistics.fmean(returns)
    stderr = statistics.stdev(returns) / len(returns) ** 0.5 if len(returns) > 1 else float("nan")
    emit(bench="peer-return", peer="pomdp_py", problem="tiger", num_sims=sims, max_steps=settings["max_steps"],
         episodes=len(returns), mean_discounted_return=round(mean, 3), stderr=round(stderr, 3),
         ci95=[round(mean - 1.96 * stderr, 3), round(mean + 1.96 * stderr, 3)])


def peer_returns(args) -> None:
    problem = Tiger()
    for root_states in ("belief", "particles"):
        solver = POMCPSolver(tree_queries=1000, seed=0, root_states=root_states, **PEER_SETTINGS)
        evaluation = pomdpkit.evaluate(problem, solver.solve(problem), episodes=3 * args.episodes, max_steps=20,
                                       seed=1)
        emit(bench="peer-return", peer="pomdpkit", problem="tiger", num_sims=1000, max_steps=20,
             root_states=root_states, **summary(evaluation))
    if not PEER.exists() or importlib.util.find_spec("pomdp_py") is None:
        emit(bench="peer-return", skipped=f"pomdp_py or {PEER} not available: pip install pomdp-py to compare")
        return
    out = subprocess.run([sys.executable, __file__, "--peer-returns-subprocess", str(args.peer_episodes)],
                         capture_output=True, text=True, check=True)
    print(out.stdout.strip(), flush=True)


CRYING_BABY_PEER_DIFFERENCES = (
    "pomdp_py draws from the global random module (seeded once per run), ours from numpy Generators per episode; "
    "pomdp_py's belief is 1000 particles (its tree node's particles topped up by copies, an explicit particle filter "
    "on deprivation), ours the exact Bayes belief (root_states=belief) or the kept node's particles topped up from "
    "it below 100 (root_states=particles); UCB1 uses ln(N+1) in pomdp_py, ln N in ours; pomdp_py stores values as "
    "float32 and spends its first simulation creating the root")


def crying_baby_peer_returns(args) -> None:
    """Returns of pomdp_py's POMCP and of ours at identical search settings, 1000 simulations, 20-step episodes."""
    problem, queries, max_steps = CryingBaby(), 1000, 20
    ours = {}
    for root_states in ("belief", "particles"):
        solver = POMCPSolver(tree_queries=queries, seed=0, root_states=root_states, **CRYING_BABY_SETTINGS)
        ours[root_states] = pomdpkit.evaluate(problem, solver.solve(problem), episodes=3 * args.episodes,
                                              max_steps=max_steps, seed=1)
        emit(bench="peer-return", peer="pomdpkit", problem="crying-baby", num_sims=queries, max_steps=max_steps,
             root_states=root_states, settings=CRYING_BABY_SETTINGS, **summary(ours[root_states]))
    if not peer_available("peer-return", PEER_CRYING_BABY):
        return
    out = subprocess.run(crying_baby_peer_command(queries, "--decisions", "0", "--returns", str(args.peer_episodes),
                                                  "--max-steps", str(max_steps)),
                         capture_output=True, text=True, check=True)
    theirs = json.loads(out.stdout.strip().splitlines()[-1])
    emit(bench="peer-return", **theirs)
    for root_states, evaluation in ours.items():
        difference = evaluation.mean - theirs["mean_discounted_return"]
        se = (evaluation.stderr ** 2 + theirs["stderr"] ** 2) ** 0.5
        emit(bench="return-difference", problem="crying-baby", ours_minus_peer=round(difference, 3),
             ci95=[round(difference - 1.96 * se, 3), round(difference + 1.96 * se, 3)], root_states=root_states,
             num_sims=queries, max_steps=max_steps, identical="depth, c, leaf value 0, no prior visits, discount, "
             "episode length, simulations", not_identical=CRYING_BABY_PEER_DIFFERENCES)


def tiger(args) -> None:
    problem = Tiger()
    for queries in args.tiger_queries:
        solver = POMCPSolver(tree_queries=queries, seed=0, **TIGER_SETTINGS)
        start = time.process_time()
        evaluation = pomdpkit.evaluate(problem, solver.solve(problem), episodes=args.tiger_episodes, max_steps=100,
                                       seed=1)
        s = summary(evaluation)
        emit(bench="tiger-return", queries=queries, settings=TIGER_SETTINGS, optimum=TIGER_OPTIMUM,
             gap=round(TIGER_OPTIMUM - s["mean_discounted_return"], 3), max_steps=100,
             cpu_s=round(time.process_time() - start, 1), **s)


def crying_baby(args) -> None:
    problem = CryingBaby()
    policies = {
        "random": pomdpkit.RandomSolver(seed=0).solve(problem),
        "always-feed": pomdpkit.FunctionPolicy(lambda belief: "feed"),
        "pomcp": POMCPSolver(tree_queries=1000, seed=0, **CRYING_BABY_SETTINGS).solve(problem),
    }
    results = {}
    for name, policy in policies.items():
        results[name] = pomdpkit.evaluate(problem, policy, episodes=args.episodes * 2, max_steps=100, seed=1)
        emit(bench="crying-baby-return", policy=name, queries=1000 if name == "pomcp" else None, **summary(
            results[name]))
    for baseline in ("random", "always-feed"):
        diff = results["pomcp"].mean - results[baseline].mean
        se = (results["pomcp"].stderr ** 2 + results[baseline].stderr ** 2) ** 0.5
        emit(bench="crying-baby-margin", over=baseline, difference=round(diff, 3), z=round(diff / se, 1))


def light_dark(args) -> None:
    problem = LightDark1D()
    solvers = {
        "rollout": RolloutSolver(depth=LIGHT_DARK_SETTINGS["depth"], tree_queries=args.light_dark_queries, seed=0),
        "POMCP": POMCPSolver(tree_queries=args.light_dark_queries, seed=0, **LIGHT_DARK_SETTINGS),
        "POMCP-DPW": DPWSolver(tree_queries=args.light_dark_queries, seed=0, k_observation=4.0,
                               alpha_observation=0.2, **LIGHT_DARK_SETTINGS),
    }
    for name, solver in solvers.items():
        start = time.process_time()
        evaluation = pomdpkit.evaluate(problem, solver.solve(problem), episodes=args.light_dark_episodes,
                                       max_steps=100, seed=1)
        emit(bench="light-dark-return", solver=name, queries=args.light_dark_queries,
             paper_value=LIGHT_DARK_PAPER.get(name), paper_reference=LIGHT_DARK_PAPER,
             cpu_s=round(time.process_time() - start, 1), **summary(evaluation))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sections",
                        default="speed,peer,peer-returns,crying-baby-peer-returns,tiger,crying-baby,light-dark")
    parser.add_argument("--episodes", type=int, default=100, help="episodes per speed case and crying baby / 2")
    parser.add_argument("--decisions", type=int, default=20, help="decisions the peer times")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of ours then the peer's per peer ratio")
    parser.add_argument("--tiger-episodes", type=int, default=1000)
    parser.add_argument("--tiger-queries", type=lambda s: [int(x) for x in s.split(",")], default=[2000])
    parser.add_argument("--light-dark-episodes", type=int, default=200)
    parser.add_argument("--light-dark-queries", type=int, default=1000)
    parser.add_argument("--peer-episodes", type=int, default=100, help="pomdp_py episodes of each peer return")
    parser.add_argument("--peer-returns-subprocess", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--quick", action="store_true", help="tiny numbers of episodes: a smoke run")
    args = parser.parse_args()
    if args.peer_returns_subprocess is not None:
        peer_returns_subprocess(args.peer_returns_subprocess, sims=1000, seed=0)
        return
    if args.quick:
        args.episodes, args.decisions, args.tiger_episodes, args.light_dark_episodes = 4, 5, 10, 5
        args.peer_episodes, args.rounds = 2, 2
        args.tiger_queries, args.light_dark_queries = [500], 200
    sections = set(args.sections.split(","))
    if "speed" in sections:
        speed(args, pomcp="peer" not in sections)
    if "peer" in sections:
        peer(args)
    if "peer-returns" in sections:
        peer_returns(args)
    if "crying-baby-peer-returns" in sections:
        crying_baby_peer_returns(args)
    if "tiger" in sections:
        tiger(args)
    if "crying-baby" in sections:
        crying_baby(args)
    if "light-dark" in sections:
        light_dark(args)


if __name__ == "__main__":
    main()
