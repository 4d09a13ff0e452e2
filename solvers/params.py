"""Validated solver configurations: frozen attrs classes whose fields are the solver parameters.

A solver *is* its configuration: ``POMCPSolver(depth=15, tree_queries=2000)`` validates every value on
construction and rejects unknown names with a did-you-mean hint; ``solver.solve(problem)`` returns a planner.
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
def _integer_at_least(minimum: int):
    def check(instance, attribute, value):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
            raise ValueError(f"{attribute.name} must be an integer >= {minimum}, got {value!r}")

    return check


def _number_at_least(minimum: float):
    def check(instance, attribute, value):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or math.isnan(value) or value < minimum:
            raise ValueError(f"{attribute.name} must be a number >= {minimum}, got {value!r}")

    return check


def _positive_time(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not value > 0:
        raise ValueError(f"{attribute.name} must be a time in seconds > 0 (math.inf for no limit), got {value!r}")


def _finite_number(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{attribute.name} must be a finite number, got {value!r}")


def _unit_interval(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 <= value <= 1.0:
        raise ValueError(f"{attribute.name} must be in [0, 1], got {value!r}")


def _positive_number(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not value > 0:
        raise ValueError(f"{attribute.name} must be a number > 0, got {value!r}")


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


class _KeywordsOnly:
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
        if self.seed is not None and self.rng is not None:
            raise ValueError("give seed or rng, not both: the planner draws all randomness from one Generator")

    def make_rng(self) -> np.random.Generator:
        """The planner's Generator: ``rng`` itself, else a fresh one seeded from ``seed``."""
        return self.rng if self.rng is not None else np.random.default_rng(self.seed)


@attrs.frozen(init=False, eq=False)
class SearchParams(_KeywordsOnly):
    """Parameters shared by every online solver.

    - ``depth``: simulation horizon in steps from the root, tree and rollout together (>= 1);
    - ``tree_queries``: simulations per decision (>= 1); ``max_time``: wall-clock seconds per decision; the search
      stops at whichever budget ends first (anytime);
    - ``rollout``: how a simulation's tail is valued: None = uniformly random actions to the depth limit; an
      object with ``action(state, rng)`` = that rollout policy; a callable ``estimate(state, depth_remaining,
      rng) -> float`` = a leaf value estimator; a number = a constant leaf value;
    - ``seed`` or ``rng``: the one source of the planner's randomness (same seed, same actions);
    - ``default_action``: ``RAISE`` (default) re-raises a failed search; any other value is returned instead, with
      a warning.
    """

    depth: int = attrs.field(default=20, validator=_integer_at_least(1))
    tree_queries: int = attrs.field(default=1000, validator=_integer_at_least(1))
    max_time: float = attrs.field(default=math.inf, validator=_positive_time)
    rollout: Any = attrs.field(default=None, validator=_rollout_kind)
    seed: int | None = attrs.field(default=None, validator=_optional_seed)
    rng: np.random.Generator | None = attrs.field(default=None, validator=_optional_generator, repr=False)
    default_action: Any = attrs.field(default=RAISE)


@attrs.frozen(init=False, eq=False)
class TreeSearchParams(SearchParams):
    """Parameters of the tree searches (POMCP and POMCP-DPW), besides :class:`SearchParams`.

    - ``exploration_constant``: UCB1's c, in reward units (>= 0); scale it to the spread of returns;
    - ``init_n``, ``init_q``: visit count and value a new action node starts with;
    - ``tree_in_info``: put a :class:`~pomdpkit.solvers.export.TreeView` of the tree in ``info["tree"]``;
    - ``reuse_tree``: after a real step keep the subtree under the real action and observation;
    - ``root_states``: where a search on a kept subtree draws its root states: "belief" (default), the updater's
      belief as in a fresh search; "particles", the kept node's own states, as in the original POMCP;
    - ``min_particles``: with "particles", when the kept node holds fewer states than this, it is topped up with
      samples of the updater's belief (particle reinvigoration) before the next search.
    """

    exploration_constant: float = attrs.field(default=1.0, validator=_number_at_least(0.0))
    init_n: int = attrs.field(default=0, validator=_integer_at_least(0))
    init_q: float = attrs.field(default=0.0, validator=_finite_number)
    tree_in_info: bool = attrs.field(default=False, validator=attrs.validators.instance_of(bool))
    reuse_tree: bool = attrs.field(default=True, validator=attrs.validators.instance_of(bool))
    root_states: str = attrs.field(default="belief", validator=_root_states_name)
    min_particles: int = attrs.field(default=100, validator=_integer_at_least(1))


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
