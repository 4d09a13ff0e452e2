"""The experiments' policy rows: building them from scoped settings, and binding every parameter of every policy
into the results file's configuration."""

import attrs
import pytest

from pomdpkit.experiment.results import differing_keys
from pomdpkit.problems.intersection import TJunction, TTCPolicy, YieldingParameters
from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS, SettingsError, experiment_config
from pomdpkit.problems.intersection.experiments.rows import ROWS, TTCRow, configured_row, make_policy
from pomdpkit.problems.intersection.policies.baselines import IDMParameters, StopLineYield
from pomdpkit.problems.intersection.policies.parameters import INLINE, parameters, settings_of, with_settings
from pomdpkit.problems.intersection.policies.safety import SafetyCheck

TABLES = EXPERIMENTS["tables"]
CELLS = {p: next(c for c in TABLES.cells if c["policy"] == p) for p in ("pomcp", "pomcp-improved", "pomcpow", "ttc")}


def test_planner_settings_apply_to_both_rows_unless_scoped():
    overrides = {"planner": {"tree_queries": 500, "depth": 20},
                 "pomcp-improved": {"depth": 30, "rollout": {"lookahead": 40.0}}}
    effective = experiment_config(TABLES, 0, overrides)["effective"]
    paper, improved = effective["pomcp"], effective["pomcp-improved"]
    assert (paper["tree_queries"], paper["depth"]) == (500, 20)
    assert (improved["tree_queries"], improved["depth"]) == (500, 30)
    assert improved["rollout"]["lookahead"] == 40.0 and improved["stop_line_threshold"] == 4.5
    assert paper["rollout"]["kind"] == "TTCRolloutEstimator" and "lookahead" not in paper["rollout"]
    assert (effective["pomcpow"]["tree_queries"], effective["pomcpow"]["depth"]) == (500, 20)
    assert effective["pomcpow"]["solver"] == "POMCPOWSolver"
    built = make_policy(CELLS["pomcp-improved"], TJunction(turn="right"), overrides, seed=3)
    assert isinstance(built, StopLineYield) and built.solver.depth == 30
    assert built.solver.rollout.parameters == YieldingParameters(lookahead=40.0)


def test_the_paper_row_runs_the_paper_planner_and_the_improved_row_the_improved_one():
    problem = TJunction(turn="left")
    paper = make_policy(CELLS["pomcp"], problem, {}, seed=0)
    improved = make_policy(CELLS["pomcp-improved"], problem, {}, seed=0)
    pomcpow = make_policy(CELLS["pomcpow"], problem, {}, seed=0)
    assert paper.solver.depth == 15 and type(paper.solver.rollout).__name__ == "TTCRolloutEstimator"
    assert improved.solver.depth == 40 and type(improved.solver.rollout).__name__ == "YieldingRolloutEstimator"
    assert not isinstance(paper, StopLineYield) and improved.threshold == 4.5
    assert isinstance(improved.planner, SafetyCheck) and not isinstance(pomcpow.planner, SafetyCheck)
    assert type(pomcpow.solver).__name__ == "POMCPOWSolver" and pomcpow.solver.tree_queries == 2000
    assert (pomcpow.solver.depth, pomcpow.threshold) == (40, 4.5)
    assert ROWS["pomcp"].record(problem)["backend"] == paper.backend in ("python", "numba")  # "auto" resolved
    without = {"pomcp-improved": {"stop_line_threshold": None}}
    assert not isinstance(make_policy(CELLS["pomcp-improved"], problem, without, 0), StopLineYield)
    assert configured_row(CELLS["pomcp-improved"], without).parameters()["stop_line_threshold"] is None


def test_a_policy_is_built_once_and_configuring_builds_none(monkeypatch):
    """Settings become a policy in one pass: make_policy solves once, the configuration (every row's parameters,
    the backend "auto" resolves to) solves nothing."""
    solves = []
    for name in ("pomcp", "pomcpow"):
        solver_class = type(ROWS[name].solver)
        original = solver_class.solve
        monkeypatch.setattr(solver_class, "solve", lambda self, problem, original=original: solves.append(
            type(self).__name__) or original(self, problem))
    experiment_config(TABLES, 0, {"planner": {"tree_queries": 10}})
    assert solves == []
    make_policy(CELLS["pomcp-improved"], TJunction(turn="left"), {"planner": {"tree_queries": 10}}, seed=1)
    make_policy(CELLS["pomcpow"], TJunction(turn="left"), {}, seed=1)
    assert solves == ["DPWSolver", "POMCPOWSolver"]


def test_the_estimators_are_attrs_values_that_evolve_copies():
    problem = TJunction(turn="left")
    bound = ROWS["pomcp-improved"].solver.rollout.bind(problem)
    other = attrs.evolve(bound, parameters=YieldingParameters(lookahead=40.0), rollout_steps=20)
    assert other.problem is problem and other.rollout_steps == 20 and bound.rollout_steps == 15
    assert other.compiled_leaf.data[1][0] == bound.compiled_leaf.data[1][0]  # the same threshold packed ...
    assert not (other.compiled_leaf.data[1] == bound.compiled_leaf.data[1]).all()  # ... and another lookahead
    assert other.compiled_leaf.data[2][0] == 20.0
    with pytest.raises(ValueError, match="has no problem: call .bind"):
        ROWS["pomcp"].solver.rollout(None, 3, None)


def _changed(value, name):
    """A valid value different from ``value`` for the parameter ``name``."""
    special = {"root_states": "particles", "backend": "python", "max_time": 10.0, "criterion": "normalized-ucb"}
    if name in special:
        return special[name]
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value / 2 if value else 1.0
    raise AssertionError(f"add a changed value for the parameter {name} = {value!r} to this test")


def _solver_fields(policy: str) -> list:
    solver = make_policy(CELLS[policy], TJunction(turn="right"), {}, seed=0).solver
    skip = {"rollout", "seed", "rng", "default_action", "next_action"}  # the rollout has its own cases below
    return [(policy, f.name, _changed(getattr(solver, f.name), f.name))
            for f in attrs.fields(type(solver)) if f.init and f.name not in skip]


YIELDING_CASES = [("pomcp-improved", f"rollout.{f.name}", _changed(f.default, f.name))
                  for f in attrs.fields(YieldingParameters)]
TTC_ROLLOUT_CASES = [("pomcp", "rollout.threshold", 3.0)] + [
    ("pomcp", f"rollout.{f.name}", _changed(f.default, f.name)) for f in attrs.fields(IDMParameters)]
TTC_CASES = [("ttc", "consecutive_checks", 3)] + [("ttc", f"idm.{f.name}", _changed(f.default, f.name))
                                                  for f in attrs.fields(IDMParameters)]
CASES = (YIELDING_CASES + TTC_ROLLOUT_CASES + TTC_CASES
         + [("pomcp-improved", "rollout.rollout_steps", 20), ("pomcp-improved", "stop_line_threshold", 3.0),
            ("pomcp", "stop_line_threshold", 3.0), ("pomcpow", "rollout.lookahead", 40.0),
            ("pomcpow", "stop_line_threshold", None), ("pomcp-improved", "safety_check", False),
            ("pomcpow", "safety_check", True)]
         + _solver_fields("pomcp-improved") + _solver_fields("pomcp") + _solver_fields("pomcpow"))


def _nested(key: str, value) -> dict:
    """``"rollout.lookahead", 40`` -> ``{"rollout": {"lookahead": 40}}``."""
    head, _, rest = key.partition(".")
    return {head: _nested(rest, value) if rest else value}


@pytest.mark.parametrize(("row", "key", "value"), CASES, ids=[f"{r}.{k}" for r, k, _ in CASES])
def test_every_planner_parameter_is_bound_to_the_configuration(row, key, value):
    """Configurations that differ only in one parameter of one row differ in that row's effective settings (so a
    results file of the other is refused, naming the key), and only there."""
    default = experiment_config(TABLES, 0, {})
    changed = experiment_config(TABLES, 0, {row: _nested(key, value)})
    group_key = key.split(".")[0]  # the default configuration's group is empty, so a new group differs as a whole
    assert set(differing_keys(default, changed)) == {f"{row}.{group_key}", f"effective.{row}.{key}"}


def test_the_shared_rollout_settings_merge_with_a_rows_own():
    overrides = {"planner": {"rollout": {"threshold": 3.0}}, "pomcp-improved": {"rollout": {"lookahead": 40.0}}}
    effective = experiment_config(TABLES, 0, overrides)["effective"]
    assert effective["pomcp"]["rollout"]["threshold"] == 3.0
    assert (effective["pomcp-improved"]["rollout"]["threshold"], effective["pomcp-improved"]["rollout"]["lookahead"]
            ) == (3.0, 40.0)


def test_ttc_parameters_are_bound():
    default = TTCRow().parameters()
    assert default == {"threshold": 4.5, "consecutive_checks": 2,
                       "idm": {"kind": "IDMParameters", "max_acceleration": 2.0, "desired_speed": 13.88, "delta": 4.0}}
    row = configured_row({**CELLS["ttc"], "threshold": 3.0}, {"ttc": {"consecutive_checks": 3, "idm": {"delta": 2.0}}})
    policy = row.build(TJunction(turn="right"))
    assert isinstance(policy, TTCPolicy) and (policy.threshold, policy.consecutive_checks) == (3.0, 3)
    assert policy.idm == IDMParameters(delta=2.0)
    assert experiment_config(TABLES, 0, {})["effective"]["ttc"] == {k: v for k, v in default.items()
                                                                     if k != "threshold"}  # per cell


def test_a_selection_is_configured_as_its_whole_experiment():
    from pomdpkit.problems.intersection.experiments.definitions import select_cells

    only_ttc = select_cells(TABLES, {"policy": "ttc", "turn": "left"})
    assert experiment_config(only_ttc, 0, {}) == experiment_config(TABLES, 0, {})


@pytest.mark.parametrize(("name", "overrides", "message"), [
    ("tables", {"planner": {"preset": "improved"}}, "planner.preset: not a setting of PlannerRow.* Its settings: "
                                                    "alpha_action, "),
    ("tables", {"planner": {"rollout": {"lookahead": 40.0}}}, "planner.rollout.lookahead: not a setting of "
                                                              "TTCRolloutEstimator. Its settings: delta, "
                                                              "desired_speed, max_acceleration, threshold, in the "
                                                              "pomcp row"),
    ("tables", {"pomcp-improved": {"rollout": {"lookahaed": 40.0}}}, "Did you mean 'lookahead'\\? Its settings: "
                                                                      "clearance, comfort_deceleration"),
    ("tables", {"pomcp-improved": {"rollout": {"lookahead": -1.0}}}, "pomcp-improved.rollout.lookahead: lookahead "
                                                                     "must be > 0, got -1.0"),
    ("tables", {"pomcp": {"seed": 3}}, "pomcp.seed: not a setting"),
    ("tables", {"pomcpow": {"depth": 0}}, "pomcpow.depth: depth must be an integer >= 1, got 0"),
    ("tables", {"ttc": {"threshold": 3.0}}, "--set ttc.threshold: each cell of tables sets its own threshold"),
    ("tables", {"ttc": {"idm": 3.0}}, "ttc.idm: idm must be IDMParameters, got 3.0"),
    ("tables", {"random": {"x": 1}}, "random.x: not a setting of RandomRow. Its settings: none"),
    ("threshold", {"pomcp": {"depth": 3}}, "the pomcp.\\* settings would change nothing: threshold runs the "
                                           "policies ttc"),
    ("threshold", {"planner": {"depth": 3}}, "planner.\\* settings would change nothing"),
    ("tradeoff", {"pomcp-improved": {"depth": 3}}, "pomcp-improved.\\* settings would change nothing"),
    ("tables", {"tcc": {"threshold": 3.0}}, "unknown settings groups \\['tcc'\\]"),
])
def test_bad_settings_are_refused_with_the_fix(name, overrides, message):
    with pytest.raises(SettingsError, match=message):
        experiment_config(EXPERIMENTS[name], 0, overrides)


def test_a_rollout_set_as_a_whole_replaces_the_estimator_and_is_no_group_then():
    row = configured_row(CELLS["pomcp-improved"], {"planner": {"rollout": "random"}})
    assert row.solver.rollout == "random" and row.parameters()["rollout"] == "random"
    assert make_policy(CELLS["pomcp-improved"], TJunction(turn="left"), {"planner": {"rollout": "random"}},
                       seed=0).solver.rollout == "random"
    with pytest.raises(ValueError, match="pomcp-improved.rollout is the value 'random', not a group of settings"):
        configured_row(CELLS["pomcp-improved"], {"planner": {"rollout": "random"},
                                                 "pomcp-improved": {"rollout": {"lookahead": 1.0}}})


def test_inline_settings_that_would_share_a_name_are_refused():
    @attrs.frozen
    class Inner:
        depth: int = 1

    @attrs.frozen
    class Outer:
        inner: Inner = attrs.field(default=Inner(), metadata=INLINE)
        depth: int = 2

    @attrs.frozen
    class Apart:
        inner: Inner = Inner()
        depth: int = 2

    with pytest.raises(TypeError, match=r"Outer: the settings \['depth'\] name two fields"):
        settings_of(Outer())
    assert settings_of(Apart()) == {"inner": ("inner",), "depth": ("depth",)}
    assert with_settings(Apart(), {"inner": {"depth": 5}}, "apart") == Apart(Inner(5))
    assert parameters(Apart(Inner(5))) == {"inner": {"kind": "Inner", "depth": 5}, "depth": 2}
