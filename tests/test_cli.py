"""The command line's habits (--version, python -m, --help defaults, 1e3, progress) and its answer to bad input:
one line ``error: ...`` naming the fix, exit status 2, no traceback, nothing run or written."""

import importlib.metadata
import importlib.resources
import json
import math
import pathlib
import subprocess
import sys

import pytest

import pomdpkit as pk
from pomdpkit import cli
from pomdpkit.cli import main, parse_value

ROOT = pathlib.Path(__file__).parent.parent


# --- habits of the ecosystem ---------------------------------------------------------------------------------


def test_version_is_the_installed_distributions(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out == f"pomdpkit {importlib.metadata.version('pomdpkit')}\n"
    assert pk.__version__ == importlib.metadata.version("pomdpkit")


def test_python_dash_m_pomdpkit_is_the_command():
    done = subprocess.run([sys.executable, "-m", "pomdpkit", "--version"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout == f"pomdpkit {pk.__version__}\n", done.stderr


def test_package_ships_py_typed_a_license_and_a_changelog():
    assert importlib.resources.files("pomdpkit").joinpath("py.typed").is_file()
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert 'license = { text = "MIT" }' in (ROOT / "pyproject.toml").read_text()
    assert "## [Unreleased]" in (ROOT / "CHANGELOG.md").read_text()


def test_run_help_shows_every_default(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for option, default in (("--episodes", "100"), ("--max-steps", "100"), ("--seed", "0")):
        assert f"{option} " in text and f"(default: {default})" in text
    assert "(default: the problem's and solver's own defaults)" in text
    assert text.count("(default:") >= 6  # episodes, max-steps, seed, workers, set, no-progress


@pytest.mark.parametrize(("text", "value"), [
    ("1e3", 1000), ("2.5e2", 250), ("1000", 1000), ("1000.0", 1000.0), ("1.5e-1", 0.15), ("0.9", 0.9),
    ("inf", math.inf), ("'left'", "left"), ("left", "left"), ("(1, 2)", (1, 2)), ("None", None),
    ("false", False), ("True", True), ("TRUE", True), ("null", None), ("'false'", "false"),
])
def test_set_values_are_literals_and_whole_exponents_are_integers(text, value):
    parsed = parse_value(text)
    assert parsed == value and type(parsed) is type(value)


def test_run_accepts_tree_queries_written_1e3(capsys):
    code = main(["run", "--problem", "tiger", "--solver", "pomcp", "--episodes", "2", "--max-steps", "2",
                 "--workers", "0", "--set", "tree_queries=1e3", "--set", "depth=3"])
    assert code == 0, capsys.readouterr().err
    assert "| episodes               | 2  " in capsys.readouterr().out


def test_evaluate_draws_progress_on_request(capsys):
    problem = pk.make_problem("tiger")
    pk.evaluate(problem, pk.make_solver("random").solve(problem), 3, max_steps=2, progress=True, label="tiger")
    err = capsys.readouterr().err
    assert "tiger |" in err and "3/3 100%" in err
    pk.evaluate(problem, pk.make_solver("random").solve(problem), 3, max_steps=2)  # off by default
    assert capsys.readouterr().err == ""


def test_run_draws_progress_on_a_terminal_unless_told_not_to(capsys, monkeypatch):
    monkeypatch.setattr("pomdpkit.experiment.progress._is_terminal", lambda stream: True)
    argv = ["run", "--problem", "tiger", "--solver", "random", "--episodes", "4", "--max-steps", "2", "--workers", "0"]
    assert main(argv) == 0
    assert "tiger/random |" in capsys.readouterr().err
    assert main([*argv, "--no-progress"]) == 0
    assert capsys.readouterr().err == ""


# --- bad input: one parametrized table ---------------------------------------------------------------------------


def results_file_with(tmp_path, edit):
    """A real 1-episode tables results file (drawn metrics, no SUMO) at tmp_path/out, its lines passed to ``edit``."""
    from test_experiments import drawn_episode

    from pomdpkit.experiment.executors import SerialExecutor
    from pomdpkit.problems.intersection.experiments.definitions import EXPERIMENTS, run_experiment

    run_experiment(EXPERIMENTS["tables"], 1, tmp_path / "out", SerialExecutor(), episode=drawn_episode, progress=False)
    path = tmp_path / "out" / "tables.jsonl"
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    path.write_text("".join(json.dumps(r) + "\n" for r in edit(lines)))


def episode_seven(lines):
    lines[0]["episode"] = "seven"
    return lines


def tampered_duplicate(lines):
    return [*lines, {**lines[0], "time_to_cross": 1.0}]


def setup_file(tmp_path):
    (tmp_path / "afile").write_text("not a directory\n")


TJ = ["intersection", "--policy", "ttc"]
RUN = ["run", "--problem", "tiger", "--solver", "random"]
RUN_OUT = [*RUN, "--episodes", "2", "--max-steps", "3", "--workers", "0", "--no-progress", "--out", "{tmp}/run.jsonl"]


def run_file(tmp_path):
    """A real 2-episode results file of RUN_OUT."""
    assert main([a.replace("{tmp}", str(tmp_path)) for a in RUN_OUT]) == 0


def not_results_files(tmp_path):
    (tmp_path / "notes.txt").write_text("a line without its newline")  # not to be taken for a cut-short record
    (tmp_path / "image.png").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
EXP = ["experiment", "tables", "--workers", "0", "--episodes", "1", "--out", "{tmp}/out", "--no-progress"]

BAD_INPUT = [  # (argv, setup, a part of the message that names the problem and the fix)
    ([], None, "the following arguments are required: {list,run"),
    (["nonsense"], None, "invalid choice: 'nonsense'"),
    ([*RUN, "--workers", "-1"], None, "argument --workers: must be an integer >= 0 (0 or 1 runs in this process)"),
    ([*RUN, "--episodes", "0"], None, "argument --episodes: must be an integer >= 1, got '0'"),
    ([*RUN, "--seed", "-1"], None, "argument --seed: must be an integer >= 0, got '-1'"),
    (["run", "--problem", "tigr", "--solver", "random"], None, "Did you mean 'tiger'?"),
    ([*RUN, "--set", "problem.listen_accuracy=loud"], None, "tiger.listen_accuracy must be a number (default 0.85)"),
    ([*RUN, "--set", "problem.listen_accuracy=2.0"], None, "listen_accuracy must be <= 1.0, got 2.0"),
    ([*RUN, "--set", "problem.listen_acuracy=0.9"], None, "Did you mean 'listen_accuracy'?"),
    (["run", "--problem", "tiger", "--solver", "pomcp", "--set", "tree_querys=10"], None,
     "Did you mean 'tree_queries'?"),
    ([*RUN, "--set", "oops"], None, "--set expects KEY=VALUE"),
    ([*RUN_OUT, "--set", "problem.listen_accuracy=0.9"], run_file, "--out {tmp}/run.jsonl: {tmp}/run.jsonl holds "
     "results of a different configuration (first at line 1): problem_fields.listen_accuracy: file has 0.85, this "
     "run has 0.9"),
    ([*RUN_OUT, "--seed", "5"], run_file, "seed: file has 0, this run has 5; settings.solver.seed: file has 0, this "
                                          "run has 5. Use another --out file, or delete the file to start over"),
    ([*RUN_OUT[:-1], "{tmp}"], None, "--out {tmp}: cannot write {tmp}: it is a directory, not a results file; choose "
                                     "another --out file (a file name, e.g. {tmp}/results.jsonl)"),
    ([*RUN_OUT[:-1], "{tmp}/afile/run.jsonl"], setup_file, "cannot write {tmp}/afile/run.jsonl: {tmp}/afile is a "
                                                           "file, not a directory; choose another --out file"),
    ([*RUN_OUT[:-1], "{tmp}/notes.txt"], not_results_files, "{tmp}/notes.txt, line 1: not a JSON record (Expecting "
                                                            "value: line 1 column 1 (char 0)); restore or delete"),
    ([*RUN_OUT[:-1], "{tmp}/image.png"], not_results_files, "line 1: not a JSON record"),
    (["experiment", "tables", "--workers", "-1"], None, "argument --workers: must be an integer >= 0 (0 runs in this"),
    (["experiment", "tables", "--seed", "-1"], None, "argument --seed: must be an integer >= 0"),
    (["experiment", "tables", "--episodes", "0"], None, "argument --episodes: must be an integer >= 1"),
    (["experiment", "tabels"], None, "argument name: invalid choice: 'tabels'"),
    ([*EXP[:-3], "--out", "{tmp}/afile"], setup_file,
     "--out {tmp}/afile is a file, not a directory; choose a directory"),
    ([*EXP[:-3], "--out", "{tmp}/afile/sub"], setup_file,
     "--out {tmp}/afile/sub: {tmp}/afile is a file, not a directory; choose a directory"),
    ([*EXP, "--set", "env.density=0.5"], None, "each cell of tables sets its own density (density 0.2); pick cells "
                                               "with --only density=VALUE"),
    ([*EXP, "--set", "problem.turn=left"], None, "each cell of tables sets its own turn"),
    ([*EXP, "--set", "env.densty=0.5"], None, "SumoIntersectionEnv has no setting 'densty'. Did you mean 'density'?"),
    ([*EXP, "--set", "env.timeout=ten"], None, "SumoIntersectionEnv.timeout must be a number (default 60.0), got the "
                                               "string 'ten'"),
    ([*EXP, "--only", "policy=nope"], None, "--only: no cell of tables has {'policy': 'nope'}"),
    ([*EXP, "--report-only"], None, "does not exist: run the experiment first (without --report-only)"),
    (EXP, lambda tmp: results_file_with(tmp, episode_seven), "tables.jsonl, line 1: episode must be an integer >= 0, "
                                                             "got 'seven'; restore or delete that line"),
    ([*EXP, "--report-only"], lambda tmp: results_file_with(tmp, episode_seven), "line 1: episode must be an integer"),
    (EXP, lambda tmp: results_file_with(tmp, tampered_duplicate), "line 13: episode 0 of policy=pomcp,turn=right,"
                                                                  "density=0.2 again, with values different from line "
                                                                  "1 (time_to_cross); keep the right one"),
    ([*TJ, "--density", "-1"], None, "argument --density: must be a number in [0, 2] vehicles per second, got '-1'"),
    ([*TJ, "--density", "5"], None, "argument --density: must be a number in [0, 2] vehicles per second, got '5'"),
    ([*TJ, "--seed", "-1"], None, "argument --seed: must be an integer >= 0, got '-1'"),
    (["intersection", "--action-cost", "-5"], None, "argument --action-cost: must be a number > 0.03, got '-5'"),
    ([*TJ, "--action-cost", "5"], None, "--action-cost is the planners' and would change nothing for the ttc policy"),
    ([*TJ, "--threshold", "-2"], None, "argument --threshold: must be a number > 0 s, got '-2'"),
    ([*TJ, "--threshold", "nan"], None, "argument --threshold: must be a number > 0 s, got 'nan'"),
    (["intersection", "--threshold", "3"], None, "--threshold is the TTC policy's and would change nothing for the "
                                                 "pomcp policy; use --policy ttc"),
    ([*TJ, "--set", "env.timeout=-3"], None, "--set env.*: SumoIntersectionEnv: timeout must be > 0, got -3"),
    ([*TJ, "--set", "env.turn=up"], None, "--set env.turn: use the option --turn instead"),
    ([*TJ, "--set", "env.density=0.5"], None, "--set env.density: use the option --density instead"),
    ([*TJ, "--set", "env.drivers={'acel': 3}"], None, "SumoIntersectionEnv.drivers has no setting 'acel'. Did you mean "
                                                      "'accel'?"),
    ([*TJ, "--set", "env.traffic=wild"], None, "unknown traffic 'wild'; choose one of calm, mixed, aggressive"),
    ([*EXP, "--set", "env.traffic=wild"], None, "unknown traffic 'wild'; choose one of calm, mixed, aggressive"),
    ([*TJ, "--set", "problem.collision_margin=big"], None, "--set problem.*: tjunction.collision_margin must be a "
                                                           "number (default 0.5), got the string 'big'"),
    ([*TJ, "--gif", "{tmp}/missing/episode.gif"], None,
     "--gif {tmp}/missing/episode.gif: the folder {tmp}/missing does not exist; create it first (mkdir -p "
     "{tmp}/missing)"),
    ([*TJ, "--export", "{tmp}/missing/episode.json"], None, "the folder {tmp}/missing does not exist; create it first"),
    ([*TJ, "--export", "{tmp}"], None, "--export {tmp} is a folder; give a file name, e.g. {tmp}/episode.json"),
    ([*TJ, "--gif", "{tmp}/afile/episode.gif"], setup_file, "--gif {tmp}/afile/episode.gif: {tmp}/afile is a file, "
                                                            "not a folder; choose another path"),
    (["intersection", "--policy", "pomcp", "--set", "planner.tree_querys=5"], None, "Did you mean 'tree_queries'?"),
    ([*TJ, "--set", "ttc.threshold=3"], None, "--set ttc.threshold: use the option --threshold instead"),
    ([*TJ, "--set", "ttc.consecutive_checks=0"], None, "ttc.consecutive_checks: consecutive_checks must be >= 1"),
    (["intersection", "--policy", "pomcpow", "--set", "pomcpow.rollout.lookahaed=5"], None,
     "--set: pomcpow.rollout.lookahaed: not a setting of YieldingRolloutEstimator. Did you mean 'lookahead'?"),
]


def snapshot(folder: pathlib.Path) -> dict:
    return {p: p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(("argv", "setup", "message"), BAD_INPUT, ids=[" ".join(a) for a, _, _ in BAD_INPUT])
def test_bad_input_is_one_line_naming_the_fix_with_status_2(tmp_path, capsys, argv, setup, message):
    if setup is not None:
        setup(tmp_path)
    capsys.readouterr()
    before = snapshot(tmp_path)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 2
    assert captured.err.startswith("error: ") and captured.err.endswith("\n")
    assert len(captured.err.splitlines()) == 1, captured.err
    assert message.replace("{tmp}", str(tmp_path)) in captured.err
    assert "Traceback" not in captured.err + captured.out
    assert snapshot(tmp_path) == before  # nothing written, nothing repaired, nothing lost


def test_an_unwritable_out_directory_is_refused_before_anything_runs(tmp_path, capsys):
    out = "/proc/pomdpkit-cannot-be-here"
    if not pathlib.Path("/proc").is_dir():
        pytest.skip("needs Linux's /proc, where no one may create a directory")
    code = main(["experiment", "tables", "--workers", "0", "--episodes", "1", "--out", out, "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("error: ")
    assert out in err and ("choose another --out directory" in err or "choose a directory you may write to" in err)


def test_the_installed_command_answers_bad_input_in_one_line():
    command = pathlib.Path(sys.executable).parent / "pomdpkit"  # the console script of this environment
    done = subprocess.run([str(command), "experiment", "tables", "--workers", "-1"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    assert done.stderr == ("error: argument --workers: must be an integer >= 0 (0 runs in this process), got '-1' "
                           "(see pomdpkit experiment --help)\n")
    assert done.stdout == ""


# --- the Python API's bad input ----------------------------------------------------------------------------------


def test_make_env_names_a_misspelt_or_invalid_setting():
    with pytest.raises(TypeError, match="SumoIntersectionEnv has no setting 'densty'. Did you mean 'density'?"):
        pk.make_env("tjunction-sumo", densty=0.3)
    with pytest.raises(ValueError) as error:
        pk.make_env("tjunction-sumo", turn="up")
    assert str(error.value) == "SumoIntersectionEnv: turn must be in ('left', 'right'), got 'up'"
    with pytest.raises(TypeError, match=r"^SumoIntersectionEnv.timeout must be a number \(default 60.0\), got the "
                                        r"string 'ten'$"):
        pk.make_env("tjunction-sumo", timeout="ten")


@pytest.mark.parametrize(("name", "field"), [("tiger", "listen_accuracy"), ("light-dark", "light"),
                                              ("tjunction", "collision_margin")])
def test_a_string_for_a_numeric_problem_field_names_the_field(name, field):
    with pytest.raises(TypeError, match=f"^{name}.{field} must be a number"):
        pk.make_problem(name, **{field: "x"})


def test_evaluate_and_simulate_name_a_bad_seed_or_policy():
    problem = pk.make_problem("tiger")
    policy = pk.make_solver("random").solve(problem)
    with pytest.raises(ValueError, match="seed must be a non-negative integer .* got -1"):
        pk.evaluate(problem, policy, 2, seed=-1)
    with pytest.raises(ValueError, match="seed must be a non-negative integer .* got -1"):
        pk.simulate(problem, policy, seed=-1)
    with pytest.raises(TypeError, match=r"policy must be a pomdpkit.Policy, got None, e.g. pomdpkit.make_solver"):
        pk.simulate(problem, None)
    with pytest.raises(TypeError, match=r"got a RandomSolver .*: call its solve\(problem\) first"):
        pk.evaluate(problem, pk.make_solver("random"), 2)


def test_a_usage_error_in_a_plug_in_command_called_directly_is_status_2(capsys):
    @cli.command
    def plugin(argv):
        raise cli.UsageError("--thing must be positive, got -1: give a positive --thing")

    assert plugin([]) == 2
    assert capsys.readouterr().err == "error: --thing must be positive, got -1: give a positive --thing\n"

