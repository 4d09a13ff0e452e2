"""Episodes already run: records of other results files that a run takes instead of running them again.

Two experiments often share episodes: a sweep's point that is another experiment's cell (the paper's TTC at
4.5 s is a cell of Tables II-III, a point of the threshold sweep and one of the trade-off's), or a whole sweep
run again inside a larger one. An episode is decided by its seed and by every setting it runs with, whatever
the cell is called or which experiment it belongs to. The caller says what those settings are with an
``identity(config, params)`` function: a string that two cells share exactly when their episodes of one seed are
the same (or None: this cell's episodes are not taken from elsewhere). An :class:`EpisodeStore` indexes the
records of other files by ``(identity, seed)``, and :func:`run_episodes
<pomdpkit.experiment.runner.run_episodes>` copies the metrics of a match into the run's own file instead of
running the episode.

Only records written by the same package version are taken (the version is what a record says about the code
that ran it); a record of any other version is left where it is and its episode is run.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from .results import read_records
from .runner import EpisodeTask

Identity = Callable[[Mapping[str, Any], Mapping[str, Any]], "str | None"]
"""``identity(config, params)``: what decides the episodes of the cell ``params`` under a run's ``config``, as a
string (equal strings: equal episodes for equal seeds), or None when they are not to be shared."""

RESERVED = ("cell", "episode", "seed", "config", "fingerprint", "version")
"""The fields every record has besides its cell's parameters and its metrics."""


def cell_parameters(record: Mapping[str, Any]) -> dict[str, Any]:
    """A record's cell parameters: the fields its ``cell`` name lists (``"policy=ttc,turn=right"``), with the
    record's values of them."""
    names = [part.split("=", 1)[0] for part in record["cell"].split(",") if part]
    return {name: record[name] for name in names if name in record}


def episode_metrics(record: Mapping[str, Any]) -> dict[str, Any]:
    """A record's metrics: every field but the reserved ones and its cell's parameters."""
    params = cell_parameters(record)
    return {k: v for k, v in record.items() if k not in RESERVED and k not in params}


class EpisodeStore:
    """The episodes of other results files, by ``(identity(config, params), seed)``.

    ``version`` is the running package's: records of another version are not taken. ``add`` reads a file (every
    record checked as on resuming: :func:`~pomdpkit.experiment.results.read_records`); ``known(config)`` is
    :func:`~pomdpkit.experiment.runner.run_episodes`' ``known`` for a run of ``config``. ``taken`` counts the
    episodes handed out, by source file.
    """

    def __init__(self, identity: Identity, version: str):
        self.identity = identity
        self.version = version
        self._episodes: dict[tuple[str, int], tuple[dict, Path]] = {}
        self._identities: dict[tuple[str, str], str | None] = {}  # (fingerprint, cell) -> identity
        self.taken: dict[Path, int] = {}

    def __len__(self) -> int:
        return len(self._episodes)

    def add(self, path: str | os.PathLike) -> int:
        """Index the records of the results file ``path``; return how many can be taken (of this version, of a
        cell that has an identity)."""
        path = Path(path)
        count = 0
        for record in read_records(path):
            if record.get("version") != self.version or "seed" not in record:
                continue
            key = (record["fingerprint"], record["cell"])
            if key not in self._identities:
                self._identities[key] = self.identity(record["config"], cell_parameters(record))
            identity = self._identities[key]
            if identity is not None:
                self._episodes.setdefault((identity, record["seed"]), (episode_metrics(record), path))
                count += 1
        return count

    def known(self, config: Mapping[str, Any]) -> Callable[[EpisodeTask], dict | None]:
        """The metrics of a task's episode under a run of ``config``, when stored (else None)."""
        identities: dict[str, str | None] = {}

        def known(task: EpisodeTask) -> dict | None:
            if task.cell not in identities:
                identities[task.cell] = self.identity(config, task.params)
            return self.metrics(identities[task.cell], task.seed)

        return known

    def metrics(self, identity: str | None, seed: int) -> dict | None:
        """The metrics of the stored episode with this identity and seed, or None."""
        found = self._episodes.get((identity, int(seed))) if identity is not None else None
        if found is None:
            return None
        metrics, path = found
        self.taken[path] = self.taken.get(path, 0) + 1
        return dict(metrics)


def results_files(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """The results files named by ``paths``: a ``.jsonl`` file itself, a directory every ``*.jsonl`` in it
    (sorted). A path that does not exist, or a directory with no results file, is a ValueError naming it."""
    files = []
    for path in map(Path, paths):
        if path.is_dir():
            found = sorted(path.glob("*.jsonl"))
            if not found:
                raise ValueError(f"{path} holds no results file (*.jsonl)")
            files.extend(found)
        elif path.is_file():
            files.append(path)
        else:
            raise ValueError(f"{path} does not exist: name a results file (NAME.jsonl) or a directory of them")
    return files
