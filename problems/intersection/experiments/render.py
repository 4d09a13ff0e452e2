"""Render an exported episode (``sumo/export.py`` format) as an animated GIF (a PNG strip if no GIF writer).

Each frame shows the roads and the ego's path, the buildings (dark grey) and the sight lines past their corners
from the ego's sensor (dashed: beyond them the road is hidden), the other cars (true footprints, grey), the ego
(red), the belief (one cross per tracked car at its IMM mean position, labelled with the CA mode probability; a
phantom, a car the ego cannot see yet, as an orange square) and the action about to be taken. Frames advance at
the decision period, so the GIF plays in real time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..geometry import footprint
from .plots import pyplot

ACTION_NAMES = {2.0: "accelerate", 0.0: "maintain speed", -2.0: "brake", -4.0: "brake hard"}
VIEW = (-50.0, 50.0, -28.0, 16.0)  # x min, x max, y min, y max (m)
STRIP_FRAMES = 8


def belief_frames(beliefs: Sequence[Any]) -> list[dict]:
    """Per frame ``{car id: {"mean": [x, vx, ax, y, vy, ay], "modes": [p_CV, p_CA], "cov": [xx, xy, xy, yy]}}``
    from the T-junction beliefs of a History (the export's optional ``beliefs``): the moment-matched mean (m,
    m/s, m/s^2), the mode probabilities and the (2, 2) covariance of the position (x, y) in m^2, row by row; a
    phantom's entry also has ``"phantom": True``."""
    frames = []
    for belief in beliefs:
        means, covariances = belief.tracks.combined()
        modes = belief.mode_probabilities
        position = covariances[:, [0, 3]][:, :, [0, 3]]
        phantoms = belief.phantoms
        frames.append({str(i): {"mean": means[k], "modes": modes[k], "cov": position[k],
                                **({"phantom": True} if phantoms[k] else {})} for k, i in enumerate(belief.ids)})
    return frames


def sight_lines(data: Mapping[str, Any], frame: int) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The sight lines of ``frame``: from the ego's sensor (its front bumper) past each building's corner nearest
    the junction, to the top of the view; none for a building whose corner the sensor is already beyond."""
    ego, half = data["ego"], data["geometry"]["car_length"] / 2
    theta = ego["theta"][frame]
    sx, sy = ego["x"][frame] + half * np.sin(theta), ego["y"][frame] + half * np.cos(theta)
    lines = []
    for building in data.get("buildings", []):
        cx, cy = min(building, key=lambda p: np.hypot(*p))
        if cy > sy:
            t = (VIEW[3] - sy) / (cy - sy)
            lines.append(((sx, sy), (sx + t * (cx - sx), VIEW[3])))
    return lines


def _draw_roads(ax, data: Mapping[str, Any]) -> None:
    g = data["geometry"]
    lane, half = g["lane_width"], g["junction_half"]
    x0, x1, y0, y1 = VIEW
    ax.add_patch(pyplot().Rectangle((x0, -lane), x1 - x0, 2 * lane, color="0.85", zorder=0))
    ax.add_patch(pyplot().Rectangle((-lane, y0), 2 * lane, -lane - y0, color="0.85", zorder=0))
    ax.plot([x0, -lane], [0, 0], [lane, x1], [0, 0], color="gold", linestyle="--", linewidth=1, zorder=1)
    ax.plot([0, 0], [y0, -lane], color="gold", linestyle="--", linewidth=1, zorder=1)
    ax.plot([-lane, lane], [-half, -half], color="white", linewidth=2, zorder=1)  # the stop line
    path = np.asarray(data["ego_path"])
    ax.plot(path[:, 0], path[:, 1], color="tab:red", linestyle=":", linewidth=1, zorder=1)
    for building in data.get("buildings", []):
        ax.add_patch(pyplot().Polygon(np.asarray(building), color="0.3", zorder=1))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _car_states(data: Mapping[str, Any], frame: int) -> list[tuple[str, float, float, float]]:
    cars = []
    for car_id, track in data["cars"].items():
        frames = track["frames"]
        k = int(np.searchsorted(frames, frame))
        if k < len(frames) and frames[k] == frame:
            cars.append((car_id, track["x"][k], track["y"][k], track["theta"][k]))
    return cars


def draw_frame(ax, data: Mapping[str, Any], frame: int) -> list:
    """Draw ``frame``'s cars, beliefs and caption on ``ax`` (roads drawn separately); returns the artists to
    remove before the next frame."""
    plt = pyplot()
    g = data["geometry"]
    size = (g["car_length"], g["car_width"])
    artists = []
    for _, x, y, theta in _car_states(data, frame):
        artists.append(ax.add_patch(plt.Polygon(footprint(x, y, theta, *size), color="0.45", zorder=2)))
    ego = data["ego"]
    artists.append(ax.add_patch(plt.Polygon(footprint(ego["x"][frame], ego["y"][frame], ego["theta"][frame],
                                                      *size), color="tab:red", zorder=3)))
    for (sx, sy), (ex, ey) in sight_lines(data, frame):
        artists.append(ax.plot([sx, ex], [sy, ey], color="tab:orange", linestyle="--", linewidth=1, zorder=2)[0])
    beliefs = data.get("beliefs")
    if beliefs:
        for track in beliefs[frame].values():
            if "mean" not in track:
                continue
            mx, my = track["mean"][0], track["mean"][3]
            if track.get("phantom"):
                artists.append(ax.plot(mx, my, "s", color="tab:orange", fillstyle="none", markersize=7, zorder=4)[0])
                continue
            artists.append(ax.plot(mx, my, "x", color="tab:blue", markersize=6, zorder=4)[0])
            if "modes" in track and VIEW[0] < mx < VIEW[1]:
                artists.append(ax.text(mx, my + 2.0, f"CA {track['modes'][-1]:.2f}", fontsize=6, ha="center",
                                       color="tab:blue", zorder=4))
    actions = data["actions"]
    if frame < len(actions):
        a = actions[frame]
        caption = f"t = {data['time'][frame]:5.2f} s   v = {ego['v'][frame]:5.2f} m/s   action {a:+.0f} m/s²"
        caption += f" ({ACTION_NAMES.get(float(a), '?')})"
    else:
        outcome = data.get("metrics", {})
        result = "collision" if outcome.get("collision") else "crossed" if outcome.get("success") else "timeout"
        caption = f"t = {data['time'][frame]:5.2f} s   {result}"
    ax.set_title(caption, fontsize=9, loc="left")  # replaced, not added, on every frame
    return artists


def render_episode(data: Mapping[str, Any], path: str | Path, every: int = 1) -> Path:
    """Write the episode as an animated GIF at ``path`` (every ``every``-th frame); without pillow, a PNG strip
    of a few frames at ``path`` with the suffix ``.png``. Returns the path written."""
    plt = pyplot()
    path = Path(path)
    frames = list(range(0, len(data["time"]), max(1, every)))
    if frames[-1] != len(data["time"]) - 1:
        frames.append(len(data["time"]) - 1)
    from matplotlib.animation import FuncAnimation, PillowWriter

    if not PillowWriter.isAvailable():  # pillow missing (matplotlib installed without it)
        return _render_strip(data, path.with_suffix(".png"), frames)
    fig, ax = plt.subplots(figsize=(8, 3.9))
    _draw_roads(ax, data)
    fig.tight_layout()
    drawn: list = []

    def update(frame: int) -> list:
        for artist in drawn:
            artist.remove()
        drawn[:] = draw_frame(ax, data, frame)
        return drawn

    animation = FuncAnimation(fig, update, frames=frames, blit=False)
    animation.save(path, writer=PillowWriter(fps=max(1, round(1 / (data["dt"] * max(1, every))))))
    plt.close(fig)
    return path


def _render_strip(data: Mapping[str, Any], path: Path, frames: Sequence[int]) -> Path:
    plt = pyplot()
    chosen = [frames[round(i)] for i in np.linspace(0, len(frames) - 1, min(STRIP_FRAMES, len(frames)))]
    fig, axes = plt.subplots(len(chosen), 1, figsize=(8, 3.2 * len(chosen)), squeeze=False)
    for ax, frame in zip(axes[:, 0], chosen, strict=True):
        _draw_roads(ax, data)
        draw_frame(ax, data, frame)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
