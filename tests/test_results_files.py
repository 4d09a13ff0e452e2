"""The committed results files (``benchmarks/results/``): complete, and the numbers the README quotes from them are
the numbers they hold."""

import gzip
import json
import pathlib
import re
from collections import Counter

import pytest

from pomdpkit.problems.intersection.experiments.tables import METRICS, group, paired_difference, summarize

ROOT = pathlib.Path(__file__).parents[1]
README = (ROOT / "README.md").read_text()
CELL = "turn=right,density=0.2"


@pytest.fixture(scope="module")
def tradeoff() -> list[dict]:
    return _committed("tradeoff")


def _committed(name: str) -> list[dict]:
    """The records of ``benchmarks/results/NAME.jsonl.gz``, each checked to be of that experiment, without their
    configuration."""
    with gzip.open(ROOT / "benchmarks" / "results" / f"{name}.jsonl.gz", "rt") as lines:
        records = [json.loads(line) for line in lines]
    for record in records:
        assert record.pop("config")["experiment"] == name
    return records


def _quoted(estimate, metric: str) -> str:
    return estimate.format(METRICS[metric].kind, METRICS[metric].decimals)


def test_tradeoff_file_is_the_whole_sweep(tradeoff):
    cells = Counter(r["cell"] for r in tradeoff)
    assert len(cells) == 70 and set(cells.values()) == {1000}
    assert Counter(r["policy"] for r in tradeoff) == {"ttc": 50000, "pomcp": 20000}
    assert {r["episode"] for r in tradeoff} == set(range(1000))


def test_readme_quotes_the_tradeoff_file(tradeoff):
    planner = [r for r in tradeoff if r["policy"] == "pomcp"]
    ttc = [r for r in tradeoff if r["policy"] == "ttc"]
    by_cost = summarize(planner, ("action_cost",), ("time_to_cross", "collision_rate", "braking_time"))
    by_threshold = summarize(ttc, ("threshold",), ("time_to_cross", "collision_rate"))
    quoted = [
        f"time to cross {_quoted(by_cost[(1.0,)]['time_to_cross'], 'time_to_cross')} s",
        f"braking {_quoted(by_cost[(1.0,)]['braking_time'], 'braking_time')} s at action cost 1",
        f"({_quoted(by_cost[(100.0,)]['time_to_cross'], 'time_to_cross')} s)",
        f"{_quoted(by_cost[(150.0,)]['collision_rate'], 'collision_rate')} % collisions at 150",
        f"{_quoted(by_cost[(200.0,)]['collision_rate'], 'collision_rate')} % at 200",
        f"{_quoted(by_cost[(300.0,)]['collision_rate'], 'collision_rate')} % at 300 "
        f"({_quoted(by_cost[(300.0,)]['time_to_cross'], 'time_to_cross')} s)",
        f"{_quoted(by_cost[(500.0,)]['collision_rate'], 'collision_rate')} % at 500",
        f"{_quoted(by_cost[(1000.0,)]['collision_rate'], 'collision_rate')} % at 1000",
        f"episodes, at {_quoted(by_threshold[(1.7,)]['time_to_cross'], 'time_to_cross')} s",
    ]
    assert by_threshold[(1.7,)]["collision_rate"].value == 0.0  # "TTC at 1.7 s also has no collision"
    for cost in (1.0, 2.0, 5.0, 10.0, 50.0, 100.0):  # "no collision in 1000 ... the same up to cost 100"
        assert by_cost[(cost,)]["collision_rate"].value == 0.0
    cells = group(tradeoff, ("cell",))
    planner_at_1 = cells[(f"policy=pomcp,{CELL},action_cost=1.0",)]
    for threshold in (1.7, 2.0, 4.5):
        baseline = cells[(f"policy=ttc,{CELL},threshold={threshold}",)]
        cross = paired_difference(planner_at_1, baseline, "time_to_cross").format("mean", 2)
        braking = paired_difference(planner_at_1, baseline, "braking_time").format("mean", 2)
        quoted.append(f"{_signed(cross)} s to cross" if threshold == 1.7 else f"{_signed(cross)} s and")
        quoted.append(f"{_signed(braking)} s of braking" if threshold == 1.7 else f"{_signed(braking)} s against")
    text = " ".join(README.split())  # the README wraps its lines
    missing = [q for q in quoted if q not in text]
    assert not missing, f"the README does not quote these numbers of benchmarks/results/tradeoff.jsonl.gz: {missing}"


def _signed(formatted: str) -> str:
    return formatted if formatted.startswith("-") else "+" + formatted


@pytest.fixture(scope="module")
def density() -> list[dict]:
    with gzip.open(ROOT / "benchmarks" / "results" / "density.jsonl.gz", "rt") as lines:
        return [json.loads(line) for line in lines]


def _success_rates(records: list[dict], densities: list[float]) -> str:
    success = summarize(records, ("density",), ("success_rate",))
    return " / ".join(f"{success[(d,)]['success_rate'].value:.1f}".removesuffix(".0") for d in densities)


@pytest.mark.parametrize("policy", ["pomcp", "pomcp-improved"])
def test_readme_quotes_the_density_file_planner_rows(density, policy):
    """The paper's POMCP-DPW row and the improved planner's on the right turn: no collision, and the README quotes
    the success rates of their complete points."""
    row = [r for r in density if r["policy"] == policy and r["turn"] == "right"]
    per_point = Counter(r["density"] for r in row)
    complete = sorted(d for d, n in per_point.items() if n == 1000)
    assert complete and not any(r["collision"] for r in row)
    quoted = f"success {_success_rates(row, complete)} % at densities {complete[0]}-{complete[-1]}"
    assert quoted in " ".join(README.split())


def test_readme_quotes_the_density_file_ttc_row(density):
    """The density sweep at 1000 episodes is committed part-done (it resumes from the file); its TTC row on the
    right turn is complete, and the README quotes its success rates."""
    ttc = [r for r in density if r["policy"] == "ttc" and r["turn"] == "right"]
    assert len(ttc) == 9000 and not any(r["collision"] for r in ttc)
    densities = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
    assert f"success {_success_rates(ttc, densities)} % at densities 0.1-0.9" in " ".join(README.split())


@pytest.fixture(scope="module")
def tables() -> list[dict]:
    return _committed("tables")


TABLE_ROWS = {"pomcp": "POMCP-DPW, paper's configuration", "ttc": "TTC 4.5 s", "random": "random"}
TABLE_COLUMNS = (("time_to_cross", 2), ("braking_time", 2), ("waiting_time", 2), ("collision_rate", 1),
                 ("success_rate", 1))


def _numbers(cell: str) -> list[float]:
    """The numbers of a README table cell before the paper's value in parentheses."""
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", cell.split("(")[0])]


def test_tables_file_is_the_papers_three_policies_on_both_turns(tables):
    assert Counter((r["policy"], r["turn"]) for r in tables) == {
        (p, t): 1000 for p in TABLE_ROWS for t in ("right", "left")}


@pytest.mark.parametrize("turn", ["right", "left"])
def test_readme_tables_quote_the_tables_file(tables, turn):
    """Tables II and III's rows of the paper's policies: every number the README prints (a mean and its 95 %
    half-width, a rate, the rate's Wilson interval) is the file's, to the digits printed."""
    estimates = summarize([r for r in tables if r["turn"] == turn], ("policy",), [m for m, _ in TABLE_COLUMNS])
    for policy, label in TABLE_ROWS.items():
        line = next(line for line in README.splitlines() if line.startswith(f"| {turn} | {label} |"))
        cells = [c.strip() for c in line.strip("|").split("|")][2:]
        for cell, (metric, decimals) in zip(cells, TABLE_COLUMNS, strict=True):
            estimate = estimates[(policy,)][metric]
            if METRICS[metric].kind == "mean":
                expected = [estimate.value, estimate.half_width]
            else:
                expected = [estimate.value, estimate.low, estimate.high]
            printed = _numbers(cell)
            assert printed, f"{turn} {policy} {metric}: no number in {cell!r}"
            for shown, value in zip(printed, expected, strict=False):  # "0.00" stands for 0.00 ± 0.00
                assert abs(shown - value) <= 0.5 * 10 ** -decimals + 1e-9, (turn, policy, metric, cell, expected)
