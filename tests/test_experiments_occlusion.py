"""The occlusion experiment without SUMO (episodes drawn from their seeds): same traffic in occluded and open cells,
its report, the settings its cells own, and the row planning without the collision margin behind buildings."""

import attrs
import pytest
from test_experiments import drawn_episode

from pomdpkit.experiment.executors import SerialExecutor
from pomdpkit.experiment.results import ResultsFileError, plain_config
from pomdpkit.problems.intersection import TJunction
from pomdpkit.problems.intersection.experiments.cli import episode_command, experiment_command
from pomdpkit.problems.intersection.experiments.definitions import (
    EXPERIMENTS,
    SettingsError,
    experiment_config,
    run_experiment,
    select_cells,
    write_report,
)
from pomdpkit.problems.intersection.experiments.rows import ROWS


def test_occluded_and_open_cells_meet_the_same_traffic_and_the_report_has_a_row_for_each(tmp_path):
    experiment = EXPERIMENTS["occlusion"]
    records = run_experiment(experiment, 3, tmp_path, SerialExecutor(), episode=drawn_episode, progress=False)
    assert len(records) == 3 * 14  # 2 turns x (3 policies x 2 layouts + pomcp-occluded behind the buildings)
    seeds = {}
    for r in records:
        seeds.setdefault((r["turn"], r["episode"]), set()).add(r["seed"])
    assert len(seeds) == 6 and all(len(s) == 1 for s in seeds.values())
    paths = write_report(experiment, records, tmp_path)
    assert [p.name for p in paths] == ["occlusion.md"]  # a table, no figure
    text = paths[0].read_text()
    for turn in ("right", "left"):
        assert f"## Occluded (corners) and open (none) junction, {turn} turn, density 0.2" in text
    for name in ("TTC", "POMCP-DPW improved", "POMCPOW"):
        assert sum(line.startswith(f"| {name} | none | 3 |") for line in text.splitlines()) == 2
        assert sum(line.startswith(f"| {name} | corners | 3 |") for line in text.splitlines()) == 2
    assert sum(line.startswith("| POMCP-DPW occluded | corners | 3 |") for line in text.splitlines()) == 2
    assert not any(line.startswith("| POMCP-DPW occluded | none |") for line in text.splitlines())
    assert "## POMCP-DPW occluded on the same traffic, by building layout (left turn)" in text
    assert "| corners | POMCP-DPW improved (ours) | 3 |" in text


def test_the_phantoms_settings_are_recorded_where_buildings_are_and_left_out_elsewhere():
    occlusion = experiment_config(EXPERIMENTS["occlusion"], 0, {})["effective"]
    assert occlusion["problem"]["phantom_speed"] == 13.88 and "occlusion" not in occlusion["problem"]
    tables = experiment_config(EXPERIMENTS["tables"], 0, {})["effective"]
    assert not {"occlusion", "phantom_speed", "phantom_position_std"} & set(tables["problem"])
    assert "occlusion" not in tables["env"]
    built = experiment_config(EXPERIMENTS["tables"], 0, {"env": {"occlusion": "tight"}})["effective"]
    assert built["env"]["occlusion"] == "tight"


def test_cells_own_their_occlusion_and_bad_layouts_are_refused(tmp_path, capsys):
    code = experiment_command(["occlusion", "--out", str(tmp_path), "--workers", "0", "--episodes", "1",
                               "--set", "env.occlusion=tight"])
    assert code == 2
    err = capsys.readouterr().err
    assert "--set env.occlusion: each cell of occlusion sets its own occlusion (occlusion corners, none)" in err
    assert episode_command(["--policy", "ttc", "--set", "env.occlusion=corners"]) == 2
    assert "--set env.occlusion: use the option --occlusion instead" in capsys.readouterr().err
    code = experiment_command(["tables", "--out", str(tmp_path), "--workers", "0", "--episodes", "1",
                               "--set", "env.occlusion=city"])
    assert code == 2
    assert "occlusion must be one of none, corners, tight" in capsys.readouterr().err
    assert not (tmp_path / "tables.jsonl").exists()


def test_pomcp_occluded_plans_without_the_margin_behind_buildings_and_is_pomcp_improved_in_the_open():
    open_junction, behind = TJunction(use_kernels=False), TJunction(occlusion="corners", use_kernels=False)
    occluded, improved = ROWS["pomcp-occluded"], ROWS["pomcp-improved"]
    assert occluded.planning_model(open_junction) is open_junction
    assert improved.planning_model(behind) is behind
    model = occluded.planning_model(behind)
    assert behind.collision_margin == 0.5 and model.collision_margin == 0.0
    assert plain_config(attrs.evolve(model, collision_margin=0.5)) == plain_config(behind)  # nothing else changes
    assert occluded.with_settings({"occluded_collision_margin": None}, "test") == improved
    built = occluded.build(behind, seed=1)  # StopLineYield around SafetyCheck, both on the planning model
    assert built.problem.collision_margin == 0.0 and built.planner.problem.collision_margin == 0.0
    courteous = ROWS["courteous"].with_settings({"occluded_collision_margin": 0.25}, "test").planning_model(behind)
    assert courteous.collision_margin == 0.25 and courteous.reaction is not None
    assert ROWS["courteous"].planning_model(behind).collision_margin == 0.5
    with pytest.raises(ValueError, match="occluded_collision_margin must be a collision margin in m >= 0 or None"):
        occluded.with_settings({"occluded_collision_margin": -0.1}, "pomcp-occluded")


def test_the_margin_behind_buildings_is_bound_by_the_results_file_and_old_configurations_are_unchanged(tmp_path):
    effective = experiment_config(EXPERIMENTS["occlusion"], 0, {})["effective"]
    assert effective["pomcp-occluded"]["occluded_collision_margin"] == 0.0
    assert "occluded_collision_margin" not in effective["pomcp-improved"]  # None: the model's margin, recorded there
    assert effective["problem"]["collision_margin"] == 0.5
    assert {k: v for k, v in effective["pomcp-occluded"].items() if k != "occluded_collision_margin"} == \
        effective["pomcp-improved"]
    scoped = experiment_config(EXPERIMENTS["occlusion"], 0, {"pomcp-improved": {"occluded_collision_margin": 0.0}})
    assert scoped["effective"]["pomcp-improved"]["occluded_collision_margin"] == 0.0
    for name in ("tables", "density"):  # their results files written before the row still resume
        config = experiment_config(EXPERIMENTS[name], 0, {})
        assert "pomcp-occluded" not in config and "pomcp-occluded" not in config["effective"]
    with pytest.raises(SettingsError, match="the pomcp-occluded.\\* settings would change nothing"):
        experiment_config(EXPERIMENTS["tables"], 0, {"pomcp-occluded": {"depth": 3}})
    selected = select_cells(EXPERIMENTS["occlusion"], {"policy": "pomcp-occluded"})
    run_experiment(selected, 1, tmp_path, SerialExecutor(), episode=drawn_episode, progress=False)
    other = {"pomcp-occluded": {"occluded_collision_margin": 0.25}}
    with pytest.raises(ResultsFileError, match="occluded_collision_margin"):
        run_experiment(selected, 1, tmp_path, SerialExecutor(), overrides=other, episode=drawn_episode,
                       progress=False)
