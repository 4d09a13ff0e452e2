"""What the Python search loop stores only when something reads it, and that leaving it out changes no statistic."""

import pomdpkit
from pomdpkit.problems.crying_baby import CryingBaby
from pomdpkit.problems.tiger import Tiger
from pomdpkit.solvers import POMCPSolver


def episode_infos(problem, **settings) -> list:
    """Root statistics and tree sizes of every decision of two 6-step episodes."""
    planner = POMCPSolver(tree_queries=400, depth=12, seed=2, backend="python", **settings).solve(problem)
    infos = []
    for seed in pomdpkit.episode_seeds(4, 2):
        history = pomdpkit.simulate(problem, planner, max_steps=6, seed=seed, keep_beliefs=False)
        infos.extend((i["actions"], i["max_depth"], i["tree_size"]) for i in history.action_infos)
    return infos


def test_particles_below_the_root_are_kept_only_where_read():
    tiger = Tiger()
    belief = tiger.initial_state()
    plain = POMCPSolver(tree_queries=300, depth=8, seed=1, backend="python").solve(tiger)
    plain.action_info(belief)
    assert not any(plain.tree.tree.h_particles)  # root_states="belief", no tree in info: nothing reads them
    for reader in (dict(tree_in_info=True), dict(root_states="particles")):
        planner = POMCPSolver(tree_queries=300, depth=8, seed=1, backend="python", **reader).solve(tiger)
        planner.action_info(belief)
        tree = planner.tree.tree
        assert all(tree.h_particles[h] for h in range(1, tree.n_histories))
        assert [len(p) for p in tree.h_particles[1:]] == tree.h_arrivals[1:]  # one state per arrival


def test_storing_particles_or_not_gives_the_same_search():
    for problem in (Tiger(), CryingBaby()):
        assert episode_infos(problem) == episode_infos(problem, tree_in_info=True)
