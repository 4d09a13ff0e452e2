"""PNG figures mirroring the paper's (Figs. 5-7, the prediction error), ours beside the published curves.

Ours are solid lines with a shaded 95 % interval; the paper's are dashed, in the same colour (``paper.py``).
matplotlib is imported lazily with the Agg backend (no display needed): ``pip install 'pomdpkit[plot]'``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from . import paper
from .tables import METRICS, POLICY_NAMES, fidelity_summary, group, summarize

COLOURS = {"pomcp": "black", "pomcp-improved": "tab:green", "pomcpow": "tab:purple", "pomcp-occluded": "tab:olive",
           "courteous": "tab:orange", "ttc": "tab:blue", "random": "tab:red"}
PAPER_STYLE = {"linestyle": "--", "linewidth": 1.2, "alpha": 0.7}


def pyplot():
    """matplotlib.pyplot on the Agg backend, or a clear error naming the install command."""
    try:
        import matplotlib
    except ImportError as error:
        raise ImportError(f"plots need matplotlib ({error}); install it with: pip install 'pomdpkit[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    fig.clf()
    pyplot().close(fig)
    return path


def _ours(ax, records: Sequence[Mapping], x: str, metric: str, label: str, colour: str) -> None:
    summary = summarize(records, (x,), (metric,))
    points = sorted((k[0], e[metric]) for k, e in summary.items())
    if not points:
        return
    xs = [p[0] for p in points]
    ax.plot(xs, [e.value for _, e in points], color=colour, marker=".", label=label)
    ax.fill_between(xs, [e.low for _, e in points], [e.high for _, e in points], color=colour, alpha=0.2,
                    linewidth=0)


def _published(ax, curve: Sequence[tuple[float, float]], label: str, colour: str) -> None:
    if curve:
        ax.plot([p[0] for p in curve], [p[1] for p in curve], label=label, color=colour, **PAPER_STYLE)


def _grid_of_metrics(records: Sequence[Mapping], x: str, xlabel: str, metrics: Sequence[str],
                     series: Mapping[str, Sequence[Mapping]], curves: Mapping[str, Mapping[str, Sequence]],
                     path: Path) -> Path:
    """A 2 x 2 figure, one metric per panel; ``series[policy]`` our records, ``curves[policy][metric]`` the paper's."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(9, 6.5))
    for ax, metric in zip(axes.flat, metrics, strict=True):
        for policy, rs in series.items():
            name, colour = POLICY_NAMES.get(policy, policy), COLOURS.get(policy, "black")
            _ours(ax, rs, x, metric, f"{name} (ours)", colour)
            _published(ax, curves.get(policy, {}).get(metric, ()), f"{name} (paper)", colour)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(METRICS[metric].label)
        ax.grid(True, alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    return _save(fig, path)


def plot_threshold(records: Sequence[Mapping], path: Path) -> Path:
    """Fig. 5: collision rate, time to cross, braking and waiting time against the TTC threshold."""
    return _grid_of_metrics(records, "threshold", "TTC threshold (s)",
                            ("collision_rate", "time_to_cross", "braking_time", "waiting_time"),
                            {"ttc": records}, {"ttc": paper.THRESHOLD_SWEEP}, path)


def plot_density(records: Sequence[Mapping], path: Path) -> list[Path]:
    """Fig. 7: success rate, time to cross, braking and waiting time against traffic density, every policy run:
    ``path`` for the right turn beside the paper's curves, ``NAME-left.png`` beside it for the left turn."""
    paths = []
    for turn, target, curves in (("right", path, paper.DENSITY_SWEEP),
                                 ("left", path.with_name(f"{path.stem}-left{path.suffix}"), {})):
        ours = [r for r in records if r.get("turn", "right") == turn]
        series = {p: [r for r in ours if r["policy"] == p] for p in POLICY_NAMES}
        series = {p: rs for p, rs in series.items() if rs}
        if series:
            paths.append(_grid_of_metrics(ours, "density", f"traffic density (vehicles/s), {turn} turn",
                                          ("success_rate", "time_to_cross", "braking_time", "waiting_time"),
                                          series, curves, target))
    return paths


def plot_tradeoff(records: Sequence[Mapping], path: Path) -> Path:
    """Fig. 6: collision rate against time to cross, one point per TTC threshold / POMCP action cost."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for policy, swept in (("ttc", "threshold"), ("pomcp", "action_cost")):
        summary = summarize([r for r in records if r["policy"] == policy], (swept,),
                            ("time_to_cross", "collision_rate"))
        points = sorted((e["time_to_cross"].value, e["collision_rate"].value) for e in summary.values())
        if points:
            ax.plot(*zip(*points, strict=True), marker=".", color=COLOURS[policy],
                    label=f"{POLICY_NAMES[policy]} (ours)")
    _published(ax, paper.tradeoff_ttc(), "TTC (paper)", COLOURS["ttc"])
    _published(ax, sorted(paper.TRADEOFF_POMCP), "POMCP (paper)", COLOURS["pomcp"])
    ax.set_xlabel(METRICS["time_to_cross"].label)
    ax.set_ylabel(METRICS["collision_rate"].label)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_tables(records: Sequence[Mapping], path: Path) -> Path:
    """Tables II and III as bars: each metric per policy and turn, ours with its interval, the paper's as a tick
    (where the paper has the policy)."""
    plt = pyplot()
    metrics = paper.METRICS
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.4 * len(metrics), 3.6))
    summary = summarize(records, ("turn", "policy"), metrics)
    groups = [(turn, policy) for turn in ("right", "left") for policy in POLICY_NAMES
              if (turn, policy) in summary or policy in paper.TABLES[turn]]
    for ax, metric in zip(axes, metrics, strict=True):
        for i, key in enumerate(groups):
            if key in summary:
                e = summary[key][metric]
                ax.bar(i, e.value, color=COLOURS[key[1]], alpha=0.7,
                       yerr=[[e.value - e.low], [e.high - e.value]], capsize=2)
            published = paper.TABLES[key[0]].get(key[1])
            if published is not None:
                ax.plot([i - 0.4, i + 0.4], [published[metric]] * 2, color="black", **PAPER_STYLE)
        ax.set_xticks(range(len(groups)), [f"{t[0].upper()} {POLICY_NAMES[p]}" for t, p in groups],
                      rotation=60, ha="right", rotation_mode="anchor", fontsize=7)
        ax.set_title(METRICS[metric].label, fontsize=9)
    return _save(fig, path)


def plot_fidelity(records: Sequence[Mapping], path: Path) -> Path:
    """Mean position-prediction error (m) against the horizon (s), with the paper's 2.15 m at 2.5 s."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for (ego,), rs in sorted(group(records, ("ego",)).items()):
        rows = fidelity_summary(rs)
        ax.plot([r[1] for r in rows], [r[2] for r in rows], marker=".", label=f"ours, ego {ego}")
    published = paper.PREDICTION_ERROR
    ax.plot([published["horizon_s"]], [published["mean_position_error_m"]], "o", color="tab:orange",
            label="paper (10 steps)")
    ax.set_xlabel("prediction horizon (s)")
    ax.set_ylabel("mean position error (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


PLOTS = {"tables": plot_tables, "threshold": plot_threshold, "tradeoff": plot_tradeoff, "density": plot_density,
         "fidelity": plot_fidelity}


def plot_experiment(experiment, records: Sequence[Mapping], out: Path) -> list[Path]:
    """The experiment's figures: ``out/NAME.png`` (density: and ``out/density-left.png``); none without records."""
    if not records:
        return []
    if experiment.name not in PLOTS:
        return []  # the occlusion experiment: its table is the report
    figures = PLOTS[experiment.name](records, Path(out) / f"{experiment.name}.png")
    return figures if isinstance(figures, list) else [figures]
