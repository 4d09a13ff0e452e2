"""Per-kernel cost of a T-junction decision: what the compiled POMCP-DPW calls, each timed in a numba loop.

Prints JSON lines, one per kernel and number of cars, ``ns_per_call`` in CPU time (``time.process_time`` over a
compiled loop of calls, so no Python call overhead is counted) and, for the rollouts, ``ns_per_car_step``:

- ``search_step``: one tree step of the compiled model (its noise drawn inside);
- ``draw_noise``: the noise of a ``--depth``-step rollout alone; ``ttc_rollout``: the rollout on noise drawn
  before; ``ttc_leaf``: the two together, as the search calls it;
- ``sample_states``: 2000 root states from the belief (one call a decision).

States are root states drawn from model beliefs (as ``intersection_decision.py`` builds them), so the cars sit
where a decision finds them. Run: ``python benchmarks/intersection_kernels.py [--cars 4 6] [--depth 12]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from intersection_decision import model_beliefs
from numba import njit

from pomdpkit.compiled_random import seeded_stream
from pomdpkit.problems.intersection import TTCRolloutEstimator
from pomdpkit.problems.intersection.planning import kernels as K
from pomdpkit.problems.intersection.planning import search_kernels as S
from pomdpkit.problems.intersection.policies import kernels as P


@njit(cache=False)
def _loop_leaf(leaf, roots, depth, rounds, seed, data):
    stream = seeded_stream(seed)
    total = 0.0
    for _ in range(rounds):
        for k in range(roots.shape[0]):
            total += leaf(roots[k], depth, stream, data)
    return total


@njit(cache=False)
def _loop_draw(roots, depth, rounds, seed, model):
    stream = seeded_stream(seed)
    total = 0.0
    for _ in range(rounds):
        for k in range(roots.shape[0]):
            total += K.draw_noise(roots[k], depth, stream, model)[0, 0, 0]
    return total


@njit(cache=False)
def _loop_rollout(roots, depth, rounds, noises, model, policy):
    total = 0.0
    for _ in range(rounds):
        for k in range(roots.shape[0]):
            total += P.ttc_rollout(roots[k], depth, noises[k], model, policy)
    return total


@njit(cache=False)
def _loop_step(roots, rounds, seed, data):
    stream = seeded_stream(seed)
    out = np.empty(roots.shape[1])
    total = 0.0
    for r in range(rounds):
        for k in range(roots.shape[0]):
            reward, key = S.search_step(roots[k], (r + k) % 4, stream, data, out)
            total += reward + key
    return total


@njit(cache=False)
def _rollout_lengths(roots, depth, noises, model, policy):
    """Steps each rollout takes before it ends (terminal) or reaches ``depth``."""
    steps = 0
    for k in range(roots.shape[0]):
        state, spare = roots[k].copy(), np.empty(roots.shape[1])
        for t in range(depth):
            if state[4] != 0.0:
                break
            K.transition_into(state, P.ttc_action(state, model, policy), noises[k, t], model, spare)
            state, spare = spare, state
            steps += 1
    return steps


def cpu_ns(function, calls: int, seconds: float) -> float:
    """CPU ns per call of ``function(rounds)`` (which makes ``calls`` calls a round), after one warm-up round."""
    function(1)
    rounds = 1
    while True:
        start = time.process_time()
        function(rounds)
        spent = time.process_time() - start
        if spent >= seconds:
            return 1e9 * spent / (rounds * calls)
        rounds *= 2


def profile(n_cars: int, depth: int, seconds: float) -> list[dict]:
    problem, beliefs = model_beliefs(n_cars, 1, seed=n_cars)
    rng = np.random.default_rng(0)
    roots = beliefs[0].sample_vectors(256, rng)
    leaf = TTCRolloutEstimator(problem).compiled_leaf
    model, policy = leaf.data
    noises = np.stack([K.draw_noise(r, depth, seeded_stream(k), model) for k, r in enumerate(roots)])
    calls = roots.shape[0]
    car_steps = n_cars * _rollout_lengths(roots, depth, noises, model, policy) / calls
    lines = {
        "search_step": cpu_ns(lambda r: _loop_step(roots, r, 2, (model,)), calls, seconds),
        "draw_noise": cpu_ns(lambda r: _loop_draw(roots, depth, r, 1, model), calls, seconds),
        "ttc_rollout": cpu_ns(lambda r: _loop_rollout(roots, depth, r, noises, model, policy), calls, seconds),
        "ttc_leaf": cpu_ns(lambda r: _loop_leaf(leaf.estimate, roots, depth, r, 3, leaf.data), calls, seconds),
        "sample_states": cpu_ns(lambda r: [beliefs[0].sample_vectors(2000, rng) for _ in range(r)], 1, seconds),
    }
    out = []
    for kernel, ns in lines.items():
        line = {"kind": "kernel", "kernel": kernel, "n_cars": n_cars, "ns_per_call": round(ns, 1)}
        if kernel in ("ttc_rollout", "ttc_leaf", "draw_noise"):
            line.update(depth=depth, car_steps_per_call=round(car_steps, 2),
                        ns_per_car_step=round(ns / car_steps, 2))
        out.append(line)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cars", type=int, nargs="+", default=[4, 6])
    parser.add_argument("--depth", type=int, default=12, help="rollout depth (a decision's leaves average ~12)")
    parser.add_argument("--seconds", type=float, default=0.5, help="CPU seconds per measurement, at least")
    args = parser.parse_args()
    for n in args.cars:
        for line in profile(n, args.depth, args.seconds):
            print(json.dumps(line), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
