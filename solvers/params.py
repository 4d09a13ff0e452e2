"""Validated solver configurations: frozen attrs classes whose fields are the solver parameters.

A solver *is* its configuration: ``POMCPSolver(depth=15, tree_queries=2000)`` validates every value on
construction and rejects unknown names with a did-you-mean hint; ``solver.solve(problem)`` returns a planner
(``solve`` comes from :class:`~pomdpkit.solvers.dispatch.ChoosesBackend`, which sits above the planners: this
module is below them).
"""

from __future__ import annotations

import difflib
import math
import numbers
from typing import Any

import attrs
import numpy as np


class _Raise:
    """Sentinel of ``default_action``: re-raise when the search fails instead of falling back."""

    def __repr__(self) -> str:
        return "RAISE"


RAISE = _Raise()


# --- validators: each names the parameter, the rule, the value and how to fix it ---------------------------
def integer_at_least(minimum: int):
    def check(instance, attribute, value):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
            raise ValueError(f"{attribute.name} must be an integer >= {minimum}, got {value!r}")

    return check


def positive_time(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not value > 0:
        raise ValueError(f"{attribute.name} must be a time in seconds > 0 (math.inf for no limit), got {value!r}")


def _finite_number(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{attribute.name} must be a finite number, got {value!r}")


def _unit_interval(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 <= value <= 1.0:
        raise ValueError(f"{attribute.name} must be in [0, 1], got {value!r}")


def _positive_number(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or not value > 0:
        raise ValueError(f"{attribute.name} must be a finite number > 0, got {value!r}")


def _optional_exploration(instance, attribute, value):
    if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Real)
                              or not math.isfinite(value) or value < 0):
        raise ValueError(f"exploration_constant must be a finite number >= 0 (UCB1's c, in reward units) or None "
                         f"(the normalised criterion, no reward scale needed), got {value!r}")


def _criterion(instance, attribute, value):
    from .criteria import CRITERIA

    if value is None or (isinstance(value, str) and value in CRITERIA):
        return
    if isinstance(value, str) or not callable(getattr(value, "selector", None)):
        raise ValueError(f"criterion must be None (automatic), one of {', '.join(map(repr, CRITERIA))} or an object "
                         f"with selector(tree) and kernel() (see pomdpkit.solvers.criteria), got {value!r}")


def _optional_seed(instance, attribute, value):
    if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0):
        raise ValueError(f"seed must be a non-negative integer or None, got {value!r}")


def _optional_generator(instance, attribute, value):
    if value is not None and not isinstance(value, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator (numpy.random.default_rng(seed)), got {value!r}")


def _rollout_kind(instance, attribute, value):
    from .estimators import describe_rollout

    describe_rollout(value)  # raises a TypeError naming the four accepted kinds


def _root_states_name(instance, attribute, value):
    if value not in ("belief", "particles"):
        raise ValueError(f"root_states must be 'belief' or 'particles', got {value!r}")


def _optional_callable(instance, attribute, value):
    if value is not None and not callable(value):
        raise ValueError(f"{attribute.name} must be a callable (state, rng) -> action or None, got {value!r}")


BACKENDS = ("auto", "python", "numba")
"""What runs a tree search's simulations: "python" (the problem's ``step``), "numba" (compiled kernels) or "auto"."""


def backend_name(instance, attribute, value):
    if value not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(map(repr, BACKENDS))}, got {value!r}")


class KeywordsOnly:
    """``__init__(**params)``: unknown names fail with a did-you-mean before attrs validates the values."""

    def __init__(self, **params: Any):
        names = [f.name for f in attrs.fields(type(self))]
        for key in params:
            if key not in names:
                close = difflib.get_close_matches(key, names, n=1)
                hint = f" Did you mean {close[0]!r}?" if close else ""
                raise TypeError(
                    f"{type(self).__name__} has no parameter {key!r}.{hint} Its parameters are: {', '.join(names)}."
                )
        self.__attrs_init__(**params)


@attrs.frozen(init=False, eq=False)
class SearchParams(KeywordsOnly):
    """Parameters shared by every online solver.

    - ``depth``: simulation horizon in steps from the root, tree and rollout together (>= 1);
    - ``tree_queries``: simulations per decision (>= 1); ``max_time``: wall-clock seconds per decision; the search
      stops at whichever budget ends first (anytime);
    - ``rollout``: how a simulation's tail is valued: None = the problem's ``default_rollout()`` when it offers
      one (e.g. Light Dark's fully observable value), else uniformly random actions to the depth limit;
      "random" = uniformly random actions whatever the problem offers; an object with ``action(state, rng)`` =
      that rollout policy; a callable ``estimate(state, depth_remaining, rng) -> float`` = a leaf value
      estimator; a number = a constant leaf value;
    - ``seed`` or ``rng``: the one source of the planner's randomness (same seed, same actions);
    - ``default_action``: ``RAISE`` (default) re-raises a failed search; any other value is returned instead, with
      a warning;
    - ``backend``: "numba" searches in one compiled call per decision (the problem's ``compiled_model()``, or its
      tables when it is finite and explicit; the rollout random, a constant or with a ``compiled_leaf``),
      "python" with the problem's own ``step``, "auto" (default) numba where it applies, else python.
    """

    depth: int = attrs.field(default=20, validator=integer_at_least(1))
    tree_queries: int = attrs.field(default=1000, validator=integer_at_least(1))
    max_time: float = attrs.field(default=math.inf, validator=positive_time)
    rollout: Any = attrs.field(default=None, validator=_rollout_kind)
    seed: int | None = attrs.field(default=None, validator=_optional_seed)
    rng: np.random.Generator | None = attrs.field(default=None, validator=_optional_generator, repr=False)
    default_action: Any = attrs.field(default=RAISE)
    backend: str = attrs.field(default="auto", validator=backend_name)

    def __attrs_post_init__(self) -> None:
        if self.seed is not None and self.rng is not None:
            raise ValueError("give seed or rng, not both: the planner draws all randomness from one Generator")

    def make_rng(self) -> np.random.Generator:
        """The planner's Generator: ``rng`` itself, else a fresh one seeded from ``seed``."""
        return self.rng if self.rng is not None else np.random.default_rng(self.seed)

    def for_problem(self, problem: Any) -> SearchParams:
        """These parameters with ``rollout=None`` replaced by the problem's ``default_rollout()``, when it
        offers one (a copy; ``self`` when nothing changes)."""
        offer = getattr(problem, "default_rollout", None)
        rollout = offer() if self.rollout is None and offer is not None else None
        if rollout is None:
            return self
        return attrs.evolve(self, rollout=rollout)

    def shape(self) -> SearchShape:
        """What this solver asks of the search loop."""
        raise NotImplementedError


@attrs.frozen(init=False, eq=False)
class TreeSearchParams(SearchParams):
    """Parameters of the tree searches (POMCP and POMCP-DPW), besides :class:`SearchParams`.

    - ``criterion``: how an action is chosen at a node (:mod:`pomdpkit.solvers.criteria`): None (default) is
      UCB1 with ``exploration_constant`` when that is given, else the normalised UCB1 (exploration scaled to the
      spread of the returns seen at the node: no reward scale needed); or a name ("ucb1", "normalized-ucb") or a
      criterion object (``UCB1(c=20)``, ``NormalizedUCB(c=2)``);
    - ``exploration_constant``: UCB1's c, in reward units (>= 0, finite), or None;
    - ``init_n``, ``init_q``: visit count and value a new action node starts with (0 visits: every action is
      tried once before the criterion compares them);
    - ``tree_in_info``: put a :class:`~pomdpkit.solvers.export.TreeView` of the tree in ``info["tree"]``;
    - ``reuse_tree``: after a real step keep the subtree under the real action and observation;
    - ``root_states``: where a search on a kept subtree draws its root states: "belief" (default), the updater's
      belief as in a fresh search; "particles", the kept node's own states, as in the original POMCP;
    - ``min_particles``: with "particles", when the kept node holds fewer states than this, it is topped up with
      samples of the updater's belief (particle reinvigoration) before the next search.
    """

    criterion: Any = attrs.field(default=None, validator=_criterion)
    exploration_constant: float | None = attrs.field(default=None, validator=_optional_exploration)
    init_n: int = attrs.field(default=0, validator=integer_at_least(0))
    init_q: float = attrs.field(default=0.0, validator=_finite_number)
    tree_in_info: bool = attrs.field(default=False, validator=attrs.validators.instance_of(bool))
    reuse_tree: bool = attrs.field(default=True, validator=attrs.validators.instance_of(bool))
    root_states: str = attrs.field(default="belief", validator=_root_states_name)
    min_particles: int = attrs.field(default=100, validator=integer_at_least(1))

    def selection(self):
        """The criterion object this configuration selects actions with."""
        from .criteria import CRITERIA, UCB1, NormalizedUCB

        criterion = self.criterion
        if criterion is None:
            return NormalizedUCB() if self.exploration_constant is None else UCB1(self.exploration_constant)
        if isinstance(criterion, str):
            if criterion == "ucb1":
                return UCB1(1.0 if self.exploration_constant is None else self.exploration_constant)
            if criterion == "normalized-ucb" and self.exploration_constant is not None:
                return NormalizedUCB(self.exploration_constant)
            return CRITERIA[criterion]()
        return criterion


@attrs.frozen(init=False, eq=False)
class WideningParams(TreeSearchParams):
    """Double progressive widening (POMCP-DPW), besides :class:`TreeSearchParams`.

    An action node (h, a) visited N times gets a new observation child only while it has fewer than
    ``k_observation * N ** alpha_observation`` children; otherwise the search revisits an existing child chosen
    in proportion to its visits. Action widening (``k_action``, ``alpha_action``) applies when ``next_action``
    (a callable ``(state, rng) -> action``) is given or the problem's actions are a space with ``sample(rng)``.
    """

    k_observation: float = attrs.field(default=10.0, validator=_positive_number)
    alpha_observation: float = attrs.field(default=0.5, validator=_unit_interval)
    k_action: float = attrs.field(default=10.0, validator=_positive_number)
    alpha_action: float = attrs.field(default=0.5, validator=_unit_interval)
    next_action: Any = attrs.field(default=None, validator=_optional_callable)


@attrs.frozen
class SearchShape:
    """What a solver's configuration asks of the one search loop (Python and compiled alike).

    - ``criterion``: action selection (:mod:`pomdpkit.solvers.criteria`);
    - ``k_observation``, ``alpha_observation``: observation widening, ``inf`` for none (POMCP);
    - ``expand``: whether simulations add nodes below the root (False: rollout-only planning);
    - ``weighted``: observation nodes hold particles weighted by the observation density and simulations go on
      from a particle drawn by weight (POMCPOW), rather than from the state the step produced;
    - ``next_action``, ``k_action``, ``alpha_action``: action widening (Python only), None for all actions;
    - ``init_n``, ``init_q``: a new action node's prior visits and value;
    - ``reuse_tree``, ``root_states``, ``min_particles``, ``tree_in_info``: as in :class:`TreeSearchParams`.
    """

    criterion: Any
    k_observation: float = math.inf
    alpha_observation: float = 1.0
    expand: bool = True
    weighted: bool = False
    next_action: Any = None
    k_action: float = math.inf
    alpha_action: float = 1.0
    init_n: int = 0
    init_q: float = 0.0
    reuse_tree: bool = False
    root_states: str = "belief"
    min_particles: int = 100
    tree_in_info: bool = False


def tree_shape(params: TreeSearchParams, **widening: Any) -> SearchShape:
    """The shape of a tree search with ``params``' criterion, priors and reuse, and the given widening."""
    return SearchShape(params.selection(), init_n=params.init_n, init_q=params.init_q, reuse_tree=params.reuse_tree,
                       root_states=params.root_states, min_particles=params.min_particles,
                       tree_in_info=params.tree_in_info, **widening)
