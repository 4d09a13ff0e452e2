"""The occlusion experiment without SUMO (episodes drawn from their seeds): same traffic in occluded and open cells,
its report, and the settings its cells own."""

from test_experiments import drawn_episode

from pomdpkit.experiment.executors import SerialExecutor
from pomdpkit.problems.intersection.experiments.cli import episode_command, experiment_command
from pomdpkit.problems.intersection.experiments.definitions import (
    EXPERIMENTS,
    experiment_config,
    run_experiment,
    write_report,
)


def test_occluded_and_open_cells_meet_the_same_traffic_and_the_report_has_a_row_for_each(tmp_path):
    experiment = EXPERIMENTS["occlusion"]
    records = run_experiment(experiment, 3, tmp_path, SerialExecutor(), episode=drawn_episode, progress=False)
    assert len(records) == 3 * 12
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
