"""Summaries of episode records: the paper's metrics with 95 % confidence intervals, and Markdown tables.

A record is one episode's dict from a results file (see ``pomdpkit.experiment.results``) with the metrics of
``sumo/metrics.py`` under their plain keys. Means (times, in seconds) get a normal-approximation interval
``mean +- 1.96 s / sqrt(n)``; rates (collision, success, timeout, in percent) get the Wilson score interval, which
stays inside [0, 100] and is informative at 0 % and 100 %. The improved planner, which the paper does not have, is
compared with the other policies by paired differences: episode i of every policy meets the same traffic (common
random numbers), so the difference per episode has far less spread than two separate means.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence

import attrs
import numpy as np

from . import paper

Z95 = 1.959963984540054  # two-sided 95 % quantile of the standard normal
POLICY_NAMES = {"pomcp": "POMCP-DPW", "pomcp-improved": "POMCP-DPW improved", "pomcpow": "POMCPOW",
                "pomcp-occluded": "POMCP-DPW occluded", "courteous": "POMCP-DPW courteous", "ttc": "TTC",
                "random": "random"}
"""Display names of the policies, in the tables' order."""
PAIRED = {"pomcp-improved": ("ttc", "pomcp"), "pomcpow": ("pomcp-improved", "pomcp"),
          "pomcp-occluded": ("pomcp-improved", "ttc"),
          "courteous": ("ttc", "pomcp-improved", "pomcp")}
"""The policies beyond the paper, each with the policies its paired differences are taken against."""


@attrs.frozen
class Metric:
    """How a table shows one metric: ``key`` in the records, ``label`` with its unit, ``kind`` mean or rate."""

    name: str
    key: str
    label: str
    kind: str = attrs.field(validator=attrs.validators.in_(("mean", "rate")))
    decimals: int = 2


METRICS: dict[str, Metric] = {m.name: m for m in (
    Metric("time_to_cross", "time_to_cross", "time to cross (s)", "mean", 2),
    Metric("braking_time", "braking_time", "braking time (s)", "mean", 3),
    Metric("waiting_time", "waiting_time", "waiting time (s)", "mean", 4),
    Metric("collision_rate", "collision", "collision rate (%)", "rate", 1),
    Metric("success_rate", "success", "success rate (%)", "rate", 1),
    Metric("timeout_rate", "timeout", "timeout rate (%)", "rate", 1),
)}


@attrs.frozen
class Estimate:
    """A point estimate with its 95 % confidence interval [low, high] from ``n`` episodes."""

    value: float
    low: float
    high: float
    n: int

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2

    def format(self, kind: str, decimals: int) -> str:
        """``"10.65 ± 0.08"`` for a mean, ``"99.0 [97.7, 99.6]"`` for a rate (asymmetric interval)."""
        if self.n == 0:
            return "-"
        if kind == "mean":
            return f"{self.value:.{decimals}f} ± {self.half_width:.{decimals}f}"
        return f"{self.value:.{decimals}f} [{self.low:.{decimals}f}, {self.high:.{decimals}f}]"


def mean_estimate(values: Sequence[float]) -> Estimate:
    """Sample mean and normal-approximation 95 % interval (zero width for one value)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return Estimate(math.nan, math.nan, math.nan, 0)
    mean = float(x.mean())
    half = Z95 * float(x.std(ddof=1)) / math.sqrt(x.size) if x.size > 1 else 0.0
    return Estimate(mean, mean - half, mean + half, int(x.size))


def rate_estimate(flags: Sequence[bool]) -> Estimate:
    """Percentage of true flags with the Wilson score 95 % interval."""
    x = np.asarray(flags, dtype=bool)
    n = int(x.size)
    if n == 0:
        return Estimate(math.nan, math.nan, math.nan, 0)
    p = float(x.mean())
    z2 = Z95 * Z95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    low = 0.0 if p == 0.0 else max(0.0, centre - half)  # exact at the ends, where rounding would blur them
    high = 1.0 if p == 1.0 else min(1.0, centre + half)
    return Estimate(100 * p, 100 * low, 100 * high, n)


def estimate(records: Sequence[Mapping], metric: Metric) -> Estimate:
    """The estimate of ``metric`` over ``records``."""
    values = [r[metric.key] for r in records]
    return mean_estimate(values) if metric.kind == "mean" else rate_estimate(values)


def paired_difference(records: Sequence[Mapping], baseline: Sequence[Mapping], key: str) -> Estimate:
    """Mean over episode indices of ``records[i][key] - baseline[i][key]`` with its normal 95 % interval, over the
    episodes both hold (same index, hence same seed and traffic); a pair with different seeds is an error."""
    by_episode = {r["episode"]: r for r in baseline}
    differences = []
    for record in records:
        other = by_episode.get(record["episode"])
        if other is None:
            continue
        if other["seed"] != record["seed"]:
            raise ValueError(f"episode {record['episode']} has seed {record['seed']} here and {other['seed']} in "
                             "the baseline: not the same traffic, so not a paired comparison")
        differences.append(float(record[key]) - float(other[key]))
    return mean_estimate(differences)


def group(records: Iterable[Mapping], keys: Sequence[str]) -> dict[tuple, list[Mapping]]:
    """Records grouped by the values of ``keys`` (e.g. ``("turn", "policy")``), groups in first-seen order and
    records within a group by episode, so that summaries do not depend on the order workers finished in."""
    groups: dict[tuple, list[Mapping]] = {}
    for record in records:
        groups.setdefault(tuple(record[k] for k in keys), []).append(record)
    return {k: sorted(v, key=lambda r: r["episode"]) for k, v in groups.items()}


def summarize(records: Iterable[Mapping], keys: Sequence[str], metrics: Sequence[str]) -> dict[tuple, dict]:
    """``{group key: {metric name: Estimate}}`` for the named metrics (see :data:`METRICS`)."""
    return {k: {m: estimate(rs, METRICS[m]) for m in metrics} for k, rs in group(records, keys).items()}


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A Markdown pipe table; every row has ``len(header)`` cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"row {list(row)} has {len(row)} cells for {len(header)} columns")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def comparison_table(summary: Mapping[tuple, Mapping[str, Estimate]], labels: Sequence[str],
                     metrics: Sequence[str], paper: Mapping[tuple, Mapping[str, float]] | None = None,
                     names: Mapping[str, str] | None = None) -> str:
    """One row per group: its label cells, the episode count, then per metric ours (with CI) and the paper's.

    ``paper[group key][metric]`` is the published value where there is one (blank otherwise); ``names`` renames
    label values for display (e.g. ``{"pomcp": "POMCP-DPW"}``).
    """
    names = names or {}
    header = [*labels, "episodes"]
    for m in metrics:
        header += [METRICS[m].label, "paper"] if paper is not None else [METRICS[m].label]
    rows = []
    for key, estimates in summary.items():
        n = max(e.n for e in estimates.values())
        row = [names.get(str(v), str(v)) for v in key] + [str(n)]
        for m in metrics:
            metric = METRICS[m]
            row.append(estimates[m].format(metric.kind, metric.decimals))
            if paper is not None:
                published = paper.get(key, {}).get(m)
                row.append("" if published is None else f"{published:g}")
        rows.append(row)
    return markdown_table(header, rows)


# --- the experiments' reports ------------------------------------------------------------------------------
def paper_value(curve: Sequence[tuple[float, float]], x: float) -> float | None:
    """The y of a published curve at ``x`` (None when the paper has no point there)."""
    return {round(px, 6): py for px, py in curve}.get(round(float(x), 6))


def _section(title: str, table: str) -> str:
    return f"## {title}\n\n{table}\n"


def _by_policy(records: Iterable[Mapping]) -> dict[str, list[Mapping]]:
    return {policy: rs for (policy,), rs in group(records, ("policy",)).items()}


def _paired_table(records: Sequence[Mapping], policy: str, keys: Sequence[str],
                  published: Callable[[tuple], float | None]) -> str:
    """``policy``'s paired difference in time to cross against each of ``PAIRED[policy]``, and its difference from
    the paper's published POMCP mean (``published(key)``, None where the paper has none), one group of rows per
    value of ``keys`` (e.g. the density); empty without records of ``policy``."""
    rows = []
    for key, rs in sorted(group(records, keys).items(), key=lambda kv: kv[0]):
        policies = _by_policy(rs)
        if policy not in policies:
            continue
        for baseline in PAIRED[policy]:
            if baseline in policies:
                d = paired_difference(policies[policy], policies[baseline], "time_to_cross")
                rows.append([*map(str, key), f"{POLICY_NAMES[baseline]} (ours)", str(d.n), d.format("mean", 2)])
        value = published(key)
        if value is not None:
            ours = estimate(policies[policy], METRICS["time_to_cross"])
            shifted = Estimate(ours.value - value, ours.low - value, ours.high - value, ours.n)
            rows.append([*map(str, key), f"{POLICY_NAMES['pomcp']} (paper: {value:g} s)", "unpaired",
                         shifted.format("mean", 2)])
    if not rows:
        return ""
    header = [*keys, "against", "episode pairs", f"{POLICY_NAMES[policy]} minus it: time to cross (s)"]
    return markdown_table(header, rows)


def _policy_table(records: Sequence[Mapping], turn: str, metrics: Sequence[str]) -> str:
    summary = summarize([r for r in records if r["turn"] == turn], ("policy",), metrics)
    order = list(POLICY_NAMES)
    summary = dict(sorted(summary.items(), key=lambda kv: order.index(kv[0][0]) if kv[0][0] in order else len(order)))
    published = {(p,): values for p, values in paper.TABLES[turn].items()}
    return comparison_table(summary, ("policy",), metrics, published, POLICY_NAMES)


def _sweep_table(records: Sequence[Mapping], keys: Sequence[str], metrics: Sequence[str],
                 curves: Mapping[tuple, Mapping[str, Sequence]] | None) -> str:
    """A table over a swept parameter (the last of ``keys``); ``curves[key[:-1]][metric]`` the paper's curve."""
    summary = summarize(records, keys, metrics)
    summary = dict(sorted(summary.items(), key=lambda kv: tuple(str(v) for v in kv[0][:-1]) + (kv[0][-1],)))
    published = None
    if curves is not None:
        published = {key: {m: paper_value(curves.get(key[:-1], {}).get(m, ()), key[-1]) for m in metrics}
                     for key in summary}
    return comparison_table(summary, keys, metrics, published, POLICY_NAMES)


def _occlusion_table(records: Sequence[Mapping], metrics: Sequence[str]) -> str:
    """One row per policy and building layout, policies in the tables' order, the open junction first."""
    summary = summarize(records, ("policy", "occlusion"), metrics)
    order = list(POLICY_NAMES)
    summary = dict(sorted(summary.items(), key=lambda kv: (order.index(kv[0][0]) if kv[0][0] in order
                                                           else len(order), kv[0][1] != "none", kv[0][1])))
    return comparison_table(summary, ("policy", "occlusion"), metrics, None, POLICY_NAMES)


def fidelity_summary(records: Sequence[Mapping]) -> list[tuple[int, float, float, int]]:
    """(horizon in steps, horizon in s, mean position error in m, number of predictions) pooled over episodes."""
    totals: dict[int, list[float]] = {}
    for record in records:
        for k, total, count in zip(record["horizons"], record["error_sum"], record["count"], strict=True):
            acc = totals.setdefault(int(k), [0.0, 0])
            acc[0] += total
            acc[1] += count
    dt = records[0]["dt"] if records else math.nan
    return [(k, k * dt, s / n if n else math.nan, int(n)) for k, (s, n) in sorted(totals.items())]


def _fidelity_table(records: Sequence[Mapping]) -> str:
    """One row per horizon, one error column per ego behaviour (waiting, crossing by TTC)."""
    published = paper.PREDICTION_ERROR
    by_ego = {ego: fidelity_summary(rs) for (ego,), rs in sorted(group(records, ("ego",)).items())}
    header = ["horizon (steps)", "horizon (s)"]
    for ego in by_ego:
        header += [f"mean position error (m), ego {ego}", f"predictions, ego {ego}"]
    rows = []
    for i, (k, t, _, _) in enumerate(next(iter(by_ego.values()))):
        row = [str(k), f"{t:.2f}"]
        for summary in by_ego.values():
            row += [f"{summary[i][2]:.3f}", str(summary[i][3])]
        rows.append(row + [f"{published['mean_position_error_m']:g}" if k == published["horizon_steps"] else ""])
    return markdown_table([*header, "paper"], rows)


def paired_note(policy: str) -> str:
    """The paragraph before ``policy``'s paired table."""
    return ("Against our runs, paired by episode (episode i of every policy meets the same traffic): the mean "
            "difference with its 95 % normal interval; against the paper's published mean, our mean minus it "
            f"with our interval. Negative: {POLICY_NAMES[policy]} crosses faster.\n\n")


def report_markdown(experiment, records: Sequence[Mapping]) -> str:
    """The Markdown report of an experiment (an ``experiments.Experiment``) from its records."""
    lines = [f"# {experiment.name}: {experiment.description}\n"]
    if not records:
        return lines[0] + "\nNo episodes yet.\n"
    first = records[0]
    lines.append(f"{len(records)} episodes; pomdpkit {first['version']} (full configuration at the end). "
                 "Means with 95 % normal intervals (±), rates with 95 % Wilson "
                 "intervals [low, high]; 'paper' is the published value (Bouton et al. 2017).\n")
    name, metrics = experiment.name, experiment.metrics
    if name == "tables":
        for table, turn in (("Table II", "right"), ("Table III", "left")):
            ours = [r for r in records if r["turn"] == turn]
            if ours:
                lines.append(_section(f"{table}: {turn} turn, density 0.2", _policy_table(ours, turn, metrics)))
            for policy in PAIRED:
                paired = _paired_table(ours, policy, (),
                                       lambda _, t=turn: paper.TABLES[t]["pomcp"]["time_to_cross"])
                if paired:
                    lines.append(_section(f"{table}, {POLICY_NAMES[policy]} on the same traffic ({turn} turn)",
                                          paired_note(policy) + paired))
    elif name == "threshold":
        curves = {(): paper.THRESHOLD_SWEEP}
        lines.append(_section("Fig. 5: TTC policy by threshold (s), right turn, density 0.2",
                              _sweep_table(records, ("threshold",), metrics, curves)))
    elif name == "tradeoff":
        ttc = [r for r in records if r["policy"] == "ttc"]
        pomcp = [r for r in records if r["policy"] == "pomcp"]
        lines.append(_section("Fig. 6, TTC: by threshold (s)",
                              _sweep_table(ttc, ("threshold",), metrics, {(): paper.THRESHOLD_SWEEP})))
        lines.append(_section("Fig. 6, POMCP-DPW: by action cost (the paper does not give its costs)",
                              _sweep_table(pomcp, ("action_cost",), metrics, None)))
    elif name == "density":
        for turn in ("right", "left"):  # the paper's Fig. 7 is the right turn's only
            ours = [r for r in records if r.get("turn", "right") == turn]
            if not ours:
                continue
            curves = {(p,): c for p, c in paper.DENSITY_SWEEP.items()} if turn == "right" else None
            title = "Fig. 7: by traffic density (vehicles/s), right turn" if turn == "right" else (
                "Fig. 7 on the left turn (the paper has none): by traffic density (vehicles/s)")
            lines.append(_section(title, _sweep_table(ours, ("policy", "density"), metrics, curves)))
            curve = paper.DENSITY_SWEEP["pomcp"]["time_to_cross"] if turn == "right" else ()
            for policy in PAIRED:
                paired = _paired_table(ours, policy, ("density",),
                                       lambda key, c=curve: paper_value(c, key[0]) if c else None)
                if paired:
                    lines.append(_section(f"Fig. 7, {POLICY_NAMES[policy]} on the same traffic, by density "
                                          f"({turn} turn)", paired_note(policy) + paired))
    elif name == "fidelity":
        lines.append(_section("Prediction error of the planning model against SUMO", _fidelity_table(records)))
    elif name == "occlusion":
        for turn in ("right", "left"):
            ours = [r for r in records if r["turn"] == turn]
            if ours:
                lines.append(_section(f"Occluded (corners) and open (none) junction, {turn} turn, density 0.2",
                                      _occlusion_table(ours, metrics)))
            for policy in PAIRED:
                paired = _paired_table(ours, policy, ("occlusion",), lambda _: None)
                if paired:
                    lines.append(_section(f"{POLICY_NAMES[policy]} on the same traffic, by building layout "
                                          f"({turn} turn)", paired_note(policy) + paired))
    else:
        raise ValueError(f"no report for experiment {name!r}")
    config = json.dumps(first["config"], sort_keys=True, indent=1)
    lines.append(f"<details><summary>Configuration</summary>\n\n```json\n{config}\n```\n</details>\n")
    return "\n".join(lines)
