"""Episode export: the time series of a SUMO episode as a plain dict / JSON file, for plots and rendering.

Format (``"format": "pomdpkit.tjunction.episode"``, ``"version": 1``); lengths: F frames (frame 0 is the
state after ``reset``, frame k the state after the k-th action), so F - 1 actions. Units: m, s, m/s, m/s^2,
radians clockwise from north; positions are car *centres* in the junction frame of ``geometry.py``.

- ``dt`` (s), ``turn``, ``seed``, ``config`` (the environment's configuration), ``geometry`` (its fields),
  ``ego_path``: (m, 2) polyline of the ego's path (its front bumper follows it);
  ``buildings``: the (4, 2) corner lists of the buildings of the configured ``occlusion`` (none: empty);
- ``time``: (F,) episode time of each frame;
- ``ego``: ``{"s", "v", "a", "x", "y", "theta"}``, each (F,): arc length of the front bumper along the path,
  speed, acceleration over the last step, and the centre and heading of its footprint (the rectangle from the
  rear to the front bumper, both on the path; on the turn's arc its heading is the chord's);
- ``actions``: (F-1,) commanded accelerations; ``rewards``: (F-1,);
- ``cars``: ``{id: {"frames", "x", "y", "theta", "v", "a"}}`` the true states of every other car in the
  network; ``frames`` lists the frame indices where the car exists, the other lists align with it;
- ``observed``: (F,) lists of the car ids the ego's sensor reported at each frame;
- ``observations``: (F,) lists of ``[z_x, z_y, theta, z_v]`` rows aligned with ``observed`` (noisy);
- ``beliefs`` (only when given): (F,) of ``{id: {"mean": [...], "modes": [...], "cov": [...]}}``, e.g. the IMM
  mean ``[x, vx, ax, y, vy, ay]``, the mode probabilities and the (2, 2) position covariance ``[xx, xy, yx, yy]``
  (m^2) of each track (any key may be missing), and ``"phantom": true`` for a car the ego cannot see yet;
- ``decisions`` (only when given): (F-1,) of ``{"action": [...], "n": [...], "q": [...]}`` or null: the planner's
  root statistics before each action (the actions it tried, their visit counts and value estimates), null for a
  step whose policy reported none;
- ``metrics``: the episode metrics (see ``metrics.py``), the final step's values.

Floats are rounded to 4 decimals (0.1 mm) to keep files small.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

FORMAT = "pomdpkit.tjunction.episode"
VERSION = 1
DECIMALS = 4


def _rounded(values) -> list:
    return np.round(np.asarray(values, dtype=float), DECIMALS).tolist()


EGO_KEYS = ("s", "v", "a", "x", "y", "theta")
CAR_KEYS = ("x", "y", "theta", "v", "a")


@attrs.define
class EpisodeTrace:
    """The raw frames of one episode as the environment records them (cheap to append, once per step);
    :meth:`to_dict` converts them to the export format."""

    dt: float
    header: dict = attrs.field(factory=dict)  # turn, seed, config, geometry, ego_path
    frames: list = attrs.field(factory=list)
    actions: list = attrs.field(factory=list)
    rewards: list = attrs.field(factory=list)
    metrics: dict = attrs.field(factory=dict)

    @property
    def n_frames(self) -> int:
        return len(self.frames)

    def add_frame(self, time: float, ego: Sequence[float], car_ids: Sequence[str], cars: np.ndarray,
                  observed_ids: Sequence[str], observed: np.ndarray) -> None:
        """Append a frame: ``ego`` = (s, v, a, x, y, theta); ``cars`` (n, 5) rows [x, y, theta, v, a] of
        ``car_ids``; ``observed`` (m, 4) measurement rows of ``observed_ids``."""
        self.frames.append((float(time), tuple(ego), tuple(car_ids), cars, tuple(observed_ids), observed))

    def add_action(self, action: float, reward: float) -> None:
        """Append the action (m/s^2) taken after the last frame and its reward."""
        self.actions.append(float(action))
        self.rewards.append(float(reward))

    def to_dict(self, beliefs: Sequence[Mapping[str, Mapping[str, Any]]] | None = None,
                decisions: Sequence[Mapping[str, Any] | None] | None = None) -> dict:
        """The export dict; ``beliefs`` (optional) has one entry per frame, ``decisions`` (optional) one per
        action (see the module docstring and :func:`decision_frames`)."""
        time = [f[0] for f in self.frames]
        ego = np.array([f[1] for f in self.frames], dtype=float).reshape(-1, len(EGO_KEYS))
        tracks: dict[str, dict[str, list]] = {}
        for index, (_, _, car_ids, cars, _, _) in enumerate(self.frames):
            for car_id, row in zip(car_ids, cars, strict=True):
                track = tracks.setdefault(car_id, {"frames": [], "rows": []})
                track["frames"].append(index)
                track["rows"].append(row)
        cars_out = {}
        for car_id, track in tracks.items():
            rows = np.array(track["rows"], dtype=float)
            cars_out[car_id] = {"frames": track["frames"],
                                **{k: _rounded(rows[:, c]) for c, k in enumerate(CAR_KEYS)}}
        data = {
            "format": FORMAT, "version": VERSION, "dt": self.dt, **self.header,
            "time": _rounded(time),
            "ego": {k: _rounded(ego[:, c]) for c, k in enumerate(EGO_KEYS)},
            "actions": _rounded(self.actions), "rewards": _rounded(self.rewards),
            "cars": cars_out,
            "observed": [list(f[4]) for f in self.frames],
            "observations": [_rounded(f[5]) for f in self.frames],
            "metrics": dict(self.metrics),
        }
        if beliefs is not None:
            data["beliefs"] = _beliefs(beliefs, self.n_frames)
        if decisions is not None:
            if len(decisions) != len(self.actions):
                raise ValueError(f"got {len(decisions)} decisions for {len(self.actions)} actions: give one per action")
            data["decisions"] = [None if d is None else {k: _rounded(d[k]) for k in ("action", "n", "q")}
                                 for d in decisions]
        return data


def decision_frames(action_infos: Sequence[Mapping[str, Any]]) -> list[dict | None]:
    """The export's ``decisions`` from a History's ``action_infos``: per step the planner's root statistics
    (``info["actions"]``: action, visits n, value q), None where the policy reported none (e.g. TTC)."""
    frames: list[dict | None] = []
    for info in action_infos:
        rows = info.get("actions") if isinstance(info, Mapping) else None
        if not rows:
            frames.append(None)
            continue
        frames.append({"action": [float(r["action"]) for r in rows], "n": [int(r["n"]) for r in rows],
                       "q": [float(r["q"]) if np.isfinite(r["q"]) else 0.0 for r in rows]})
    return frames


def _beliefs(beliefs: Sequence[Mapping[str, Mapping[str, Any]]], n_frames: int) -> list:
    if len(beliefs) != n_frames:
        raise ValueError(
            f"got {len(beliefs)} beliefs for {n_frames} frames: give one belief per frame (the initial belief "
            "and one after each step)"
        )
    out = []
    for frame in beliefs:
        tracks = {}
        for car_id, track in frame.items():
            unknown = set(track) - {"mean", "modes", "cov", "phantom"}
            if unknown:
                raise ValueError(f"belief of car {car_id!r} has unknown keys {sorted(unknown)}; use 'mean', 'modes', "
                                 "'cov', 'phantom'")
            tracks[str(car_id)] = {k: bool(v) if k == "phantom" else _rounded(np.asarray(v, dtype=float).reshape(-1))
                                   for k, v in track.items()}
        out.append(tracks)
    return out


def save_episode(data: Mapping[str, Any], path: str | Path) -> Path:
    """Write an export dict (from :meth:`EpisodeTrace.to_dict`) as JSON."""
    path = Path(path)
    path.write_text(json.dumps(data, separators=(",", ":")))
    return path


def load_episode(path: str | Path) -> dict:
    """Read an episode file, checking that it is this format and version."""
    data = json.loads(Path(path).read_text())
    if data.get("format") != FORMAT:
        raise ValueError(f"{path} is not a T-junction episode export (format {data.get('format')!r}, need {FORMAT!r})")
    if data.get("version") != VERSION:
        raise ValueError(f"{path} has export version {data.get('version')}; this pomdpkit reads version {VERSION}")
    return data
