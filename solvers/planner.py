"""What every online planner shares: the budget loop, ``info``, failure handling, the updater and root sampling.

A subclass implements ``_search(belief, queries, deadline) -> (root_actions, queries_done, max_depth, extra)``
where ``root_actions`` lists ``(action, n, q)`` for each action at the root, optionally with a fourth item, a dict
of more statistics for that action's entry in ``info["actions"]``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from pomdpkit import POMDP, Categorical, Deterministic, Particles, Policy

from .estimators import leaf_estimator
from .params import RAISE, SearchParams

_ROOT_BLOCK = 1024  # root states drawn per refill of a categorical or particle belief


class SearchError(RuntimeError):
    """The search produced no usable action; the message says why and how to avoid it."""


def finite_actions(problem: POMDP) -> tuple | None:
    """``problem.actions()`` as a tuple, or None when it is a space with ``sample(rng)`` and no length."""
    actions = problem.actions()
    if hasattr(actions, "__len__"):
        actions = tuple(actions)
        if not actions:
            raise ValueError(f"{type(problem).__name__}.actions() is empty: a planner needs at least one action")
        return actions
    if callable(getattr(actions, "sample", None)):
        return None
    raise TypeError(
        f"{type(problem).__name__}.actions() returned {actions!r}: return a finite sequence of actions or a space "
        "with sample(rng)"
    )


def require_planning_model(problem: Any, solver_name: str) -> None:
    """Raise a clear error when ``problem`` lacks what an online planner needs: a POMDP with a generative model
    (``step``, or ``transition``/``observation``/``reward``) and a discount in (0, 1]."""
    if not isinstance(problem, POMDP):
        raise TypeError(f"{solver_name}.solve needs a pomdpkit.POMDP, got {type(problem).__name__}")
    if not problem.has_generative_model():
        raise TypeError(
            f"{solver_name} simulates {type(problem).__name__} with step(state, action, rng): implement step, or "
            "transition(), observation() and reward()"
        )
    gamma = getattr(problem, "discount", None)
    if not isinstance(gamma, int | float) or not 0.0 < gamma <= 1.0:
        raise ValueError(f"{type(problem).__name__}.discount must be in (0, 1], got {gamma!r}")


def state_sampler(belief: Any, rng: np.random.Generator) -> Callable[[], Any]:
    """A function returning one state drawn from ``belief`` per call.

    Categorical and particle beliefs are sampled by inverting their cumulative weights on blocks of uniforms (the
    same distribution as ``belief.sample`` at a fraction of the cost); any other belief calls ``belief.sample(rng)``.
    """
    if isinstance(belief, Deterministic):
        value = belief.value
        return lambda: value
    if isinstance(belief, Categorical | Particles):
        values = belief.values if isinstance(belief, Categorical) else belief.states
        weights = belief.probabilities if isinstance(belief, Categorical) else belief.weights
        cumulative = np.cumsum(weights)
        cumulative[-1] = np.inf  # rounding must never send a draw past the last value
        block: list[int] = []

        def draw() -> Any:
            if not block:
                block.extend(np.searchsorted(cumulative, rng.random(_ROOT_BLOCK), side="right").tolist()[::-1])
            return values[block.pop()]

        return draw
    sample = getattr(belief, "sample", None)
    if not callable(sample):
        raise TypeError(f"a belief must have sample(rng); got {type(belief).__name__}")
    return lambda: sample(rng)


class ProblemUpdater:
    """The ``updater`` of a planner of ``self.problem``: ``problem.default_updater()``, built when first read, until
    one is set (POMDPs.jl's ``updater(policy)``: the default belief updater belongs to the planner)."""

    problem: POMDP
    _updater: Any = None

    @property
    def updater(self) -> Any:
        """The belief updater this planner expects (default: ``problem.default_updater()``)."""
        if self._updater is None:
            self._updater = self.problem.default_updater()
        return self._updater

    @updater.setter
    def updater(self, updater: Any) -> None:
        self._updater = updater


class OnlinePlanner(ProblemUpdater, Policy):
    """A policy that plans at every step from the current belief by simulating ``problem``."""

    backend = "python"  # what runs the simulations: the problem's own step ("python") or a compiled kernel

    def __init__(self, solver: SearchParams, problem: POMDP, checked: bool = False):
        if not checked:
            require_planning_model(problem, type(solver).__name__)
        self.solver = solver
        self.problem = problem
        self.rng = solver.make_rng()
        self.actions = finite_actions(problem)
        self.estimate_leaf = leaf_estimator(solver.rollout, problem, self.actions)
        self._kept_for: Any = None  # the belief observe() kept a subtree for; only that belief reuses it

    def seed(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def action_info(self, belief: Any) -> tuple[Any, dict]:
        """Plan from ``belief``. ``info`` holds ``queries`` (simulations run), ``search_time`` (wall-clock s),
        ``cpu_time`` (this thread's CPU s), ``max_depth`` (depth in actions of the deepest tree node a simulation
        reached), ``actions`` (``{"action", "n", "q"}`` per root action: visits and mean discounted return) and
        ``backend``; see the subclass for more."""
        solver = self.solver
        start, cpu_start = time.perf_counter(), time.thread_time()
        deadline = start + solver.max_time if math.isfinite(solver.max_time) else None
        try:
            root_actions, queries, max_depth, extra = self._search(belief, solver.tree_queries, deadline)
            action = _best_action(root_actions, lambda: self._diagnose_nan(belief))
        except Exception as error:
            if solver.default_action is RAISE:
                error.add_note(f"{type(solver).__name__}: pass default_action=... to fall back instead of raising")
                raise
            warnings.warn(
                f"{type(solver).__name__} search failed ({type(error).__name__}: {error}); returning "
                f"default_action={solver.default_action!r}",
                RuntimeWarning,
                stacklevel=2,
            )
            return solver.default_action, {"error": f"{type(error).__name__}: {error}", "queries": 0,
                                           "search_time": time.perf_counter() - start,
                                           "cpu_time": time.thread_time() - cpu_start, "max_depth": 0,
                                           "actions": [], "backend": self.backend, "default_action_used": True}
        info = {
            "queries": queries,
            "search_time": time.perf_counter() - start,
            "cpu_time": time.thread_time() - cpu_start,
            "max_depth": max_depth,
            "actions": [{"action": a, "n": n, "q": q, **(more[0] if more else {})} for a, n, q, *more in root_actions],
            "backend": self.backend,
        }
        info.update(extra)
        return action, info

    def _search(self, belief: Any, queries: int, deadline: float | None):
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the kept subtree: the next search starts afresh."""
        self._kept_for = None

    def reuses_tree(self, belief: Any) -> bool:
        """Whether a search from ``belief`` continues the subtree kept by :meth:`observe`: only the belief that
        ``observe`` was given (the planner's own next step), never a fresh one."""
        return self._kept_for is not None and self._kept_for is belief

    def _diagnose_nan(self, belief: Any) -> str:
        """Where a NaN return comes from: a step's reward from a belief sample, else the leaf estimator."""
        draw, rng = state_sampler(belief, np.random.default_rng(0)), np.random.default_rng(0)
        for _ in range(100):
            state = draw()
            for action in self.actions or ():
                reward = self.problem.step(state, action, rng)[2]
                if reward != reward:
                    return (f"{type(self.problem).__name__}.step({state!r}, {action!r}) returned a NaN reward: "
                            "make every reward a finite number (check the problem's parameters)")
        return ("a simulated return is NaN: a step below the root returned a NaN reward or the leaf estimator "
                f"({type(self.estimate_leaf).__name__}) a NaN value; make both finite")


def _best_action(root_actions: list[tuple[Any, int, float]], diagnose_nan: Callable[[], str] | None = None) -> Any:
    """The visited root action with the highest Q (the first one on a tie)."""
    best, best_q = None, -math.inf
    for action, n, q, *_ in root_actions:
        if n > 0 and q > best_q:
            best, best_q = action, q
    if best is None and diagnose_nan is not None and any(n > 0 and q != q for _, n, q, *_ in root_actions):
        raise SearchError(diagnose_nan())
    if best is None:
        raise SearchError(
            "no simulation took an action at the root: every sampled state is terminal (or the budget allowed no "
            "simulation); plan only from beliefs over non-terminal states"
        )
    return best
