"""POMCP (both backends) and rollout-only planning: the contract, determinism, tree reuse, terminal states, export."""

import json
import math
import warnings

import numpy as np
import pytest

import pomdpkit
from pomdpkit import POMDP, Categorical, Deterministic, Step
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import POMCPSolver, RolloutSolver, TreeView

BACKENDS = ["python", "numba"]


def stripped(node: dict) -> dict:
    """A tree dict without node ids and without the root's observation (which a kept subtree keeps or drops)."""
    out = {k: v for k, v in node.items() if k not in ("id", "observation")}
    out["actions"] = [
        {**a, "children": [{**stripped(c), "observation": c["observation"]} for c in a["children"]]}
        for a in node["actions"]
    ]
    return out


def find_child(tree: dict, action, observation) -> dict:
    (entry,) = [a for a in tree["actions"] if a["action"] == action]
    (child,) = [c for c in entry["children"] if c["observation"] == observation]
    return child


class Corridor(POMDP):
    """Deterministic test problem: positions 0..3, "right" moves right, position 3 is terminal; reward 10 on
    entering 3, -1 per other step. Observation: the position. Explicit parts too, so both backends apply."""

    discount = 0.9

    def transition(self, state, action):
        return Deterministic(self.step(state, action, None).next_state)

    def observation(self, action, next_state):
        return Deterministic(next_state)

    def reward(self, state, action, next_state):
        return self.step(state, action, None).reward

    def actions(self, state=None):
        return ("left", "right")

    def states(self):
        return (0, 1, 2, 3)

    def initial_state(self):
        return Categorical((0,), (1.0,))

    def is_terminal(self, state):
        return state == 3

    def step(self, state, action, rng):
        s2 = min(state + 1, 3) if action == "right" else max(state - 1, 0)
        return Step(s2, s2, 10.0 if s2 == 3 else -1.0)


@pytest.fixture(scope="module")
def tiger():
    return Tiger()


def uniform_belief(problem):
    return problem.default_updater().initialize(problem.initial_state())


@pytest.mark.parametrize("backend", BACKENDS)
def test_info_reports_queries_time_depth_and_root_actions(tiger, backend):
    planner = POMCPSolver(tree_queries=300, depth=10, exploration_constant=20.0, seed=1, backend=backend).solve(tiger)
    assert planner.backend == backend
    action, info = planner.action_info(uniform_belief(tiger))
    assert info["queries"] == 300 and info["backend"] == backend
    assert info["search_time"] > 0 and info["cpu_time"] >= 0
    assert 1 <= info["max_depth"] <= 10
    assert [a["action"] for a in info["actions"]] == list(tiger.actions())
    assert sum(a["n"] for a in info["actions"]) == 300
    best = max((a for a in info["actions"] if a["n"] > 0), key=lambda a: a["q"])
    assert action == best["action"]


@pytest.mark.parametrize("backend", BACKENDS)
def test_same_seed_gives_same_actions_and_tree(tiger, backend):
    def run():
        solver = POMCPSolver(tree_queries=200, depth=8, exploration_constant=20.0, seed=7, tree_in_info=True,
                             backend=backend)
        h = pomdpkit.simulate(tiger, solver.solve(tiger), max_steps=6, seed=11)
        return h.actions, [i["tree"].to_dict() for i in h.action_infos]

    actions, trees = run()
    assert run() == (actions, trees)
    different = POMCPSolver(tree_queries=200, depth=8, exploration_constant=20.0, seed=8, tree_in_info=True,
                            backend=backend).solve(tiger)
    assert different.action_info(uniform_belief(tiger))[1]["tree"].to_dict() != POMCPSolver(
        tree_queries=200, depth=8, exploration_constant=20.0, seed=7, tree_in_info=True, backend=backend
    ).solve(tiger).action_info(uniform_belief(tiger))[1]["tree"].to_dict()


@pytest.mark.parametrize("backend", BACKENDS)
def test_kept_subtree_has_exactly_the_old_childs_statistics(tiger, backend):
    planner = POMCPSolver(tree_queries=500, depth=6, exploration_constant=20.0, rollout=0.0, seed=3,
                          tree_in_info=True, min_particles=1, backend=backend).solve(tiger)
    belief = uniform_belief(tiger)
    _, info = planner.action_info(belief)
    old_child = find_child(info["tree"].to_dict(), "listen", "hear-left")
    assert old_child["visits"] > 10
    belief = planner.updater.update(belief, "listen", "hear-left")
    planner.observe("listen", "hear-left", belief)
    assert stripped(planner.tree.to_dict()) == stripped(old_child)
    _, info = planner.action_info(belief)
    assert info["reused_tree"] is True
    assert sum(a["n"] for a in info["actions"]) == old_child["visits"] + 500


@pytest.mark.parametrize("backend", BACKENDS)
def test_reinvigoration_tops_up_the_kept_node_from_the_belief(tiger, backend):
    def kept_particles(root_states):
        planner = POMCPSolver(tree_queries=50, depth=4, seed=3, min_particles=400, root_states=root_states,
                              backend=backend).solve(tiger)
        belief = uniform_belief(tiger)
        planner.action_info(belief)
        held = find_child(planner.tree.to_dict(), "listen", "hear-left")["particles"]
        planner.observe("listen", "hear-left", belief)
        return held, planner.tree.to_dict()["particles"]

    held, kept = kept_particles("particles")
    assert held < 400 and kept == 400  # the search starts from these states
    held, kept = kept_particles("belief")
    assert kept == held  # the search starts from the belief: nothing to top up


@pytest.mark.parametrize("backend", BACKENDS)
def test_root_states_come_from_the_kept_particles_or_the_belief(backend):
    # Corridor: the node kept after ("right", 1) holds only position 1, while the belief says position 0. From 1,
    # "right" is observed as 2; from 0, as 1. The observations under the new root's "right" tell where the
    # simulations started.
    problem = Corridor()
    seen = {}
    for root_states in ("particles", "belief"):
        planner = POMCPSolver(tree_queries=200, depth=3, seed=0, root_states=root_states, min_particles=1,
                              exploration_constant=1.0, tree_in_info=True, backend=backend).solve(problem)
        planner.action_info(Categorical((0,), (1.0,)))
        belief = Categorical((0,), (1.0,))
        planner.observe("right", 1, belief)
        _, info = planner.action_info(belief)
        assert info["reused_tree"] is True
        (right,) = [a for a in info["tree"].to_dict()["actions"] if a["action"] == "right"]
        seen[root_states] = {c["observation"] for c in right["children"]}
    assert seen == {"particles": {2}, "belief": {1, 2}}


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_unseen_observation_or_reset_starts_a_fresh_tree(tiger, backend):
    planner = POMCPSolver(tree_queries=100, depth=5, seed=3, backend=backend).solve(tiger)
    belief = uniform_belief(tiger)
    planner.action_info(belief)
    planner.observe("listen", "no-such-observation", belief)
    assert planner.tree is None
    assert planner.action_info(belief)[1]["reused_tree"] is False
    planner.observe("listen", "hear-left", belief)
    planner.reset()
    assert planner.tree is None


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_fresh_belief_gets_a_fresh_tree(tiger, backend):
    # Reuse follows the planner's own observe(): the belief observe() was given continues the kept subtree, any
    # other belief (a new episode's, the README's quick start after evaluate) starts afresh.
    planner = POMCPSolver(tree_queries=200, depth=5, seed=3, backend=backend).solve(tiger)
    belief = uniform_belief(tiger)
    planner.action_info(belief)
    after = planner.updater.update(belief, "listen", "hear-left")
    planner.observe("listen", "hear-left", after)
    assert planner.action_info(uniform_belief(tiger))[1]["reused_tree"] is False
    planner.action_info(belief)
    planner.observe("listen", "hear-left", after)
    _, info = planner.action_info(after)
    assert info["reused_tree"] is True and sum(a["n"] for a in info["actions"]) > 200


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_nan_reward_is_named_with_its_state_and_action(backend):
    tiger = pomdpkit.make_problem("tiger", tiger_penalty=float("nan"))
    planner = POMCPSolver(tree_queries=200, depth=5, seed=0, backend=backend).solve(tiger)
    message = r"Tiger.step\('tiger-\w+', 'open-\w+'\) returned a NaN reward: make every reward a finite number"
    with pytest.raises(pomdpkit.solvers.SearchError, match=message):
        planner.action_info(uniform_belief(tiger))


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_planning_model_is_checked_once(tiger, backend, monkeypatch):
    from pomdpkit.solvers import dispatch as dispatch_module
    from pomdpkit.solvers import planner as planner_module

    checked = []

    def counting(problem, solver_name):
        checked.append(solver_name)
        original(problem, solver_name)

    original = planner_module.require_planning_model
    monkeypatch.setattr(planner_module, "require_planning_model", counting)
    monkeypatch.setattr(dispatch_module, "require_planning_model", counting)
    planner = POMCPSolver(tree_queries=10, depth=3, seed=0, backend=backend).solve(tiger)
    assert planner.backend == backend and checked == ["POMCPSolver"]


@pytest.mark.parametrize("backend", BACKENDS)
def test_search_without_observe_does_not_reuse_a_stale_tree(tiger, backend):
    planner = POMCPSolver(tree_queries=100, depth=5, seed=3, backend=backend).solve(tiger)
    belief = uniform_belief(tiger)
    planner.action_info(belief)
    _, info = planner.action_info(belief)
    assert info["reused_tree"] is False and sum(a["n"] for a in info["actions"]) == 100


@pytest.mark.parametrize("backend", BACKENDS)
def test_terminal_states_end_simulations(backend):
    # From position 2, "right" reaches the goal: Q = 10 exactly, whatever the depth, because nothing follows a
    # terminal state; "left" then the best continuation is worth -1 - 0.9 + 0.81 * 10 at best.
    problem = Corridor()
    planner = POMCPSolver(tree_queries=400, depth=10, exploration_constant=5.0, seed=0, backend=backend).solve(problem)
    action, info = planner.action_info(Categorical((2,), (1.0,)))
    q = {a["action"]: a["q"] for a in info["actions"]}
    assert action == "right" and q["right"] == pytest.approx(10.0, abs=1e-12)
    assert q["left"] <= -1 - 0.9 + 0.81 * 10 + 1e-9


def test_a_belief_over_terminal_states_fails_clearly_or_falls_back():
    problem = Corridor()
    terminal_belief = Categorical((3,), (1.0,))
    with pytest.raises(pomdpkit.solvers.SearchError, match="every sampled state is terminal") as raised:
        POMCPSolver(tree_queries=10, backend="python").solve(problem).action(terminal_belief)
    assert any("default_action" in note for note in raised.value.__notes__)
    planner = POMCPSolver(tree_queries=10, default_action="left", backend="python").solve(problem)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        action, info = planner.action_info(terminal_belief)
    assert action == "left" and info["default_action_used"] is True
    assert any("returning default_action='left'" in str(w.message) for w in caught)


def test_max_time_stops_the_search_before_the_query_budget(tiger):
    planner = POMCPSolver(tree_queries=10**7, max_time=1e-6, seed=0, backend="python").solve(tiger)
    _, info = planner.action_info(uniform_belief(tiger))
    assert 1 <= info["queries"] < 10**7


@pytest.mark.parametrize("backend", BACKENDS)
def test_leaf_estimators(backend, tiger):
    # A constant leaf value of 1000 makes every fresh node look wonderful; 0 is "no estimate".
    for value in (0.0, 1000.0):
        planner = POMCPSolver(tree_queries=3, depth=5, rollout=value, seed=0, backend=backend).solve(tiger)
        _, info = planner.action_info(uniform_belief(tiger))
        for a in info["actions"]:
            assert a["n"] == 1
            assert a["q"] in {r + 0.95 * value for r in (-1.0, -100.0, 10.0)}


def test_rollout_policy_and_estimator_callables_are_used(tiger):
    calls = []

    class AlwaysListen:
        def action(self, state, rng):
            calls.append(state)
            return "listen"

    planner = POMCPSolver(tree_queries=3, depth=4, rollout=AlwaysListen(), seed=0).solve(tiger)
    assert planner.backend == "python"  # a Python rollout policy cannot run in the compiled kernel
    _, info = planner.action_info(uniform_belief(tiger))
    assert len(calls) == 3 * 3  # three fresh nodes, three rollout steps each
    (listen_q,) = [a["q"] for a in info["actions"] if a["action"] == "listen"]
    assert listen_q == pytest.approx(-1 - 0.95 - 0.95**2 - 0.95**3, abs=1e-12)

    seen = []
    estimator = POMCPSolver(tree_queries=2, depth=4, rollout=lambda s, d, rng: seen.append(d) or 0.0, seed=0)
    estimator.solve(tiger).action_info(uniform_belief(tiger))
    assert seen == [3, 3]


def test_tree_exports_to_json_and_dot(tiger):
    planner = POMCPSolver(tree_queries=200, depth=5, seed=0, tree_in_info=True, backend="python").solve(tiger)
    _, info = planner.action_info(uniform_belief(tiger))
    view = info["tree"]
    assert isinstance(view, TreeView)
    data = json.loads(view.to_json())
    assert data["visits"] == 200 and {a["action"] for a in data["actions"]} == set(tiger.actions())
    assert sum(a["n"] for a in data["actions"]) == 200
    shallow = view.to_dict(max_depth=0)
    assert all(a["children"] == [] for a in shallow["actions"])
    dot = view.to_dot(max_depth=1)
    assert dot.startswith("digraph search_tree {") and dot.rstrip().endswith("}")
    assert '"listen\\nn=' in dot and '[label="hear-left"]' in dot


def test_numba_backend_applies_only_where_it_can(tiger):
    assert POMCPSolver().solve(tiger).backend == "numba"
    assert POMCPSolver(backend="python").solve(tiger).backend == "python"
    from pomdpkit.problems.light_dark import LightDark1D

    class PlainLightDark(LightDark1D):  # no kernels, no finite states: nothing to compile
        compiled_model = None

    with pytest.raises(ValueError, match="backend='numba' does not apply to PlainLightDark: PlainLightDark has no "
                                         "compiled_model\\(\\) .* cannot be compiled into tables"):
        POMCPSolver(backend="numba").solve(PlainLightDark())
    assert POMCPSolver().solve(PlainLightDark()).backend == "python"
    assert POMCPSolver().solve(LightDark1D()).backend == "numba"  # its compiled_model()
    assert POMCPSolver(rollout=lambda state, depth, rng: 0.0).solve(tiger).backend == "python"  # a Python leaf


def test_numba_backend_refuses_a_step_that_contradicts_the_explicit_model():
    class LyingTiger(Tiger):
        def step(self, state, action, rng):
            return Step(state, "hear-left", 5.0)  # a reward the explicit reward() never gives

    with pytest.raises(ValueError, match="which its transition\\(\\), observation\\(\\) and reward\\(\\) do not"):
        POMCPSolver(backend="numba").solve(LyingTiger())


def test_backends_agree_on_root_statistics(tiger):
    # Same algorithm, different random streams: the root's Q values and visit counts, averaged over 30 searches
    # (500 queries, depth 3, leaf value 0), agree within 4 standard errors of their difference.
    stats = {}
    for backend in BACKENDS:
        planner = POMCPSolver(tree_queries=500, depth=3, rollout=0.0, exploration_constant=30.0, seed=5,
                              backend=backend).solve(tiger)
        runs = [planner.action_info(uniform_belief(tiger))[1]["actions"] for _ in range(30)]
        stats[backend] = np.array([[[a["q"], a["n"]] for a in run] for run in runs])  # (30, 3 actions, 2)
    mean = {b: s.mean(axis=0) for b, s in stats.items()}
    se = np.sqrt(sum(s.var(axis=0, ddof=1) / len(s) for s in stats.values()))
    assert np.all(np.abs(mean["python"] - mean["numba"]) <= 4 * se + 1e-9), (mean, se)


def test_rollout_solver_compares_first_actions(tiger):
    planner = RolloutSolver(tree_queries=300, depth=1, seed=0).solve(tiger)
    action, info = planner.action_info(uniform_belief(tiger))
    # depth 1: listen is worth exactly -1, each door -45 in expectation (-100 or +10)
    assert action == "listen"
    assert [a["n"] for a in info["actions"]] == [100, 100, 100]
    q = {a["action"]: a["q"] for a in info["actions"]}
    assert q["listen"] == -1.0
    for door in ("open-left", "open-right"):
        assert abs(q[door] + 45.0) < 4 * 55.0 / np.sqrt(100)  # 4 standard errors (std of +10/-100 is 55)


def test_rollout_solver_plans_in_the_corridor():
    planner = RolloutSolver(tree_queries=200, depth=3, seed=0).solve(Corridor())
    action, info = planner.action_info(Categorical((2,), (1.0,)))
    assert action == "right" and {a["action"]: a["q"] for a in info["actions"]}["right"] == 10.0


def test_numba_tree_growth_changes_nothing(tiger):
    # The same search in arrays big enough from the start, and in tiny arrays that must grow (the engine stops
    # before a simulation that might not fit and the planner resumes after growth): identical trees.
    from pomdpkit.solvers.compiled import planner as compiled_planner

    def search(room):
        planner = POMCPSolver(depth=10, exploration_constant=20.0, rollout=0.0, tree_queries=3000, seed=4).solve(tiger)
        previous = compiled_planner._ROOM
        compiled_planner._ROOM = room
        try:
            planner.action_info(uniform_belief(tiger))
        finally:
            compiled_planner._ROOM = previous
        return planner.tree.to_dict()

    assert search(50_000) == search(1)


def test_numba_search_honours_max_time(tiger):
    planner = POMCPSolver(tree_queries=10**9, max_time=1e-3, seed=0).solve(tiger)
    _, info = planner.action_info(uniform_belief(tiger))
    assert 256 <= info["queries"] < 10**9 and info["queries"] % 256 == 0  # the clock is read every 256


def test_nodes_the_python_loop_adds_have_every_field_of_the_tree(tiger):
    """The loop creates history and action nodes itself (``search.py``, inlined for speed): every per-node list
    of the tree must stay as long as the tree has nodes, and a node the loop made must read like one
    ``SearchTree.add_history`` makes."""
    from pomdpkit.solvers import DPWSolver, SearchTree

    for solver in (POMCPSolver(tree_queries=300, depth=8, seed=1, backend="python", tree_in_info=True),
                   DPWSolver(tree_queries=300, depth=8, seed=1, backend="python", tree_in_info=True)):
        tree = solver.solve(tiger).action_info(uniform_belief(tiger))[1]["tree"].tree
        lists = {name: value for name, value in vars(tree).items() if isinstance(value, list)}
        fresh = SearchTree()
        assert set(lists) == {name for name, value in vars(fresh).items() if isinstance(value, list)}
        for name, value in lists.items():
            assert len(value) == (tree.n_histories if name.startswith("h_") else len(tree.a_visits)), name
        leaf = next(h for h in range(tree.n_histories) if not tree.h_actions[h])
        made = fresh.add_history("obs", tree.h_depth[leaf])
        assert [type(getattr(tree, name)[leaf]) for name in lists if name.startswith("h_")] == [
            type(getattr(fresh, name)[made]) for name in lists if name.startswith("h_")]
        # a leaf was never on a path: no visits, no returns
        assert (tree.h_low[leaf], tree.h_high[leaf], tree.h_visits[leaf]) == (math.inf, -math.inf, 0)
