"""Experiments: statistics, reports and figures from small results files, the CLI, resume and refusal."""

import json
import re

import attrs
import numpy as np
import pytest

from pomdpkit.cli import UsageError
from pomdpkit.experiment.executors import SerialExecutor
from pomdpkit.experiment.results import ResultsFileError, read_records
from pomdpkit.experiment.runner import plan_tasks
from pomdpkit.problems.intersection.experiments import paper
from pomdpkit.problems.intersection.experiments.cli import (
    experiment_command,
    experiment_parser,
    parse_only,
    parse_settings,
)
from pomdpkit.problems.intersection.experiments.definitions import (
    EXPERIMENTS,
    experiment_config,
    record_check,
    run_experiment,
    select_cells,
    write_report,
)
from pomdpkit.problems.intersection.experiments.episodes import action_costs, cell_problem
from pomdpkit.problems.intersection.experiments.tables import (
    comparison_table,
    mean_estimate,
    paired_difference,
    paper_value,
    rate_estimate,
    summarize,
)
from pomdpkit.problems.intersection.reward import Reward


def drawn_episode(settings, task):
    """Metrics drawn from the episode's seed (cheap and deterministic): exercises running and reporting."""
    rng = np.random.default_rng(task.seed)
    collision = bool(rng.random() < 0.2)
    return {"collision": collision, "success": not collision, "timeout": False,
            "time_to_cross": float(rng.uniform(8, 12)), "braking_time": float(rng.uniform(0, 1)),
            "waiting_time": float(rng.uniform(0, 0.1)), "steps": int(rng.integers(30, 50)),
            "discounted_return": float(rng.normal())}


POLICY_OFFSETS = {"pomcp": 0.5, "pomcp-improved": -1.0, "pomcpow": -1.2, "courteous": -2.0, "ttc": 0.0, "random": 30.0}


def drawn_policy_episode(settings, task):
    """As drawn_episode, plus a policy's own offset and noise on the time to cross (paired differences vary)."""
    metrics = drawn_episode(settings, task)
    policy = task.params["policy"]
    noise = np.random.default_rng([task.seed, list(POLICY_OFFSETS).index(policy)]).normal(0.0, 0.3)
    return {**metrics, "time_to_cross": metrics["time_to_cross"] + POLICY_OFFSETS[policy] + noise}


def test_mean_and_wilson_intervals_match_textbook_values():
    e = mean_estimate([1.0, 2.0, 3.0, 4.0])
    assert e.value == 2.5 and e.n == 4
    assert e.half_width == pytest.approx(1.959963984540054 * np.std([1, 2, 3, 4], ddof=1) / 2)
    half = rate_estimate([True] * 50 + [False] * 50)
    assert (half.value, half.low, half.high) == pytest.approx((50.0, 40.383, 59.617), abs=1e-3)
    zero = rate_estimate([False] * 1000)  # Wilson: upper bound z^2 / (n + z^2) at 0 successes
    assert zero.value == 0.0 and zero.low == 0.0 and zero.high == pytest.approx(100 * 3.8415 / 1003.8415, abs=1e-3)
    assert rate_estimate([True] * 10).high == 100.0
    assert zero.format("rate", 1) == "0.0 [0.0, 0.4]" and e.format("mean", 2) == "2.50 ± 1.27"


def test_action_costs_keep_table_one_at_cost_five():
    assert action_costs(5.0) == pytest.approx(Reward().action_costs)
    assert action_costs(50.0) == pytest.approx({2.0: -49.98, 0.0: -49.99, -2.0: -50.0, -4.0: -50.02})
    with pytest.raises(ValueError, match="must exceed 0.03"):
        action_costs(0.0)


def test_the_experiments_cover_the_papers_grids():
    tables = EXPERIMENTS["tables"]
    assert [(c["turn"], c["policy"]) for c in tables.cells] == [
        (turn, policy) for turn in ("right", "left")
        for policy in ("pomcp", "pomcp-improved", "pomcpow", "courteous", "ttc", "random")]
    assert [c["policy"] for c in EXPERIMENTS["density"].cells[:5]] == ["pomcp", "pomcp-improved", "pomcpow",
                                                                        "courteous", "ttc"]
    assert len(EXPERIMENTS["density"].cells) == 90
    assert [c["turn"] for c in EXPERIMENTS["density"].cells[::45]] == ["right", "left"]
    thresholds = [c["threshold"] for c in EXPERIMENTS["threshold"].cells]
    assert thresholds[0] == 0.1 and thresholds[-1] == 5.0 and len(thresholds) == 50
    assert {c["density"] for c in EXPERIMENTS["density"].cells} == {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9}
    assert all(c["threshold"] == 4.5 for c in EXPERIMENTS["tables"].cells if c["policy"] == "ttc")
    assert len(select_cells(EXPERIMENTS["tables"], {"policy": "ttc"}).cells) == 2
    improved = select_cells(EXPERIMENTS["tables"], {"policy": "pomcp-improved"})
    assert [c["turn"] for c in improved.cells] == ["right", "left"] and improved.all_cells == tables.cells
    with pytest.raises(ValueError, match="no cell parameter"):
        select_cells(EXPERIMENTS["tables"], {"colour": "red"})
    with pytest.raises(ValueError, match="unknown settings groups"):
        experiment_config(EXPERIMENTS["tables"], 0, {"solver": {}})


def run_small(tmp_path, name, episodes=4, **kwargs):
    notes = []
    records = run_experiment(EXPERIMENTS[name], episodes, tmp_path, SerialExecutor(), seed=1,
                             episode=drawn_episode, notify=notes.append, progress=False, **kwargs)
    return records, notes


def test_every_policy_meets_the_same_traffic_in_an_episode(tmp_path):
    records, _ = run_small(tmp_path, "tables", episodes=3)
    seeds = {}
    for r in records:
        seeds.setdefault((r["turn"], r["episode"]), set()).add(r["seed"])
    assert all(len(s) == 1 for s in seeds.values()) and len(seeds) == 6
    assert {r["policy"] for r in records} == {"pomcp", "pomcp-improved", "pomcpow", "courteous", "ttc", "random"}


def test_tables_report_prints_ours_with_intervals_beside_the_papers(tmp_path):
    records, _ = run_small(tmp_path, "tables")
    paths = write_report(EXPERIMENTS["tables"], records, tmp_path)
    assert [p.name for p in paths] == ["tables.md", "tables.png"]
    text = (tmp_path / "tables.md").read_text()
    right_ttc = [r for r in records if r["turn"] == "right" and r["policy"] == "ttc"]
    times = [r["time_to_cross"] for r in sorted(right_ttc, key=lambda r: r["episode"])]
    ours = mean_estimate(times)
    row = next(line for line in text.splitlines() if line.startswith("| TTC") and "10.727" in line)
    assert f"{ours.value:.2f} ± {ours.half_width:.2f} | 10.727 |" in row
    assert "## Table II: right turn" in text and "## Table III: left turn" in text
    assert "| POMCP-DPW | 4 |" in text and "| 34.1028 |" in text  # random, left turn, time to cross
    assert (tmp_path / "tables.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", ["threshold", "tradeoff", "density"])
def test_sweep_reports_and_figures_are_written(tmp_path, name):
    experiment = EXPERIMENTS[name]
    cells = experiment.cells[::10] if name != "density" else experiment.cells[:10]  # densities 0.1, 0.2
    small = attrs.evolve(experiment, cells=cells)
    records = run_experiment(small, 3, tmp_path, SerialExecutor(), episode=drawn_episode, progress=False)
    paths = write_report(small, records, tmp_path)
    text = paths[0].read_text()
    assert paths[1].read_bytes()[:4] == b"\x89PNG"
    if name == "threshold":
        row = next(line for line in text.splitlines() if line.startswith("| 4.1 |"))
        assert "| 0.3 |" in row  # the paper's collision rate at 4.1 s
    if name == "density":
        assert any(line.startswith("| TTC | 0.2 |") and "| 11.4025 |" in line for line in text.splitlines())
    if name == "tradeoff":
        assert "by action cost" in text and "| 1.0 | 3 |" in text


def test_paired_difference_matches_episode_by_episode():
    ours = [{"episode": i, "seed": 10 + i, "t": t} for i, t in enumerate([9.0, 10.0, 12.0])]
    baseline = [{"episode": i, "seed": 10 + i, "t": t} for i, t in enumerate([10.0, 10.5, 11.0, 99.0])]
    d = paired_difference(ours, baseline, "t")
    assert d.n == 3 and d.value == pytest.approx(-0.5 / 3)  # differences -1, -0.5, +1; episode 3 has no pair
    assert d.half_width == pytest.approx(1.959963984540054 * np.std([-1.0, -0.5, 1.0], ddof=1) / np.sqrt(3))
    with pytest.raises(ValueError, match="not the same traffic"):
        paired_difference(ours, [{**baseline[0], "seed": 99}], "t")


def test_tables_report_compares_the_improved_planner_on_the_same_traffic(tmp_path):
    records = run_experiment(EXPERIMENTS["tables"], 5, tmp_path, SerialExecutor(), seed=2,
                             episode=drawn_policy_episode, progress=False)
    text = write_report(EXPERIMENTS["tables"], records, tmp_path)[0].read_text()
    lines = text.splitlines()
    for table, turn in (("II", "right"), ("III", "left")):
        assert f"## Table {table}, POMCP-DPW improved on the same traffic ({turn} turn)" in text
        assert f"## Table {table}, POMCPOW on the same traffic ({turn} turn)" in text
        assert f"## Table {table}, POMCP-DPW courteous on the same traffic ({turn} turn)" in text
    improved_row = next(line for line in lines if line.startswith("| POMCP-DPW improved | 5 |"))
    assert improved_row.endswith(" |  |") and improved_row.count("|  |") == 5  # no published numbers
    assert next(line for line in lines if line.startswith("| POMCP-DPW | 5 |")).endswith("| 100 |")
    left = {p: sorted((r for r in records if r["turn"] == "left" and r["policy"] == p), key=lambda r: r["episode"])
            for p in POLICY_OFFSETS}
    sections = text.split("(left turn)")  # after the improved planner's header, then POMCPOW's, the courteous one's
    cases = (("pomcp-improved", sections[1], (("ttc", "TTC", -1.0), ("pomcp", "POMCP-DPW", -1.5))),
             ("pomcpow", sections[2], (("pomcp-improved", "POMCP-DPW improved", -0.2), ("pomcp", "POMCP-DPW", -1.7))),
             ("courteous", sections[3], (("ttc", "TTC", -2.0), ("pomcp-improved", "POMCP-DPW improved", -1.0),
                                         ("pomcp", "POMCP-DPW", -2.5))))
    for policy, section, against in cases:
        for baseline, name, offset in against:
            differences = [a["time_to_cross"] - b["time_to_cross"] for a, b in zip(left[policy], left[baseline],
                                                                                   strict=True)]
            expected = mean_estimate(differences)
            assert abs(expected.value - offset) < 0.6  # the drawn offsets, noise sd 0.42 over 5 pairs
            assert f"| {name} (ours) | 5 | {expected.value:.2f} ± {expected.half_width:.2f} |" in section
    section = sections[1]
    ours = mean_estimate([r["time_to_cross"] for r in left["pomcp-improved"]])
    assert (f"| POMCP-DPW (paper: 10.3735 s) | unpaired | {ours.value - 10.3735:.2f} ± {ours.half_width:.2f} |"
            in section)


def test_density_report_compares_the_improved_planner_at_each_density(tmp_path):
    small = attrs.evolve(EXPERIMENTS["density"], cells=EXPERIMENTS["density"].cells[:10])  # densities 0.1, 0.2
    records = run_experiment(small, 3, tmp_path, SerialExecutor(), episode=drawn_policy_episode, progress=False)
    text = write_report(small, records, tmp_path)[0].read_text()
    lines = text.splitlines()
    assert sum(line.startswith("| POMCP-DPW improved | 0.") for line in lines) == 2
    section = text.split("by density")[1]
    assert [line.split(" | ")[:3] for line in section.splitlines() if line.startswith("| 0.")] == [
        [f"| {d}", against, pairs] for d, published in ((0.1, 9.0985), (0.2, 10.6465)) for against, pairs in (
            ("TTC (ours)", "3"), ("POMCP-DPW (ours)", "3"), (f"POMCP-DPW (paper: {published} s)", "unpaired"))]


def test_density_on_both_turns_keeps_the_right_turns_results_file_and_reports_the_left(tmp_path):
    density = EXPERIMENTS["density"]
    right = [c for c in density.cells if c["turn"] == "right"]
    before = attrs.evolve(density, cells=right, all_cells=right)  # the experiment before it had the left turn
    assert experiment_config(before, 0, {}) == experiment_config(density, 0, {})
    assert plan_tasks(right, 3, 0, density.seed_by) == plan_tasks(density.cells, 3, 0, density.seed_by)[:3 * len(right)]
    small = attrs.evolve(before, cells=right[:3])
    run_experiment(small, 2, tmp_path, SerialExecutor(), episode=drawn_policy_episode, progress=False)
    left = select_cells(density, {"turn": "left", "density": 0.1})
    records = run_experiment(left, 2, tmp_path, SerialExecutor(), episode=drawn_policy_episode, progress=False)
    assert len(records) == 16  # the right turn's 6 resumed, the left turn's 10 (five policies) added
    paths = write_report(density, records, tmp_path)
    text = paths[0].read_text()
    assert "## Fig. 7: by traffic density (vehicles/s), right turn" in text
    assert "## Fig. 7 on the left turn (the paper has none)" in text
    assert "POMCP-DPW improved on the same traffic, by density (left turn)" in text
    left_section = text.split("(the paper has none)")[1]
    assert "paper:" not in left_section  # no published numbers for the left turn
    assert [p.name for p in paths[1:]] == ["density.png", "density-left.png"]


def test_comparison_table_leaves_blank_where_the_paper_has_no_value():
    summary = summarize([{"x": 0.0, "episode": 0, "waiting_time": 1.0}], ("x",), ("waiting_time",))
    table = comparison_table(summary, ("x",), ("waiting_time",),
                             {(0.0,): {"waiting_time": paper_value(paper.THRESHOLD_SWEEP["waiting_time"], 0.0)}})
    assert table.splitlines()[2] == "| 0.0 | 1 | 1.0000 ± 0.0000 |  |"


def test_resume_and_refusal_through_the_experiment_runner(tmp_path):
    first, _ = run_small(tmp_path, "tables", episodes=2)
    again, notes = run_small(tmp_path, "tables", episodes=3)
    assert len(again) == 36 and again[:24] == first and "resuming from 24" in notes[0]
    with pytest.raises(ResultsFileError, match="planner.tree_queries: file has '<missing>', this run has 500"):
        run_small(tmp_path, "tables", overrides={"planner": {"tree_queries": 500}})


def rewrite_line(path, number, change):
    lines = path.read_text().splitlines()
    lines[number - 1] = json.dumps(change(json.loads(lines[number - 1])))
    path.write_text("\n".join(lines) + "\n")
    return path.read_bytes()


@pytest.mark.parametrize(("change", "message"), [
    (lambda r: {**r, "episode": 7}, "line 5: episode 7 of policy=ttc,turn=right,density=0.2,threshold=4.5 has seed "),
    (lambda r: {**r, "seed": r["seed"] + 1}, "but tables gives it seed"),
    (lambda r: {**r, "cell": "policy=ttc,turn=up,density=0.2,threshold=4.5"},
     "line 5: cell 'policy=ttc,turn=up,density=0.2,threshold=4.5' is not one of the 12 cells of tables"),
    (lambda r: {**r, "threshold": 3.0}, "line 5: its threshold=3.0 contradict its cell"),
])
def test_a_record_outside_the_experiment_is_refused_with_its_line(tmp_path, change, message):
    run_small(tmp_path, "tables", episodes=1)
    path = tmp_path / "tables.jsonl"
    assert json.loads(path.read_text().splitlines()[4])["policy"] == "ttc"
    tampered = rewrite_line(path, 5, change)
    with pytest.raises(ResultsFileError, match=re.escape(message)):
        run_small(tmp_path, "tables", episodes=1)
    with pytest.raises(ResultsFileError, match=re.escape(message)):
        read_records(path, check_record=record_check(EXPERIMENTS["tables"]))
    assert path.read_bytes() == tampered


def test_an_edited_episode_index_is_refused_even_where_the_experiment_has_that_episode(tmp_path):
    run_small(tmp_path, "tables", episodes=2)
    path = tmp_path / "tables.jsonl"
    rewrite_line(path, 1, lambda r: {**r, "episode": 1 - r["episode"]})  # now a second episode 0 or 1 of its cell
    with pytest.raises(ResultsFileError, match="line 1: episode . of policy=pomcp,turn=right,density=0.2 has seed"):
        run_small(tmp_path, "tables", episodes=2)


def test_a_yielding_parameter_change_refuses_the_old_file(tmp_path):
    run_small(tmp_path, "tables", episodes=1)
    with pytest.raises(ResultsFileError, match="effective.pomcp-improved.rollout.lookahead: file has 30.0, this run "
                                               "has 40.0; pomcp-improved.rollout: file has '<missing>', this "
                                               "run has {'lookahead': 40.0}"):
        run_small(tmp_path, "tables", episodes=1, overrides={"pomcp-improved": {"rollout": {"lookahead": 40.0}}})


def test_a_selection_adds_its_cells_to_the_whole_experiments_file(tmp_path):
    only = select_cells(EXPERIMENTS["tables"], {"policy": "pomcp-improved"})
    first = run_experiment(only, 2, tmp_path, SerialExecutor(), episode=drawn_episode, progress=False)
    notes = []
    whole = run_experiment(EXPERIMENTS["tables"], 2, tmp_path, SerialExecutor(), episode=drawn_episode,
                           progress=False, notify=notes.append)
    assert {r["policy"] for r in first} == {"pomcp-improved"} and len(whole) == 24 and whole[:4] == first
    assert "resuming from 4" in notes[0]


def test_cli_refuses_a_mismatched_configuration_with_exit_code_2(tmp_path, capsys):
    run_small(tmp_path, "tables", episodes=1)
    code = experiment_command(["tables", "--out", str(tmp_path), "--workers", "0", "--seed", "7",
                               "--episodes", "1", "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err
    assert "seed: file has 1, this run has 7" in err and "another --out directory" in err
    assert len(read_records(tmp_path / "tables.jsonl")) == 12


def test_cli_report_only_rewrites_the_report_from_the_file(tmp_path, capsys):
    run_small(tmp_path, "tables", episodes=2)
    assert experiment_command(["tables", "--out", str(tmp_path), "--report-only"]) == 0
    out = capsys.readouterr().out
    assert "wrote" in out and "## Table II" in out and (tmp_path / "tables.png").exists()


def test_settings_and_filters_parse_python_literals():
    assert parse_settings(["planner.tree_queries=500", "env.turn=left", "pomcp-improved.rollout.lookahead=40"]) == {
        "planner": {"tree_queries": 500}, "pomcp": {}, "pomcp-improved": {"rollout": {"lookahead": 40}}, "pomcpow": {},
        "pomcp-occluded": {}, "courteous": {}, "ttc": {}, "random": {}, "problem": {}, "env": {"turn": "left"}}
    assert parse_only(["threshold=4.5", "policy=ttc"]) == {"threshold": 4.5, "policy": "ttc"}
    either = parse_only(["policy=ttc", "turn=right", "policy=pomcp"])
    assert either == {"policy": ["ttc", "pomcp"], "turn": "right"}
    cells = select_cells(EXPERIMENTS["density"], either).cells
    assert {c["policy"] for c in cells} == {"ttc", "pomcp"} and {c["turn"] for c in cells} == {"right"}
    assert len(cells) == 2 * 9  # two policies at nine densities
    with pytest.raises(UsageError, match="GROUP one of planner, pomcp, pomcp-improved, pomcpow, pomcp-occluded, "
                                         "courteous, ttc"):
        parse_settings(["tree_queries=5"])
    assert json.loads(json.dumps(experiment_config(EXPERIMENTS["density"], 3, {"env": {"timeout": 30}})))[
        "env"] == {"timeout": 30}


@pytest.mark.parametrize(("setting", "message"), [
    ("planner.tree_querys=10", "Did you mean 'tree_queries'?"),
    ("planner.preset=improved", "planner.preset: not a setting of PlannerRow."),
    ("pomcpow.rollout.lookahead=-1", "pomcpow.rollout.lookahead: lookahead must be > 0, got -1"),
    ("ttc.threshold=3", "--set ttc.threshold: each cell of tables sets its own threshold"),
])
def test_cli_rejects_bad_settings_before_running_anything(tmp_path, capsys, setting, message):
    code = experiment_command(["tables", "--out", str(tmp_path), "--workers", "0", "--episodes", "1",
                               "--set", setting])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "tables.jsonl").exists()


def test_one_episode_command_refuses_settings_of_another_policy(capsys):
    from pomdpkit.problems.intersection.experiments.cli import episode_command

    assert episode_command(["--policy", "pomcp", "--set", "pomcp-improved.depth=3"]) == 2
    assert "the pomcp-improved.* settings would change nothing for the pomcp policy" in capsys.readouterr().err
    assert episode_command(["--policy", "ttc", "--set", "planner.depth=3"]) == 2
    assert "the planner.* settings would change nothing for the ttc policy" in capsys.readouterr().err


def test_cli_help_names_the_policies_and_the_scoped_settings():
    text = " ".join(experiment_parser().format_help().split())
    assert ("GROUP planner (every planner row: pomcp, pomcp-improved, pomcpow, pomcp-occluded, courteous), a policy's "
            "name (that row only, over planner.*)") in text
    assert "pomcp-occluded pomcp-improved without the planning model's collision margin behind buildings" in text
    assert "occluded_collision_margin (m, the collision margin it plans with where the cell has buildings" in text
    assert "courteous for dense traffic (courteous_planner)" in text
    assert "pomcp-improved the planner beyond the paper (improved_planner" in text
    assert "pomcpow POMCPOW with the improved planner's configuration (pomcpow_planner: 2000 queries" in text
    assert "--only policy=pomcp-improved --only turn=left" in text


def drawn_errors(settings, task):
    """Prediction-error sums drawn from the seed, in the fidelity experiment's record format."""
    rng = np.random.default_rng(task.seed)
    count = rng.integers(50, 100, size=3)
    return {"horizons": [1, 2, 3], "error_sum": (count * [0.1, 0.2, 0.4] * rng.uniform(0.5, 1.5)).tolist(),
            "count": count.tolist(), "dt": 0.25, "tracked_cars": 5}


def test_fidelity_report_pools_error_sums_over_episodes(tmp_path):
    records = run_experiment(EXPERIMENTS["fidelity"], 3, tmp_path, SerialExecutor(), episode=drawn_errors,
                             progress=False)
    paths = write_report(EXPERIMENTS["fidelity"], records, tmp_path)
    waiting = [r for r in records if r["ego"] == "wait"]
    pooled = sum(r["error_sum"][2] for r in waiting) / sum(r["count"][2] for r in waiting)
    row = next(line for line in paths[0].read_text().splitlines() if line.startswith("| 3 | 0.75 |"))
    assert f"| {pooled:.3f} | {sum(r['count'][2] for r in waiting)} |" in row
    assert paths[1].read_bytes()[:4] == b"\x89PNG"


def test_a_worker_builds_each_cells_planning_model_once():
    """Episodes of a cell share one (immutable) TJunction and its IMM; a cell with another action cost or turn, or
    other overrides, gets its own."""
    cell = {"policy": "pomcp", "turn": "right", "density": 0.2, "action_cost": 1.0}
    problem = cell_problem(cell, {})
    assert cell_problem(dict(cell), {}) is problem and problem.imm() is problem.imm()
    other_cost = cell_problem({**cell, "action_cost": 2.0}, {})
    assert other_cost is not problem and other_cost.reward_model.action_costs != problem.reward_model.action_costs
    assert cell_problem({**cell, "turn": "left"}, {}).turn == "left"
    assert cell_problem(cell, {"sigma_cv": 0.5}) is not problem
