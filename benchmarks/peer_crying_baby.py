#!/usr/bin/env python
"""Peer benchmark: pomdp_py (PyPI `pomdp-py`) POMCP on Crying Baby — planning speed and returns.

Standalone, like /work/shared/peers/pomdp_py_bench.py whose timing loop it follows: it imports nothing from
pomdpkit; run it with the interpreter of an environment where pomdp_py is installed:

    python benchmarks/peer_crying_baby.py --sims 1000 --decisions 20
    python benchmarks/peer_crying_baby.py --returns 100 --sims 1000

The problem (Kochenderfer, *Decision Making under Uncertainty*, 2015), written here against pomdp_py's own API
with the parameters of pomdpkit's ``problems/crying_baby.py``: states hungry / sated, the baby starts sated;
feeding sates it, an unfed hungry baby stays hungry, an unfed sated baby becomes hungry with probability 0.1; it
cries with probability 0.8 when hungry and 0.1 when sated (after the action); reward -10 when the state before the
action is hungry plus -5 when feeding; discount 0.9.

Timing: closed-loop episodes (plan -> execute in the environment -> observe -> ``planner.update``, i.e. pomdp_py's
tree reuse and particle belief update, with the peer script's fallback to an explicit particle filter on particle
deprivation) until ``--decisions`` plans are timed; one JSON line with ``median_plan_s`` (wall),
``median_plan_cpu_s`` (process CPU) and simulations per second of each.
Returns (``--returns N``): N such episodes of ``--max-steps`` steps; one JSON line with the mean discounted return,
its standard error and 95 % confidence interval.

Leaf values (``--leaf``): "random" is pomdp_py's uniform-random rollout policy; "zero" values every new leaf at 0
(pomdpkit's ``rollout=0.0``) by overriding POUCT's ``_rollout``, a cpdef method, so the search is otherwise
pomdp_py's own. ``--depth`` is the simulation horizon in steps (pomdpkit's ``depth``): pomdp_py's tree still steps
from a node at ``max_depth`` and its rollout stops there, so ``max_depth`` is ``depth - 1`` with zero leaves (exactly
``depth`` steps) and ``depth`` with random rollouts (``depth`` steps for every simulation that ends in a rollout).
pomdp_py draws from the global ``random`` module: ``--seed`` seeds it (there is no per-planner
Generator).
"""
import argparse
import contextlib
import io
import json
import random
import statistics
import time

import pomdp_py

try:
    from importlib.metadata import version as _pkg_version
    PEER_VERSION = _pkg_version("pomdp-py")
except Exception:  # pragma: no cover
    PEER_VERSION = "unknown"

DISCOUNT = 0.9
FEED_COST, HUNGRY_COST = -5.0, -10.0
P_BECOME_HUNGRY, P_CRY_HUNGRY, P_CRY_SATED = 0.1, 0.8, 0.1


class BabyState(pomdp_py.State):
    def __init__(self, hungry):
        self.hungry = hungry

    def __hash__(self):
        return hash(self.hungry)

    def __eq__(self, other):
        return isinstance(other, BabyState) and self.hungry == other.hungry

    def __repr__(self):
        return "hungry" if self.hungry else "sated"


class BabyAction(pomdp_py.Action):
    def __init__(self, name):
        self.name = name

    def __hash__(self):
        return hash(self.name)

    def __eq__(self, other):
        return isinstance(other, BabyAction) and self.name == other.name

    def __repr__(self):
        return self.name


class BabyObservation(pomdp_py.Observation):
    def __init__(self, crying):
        self.crying = crying

    def __hash__(self):
        return hash(self.crying)

    def __eq__(self, other):
        return isinstance(other, BabyObservation) and self.crying == other.crying

    def __repr__(self):
        return "crying" if self.crying else "quiet"


HUNGRY, SATED = BabyState(True), BabyState(False)
FEED, IGNORE = BabyAction("feed"), BabyAction("ignore")
CRY, QUIET = BabyObservation(True), BabyObservation(False)


class BabyTransitionModel(pomdp_py.TransitionModel):
    def probability(self, next_state, state, action):
        p_hungry = 0.0 if action == FEED else (1.0 if state.hungry else P_BECOME_HUNGRY)
        return p_hungry if next_state.hungry else 1.0 - p_hungry

    def sample(self, state, action):
        if action == FEED:
            return SATED
        if state.hungry:
            return HUNGRY
        return HUNGRY if random.random() < P_BECOME_HUNGRY else SATED

    def get_all_states(self):
        return [HUNGRY, SATED]


class BabyObservationModel(pomdp_py.ObservationModel):
    def probability(self, observation, next_state, action):
        p_cry = P_CRY_HUNGRY if next_state.hungry else P_CRY_SATED
        return p_cry if observation.crying else 1.0 - p_cry

    def sample(self, next_state, action):
        p_cry = P_CRY_HUNGRY if next_state.hungry else P_CRY_SATED
        return CRY if random.random() < p_cry else QUIET

    def get_all_observations(self):
        return [CRY, QUIET]


class BabyRewardModel(pomdp_py.RewardModel):
    def sample(self, state, action, next_state):
        return (HUNGRY_COST if state.hungry else 0.0) + (FEED_COST if action == FEED else 0.0)


class BabyPolicyModel(pomdp_py.RolloutPolicy):
    """Uniformly random over both actions (pomdp_py's rollout policy when ``--leaf random``)."""

    def sample(self, state):
        return random.choice((FEED, IGNORE))

    def rollout(self, state, history=None):
        return random.choice((FEED, IGNORE))

    def get_all_actions(self, state=None, history=None):
        return [FEED, IGNORE]


class ZeroLeafPOMCP(pomdp_py.POMCP):
    """pomdp_py's POMCP with every new leaf valued 0 instead of by a rollout."""

    def _rollout(self, state, history, root, depth):
        return 0.0


def make_episode(particles):
    """A fresh (agent, environment): the baby starts sated, the belief is ``particles`` copies of that state."""
    agent = pomdp_py.Agent(pomdp_py.Particles([SATED] * particles), BabyPolicyModel(), BabyTransitionModel(),
                           BabyObservationModel(), BabyRewardModel())
    env = pomdp_py.Environment(SATED, BabyTransitionModel(), BabyRewardModel())
    return agent, env


def max_depth(args):
    return args.depth - 1 if args.leaf == "zero" else args.depth


def make_planner(args, agent):
    cls = ZeroLeafPOMCP if args.leaf == "zero" else pomdp_py.POMCP
    return cls(max_depth=max_depth(args), discount_factor=DISCOUNT, num_sims=args.sims, exploration_const=args.c,
               rollout_policy=agent.policy_model, num_visits_init=args.num_visits_init)


def run_episode(args, on_plan):
    """One closed-loop episode of ``args.max_steps`` steps; ``on_plan(wall_s, cpu_s)`` after each plan (returns
    True to stop early). Returns the discounted return of the steps taken."""
    agent, env = make_episode(args.particles)
    planner = make_planner(args, agent)
    total, weight = 0.0, 1.0
    for _ in range(args.max_steps):
        t0, c0 = time.perf_counter(), time.process_time()
        action = planner.plan(agent)
        stop = on_plan(time.perf_counter() - t0, time.process_time() - c0)
        previous = agent.belief
        reward = env.state_transition(action, execute=True)
        observation = env.provide_observation(agent.observation_model, action)
        agent.update_history(action, observation)
        try:
            planner.update(agent, action, observation)  # also updates the belief
        except ValueError:  # particle deprivation: explicit particle filter, drop the tree (as the peer script)
            agent.tree = None
            agent.set_belief(pomdp_py.update_particles_belief(previous, action, observation,
                                                              agent.observation_model, agent.transition_model))
        total += weight * reward
        weight *= DISCOUNT
        if stop:
            break
    return total


def settings(args):
    return {"planner": "pomcp", "depth": args.depth, "max_depth": max_depth(args), "exploration_const": args.c,
            "leaf": args.leaf, "num_visits_init": args.num_visits_init, "particles": args.particles,
            "max_steps": args.max_steps, "discount": DISCOUNT, "seed": args.seed, "peer_version": PEER_VERSION}


def time_decisions(args):
    wall, cpu = [], []

    def record(wall_s, cpu_s):
        wall.append(wall_s)
        cpu.append(cpu_s)
        return len(wall) >= args.decisions

    while len(wall) < args.decisions:
        run_episode(args, record)
    median_wall, median_cpu = statistics.median(wall), statistics.median(cpu)
    return {"peer": "pomdp_py", "problem": "crying-baby", "num_sims": args.sims,
            "median_plan_s": round(median_wall, 6), "sims_per_s": round(args.sims / median_wall, 1),
            "median_plan_cpu_s": round(median_cpu, 6), "sims_per_cpu_s": round(args.sims / median_cpu, 1),
            "decisions": len(wall)} | settings(args)


def returns(args):
    values = [run_episode(args, lambda wall_s, cpu_s: False) for _ in range(args.returns)]
    mean = statistics.fmean(values)
    stderr = statistics.stdev(values) / len(values) ** 0.5 if len(values) > 1 else float("nan")
    return {"peer": "pomdp_py", "problem": "crying-baby", "num_sims": args.sims, "episodes": len(values),
            "mean_discounted_return": round(mean, 3), "stderr": round(stderr, 3),
            "ci95": [round(mean - 1.96 * stderr, 3), round(mean + 1.96 * stderr, 3)]} | settings(args)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sims", type=int, default=1000, help="simulations per decision")
    ap.add_argument("--decisions", type=int, default=20, help="decisions timed (0: no timing)")
    ap.add_argument("--returns", type=int, default=0, help="episodes whose discounted return is measured")
    ap.add_argument("--max-steps", type=int, default=20, help="steps per episode")
    ap.add_argument("--depth", type=int, default=30, help="simulation horizon in steps (see max_depth above)")
    ap.add_argument("--c", type=float, default=10.0, help="UCB1 exploration constant")
    ap.add_argument("--leaf", choices=["zero", "random"], default="zero")
    ap.add_argument("--num-visits-init", type=int, default=0, help="visit count a new action node starts with")
    ap.add_argument("--particles", type=int, default=1000, help="particles of the initial belief")
    ap.add_argument("--seed", type=int, default=0, help="seed of the global random module pomdp_py draws from")
    a = ap.parse_args()
    random.seed(a.seed)
    with contextlib.redirect_stdout(io.StringIO()):  # pomdp_py prints on reinvigoration
        lines = ([time_decisions(a)] if a.decisions > 0 else []) + ([returns(a)] if a.returns > 0 else [])
    for line in lines:
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
