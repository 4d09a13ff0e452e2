"""Append-only JSON Lines results that survive interruption: one record per finished episode.

A results file ``NAME.jsonl`` holds one JSON object per line, written (and fsync'ed) as each episode finishes.
Every record carries ``cell`` (which table cell or sweep point), ``episode`` (index within the cell), ``seed``,
the episode's parameters and metrics, the full ``config`` of the run, its ``fingerprint`` and the package
``version``. Reopening the file with the same configuration resumes the run:

- finished episodes (``(cell, episode)`` pairs) are kept and not run again;
- an unterminated last line (a write cut short by a crash, even ``kill -9``) is dropped and reported; the
  episode it held is simply run again (a last line that does not even begin like a record is an error instead:
  the file is not a results file);
- a corrupt line anywhere else is an error naming the file and the line;
- records of a different configuration are refused, naming the differing keys, never mixed in;
- a record that contradicts itself is refused with its line number: a ``config`` that does not hash to its
  ``fingerprint`` (an edited line), an ``episode`` that is not an integer >= 0, a record that the run's own
  ``check_record`` rejects (e.g. an episode whose seed is not the one the experiment gives it, or a cell the
  experiment does not have), or two records of one episode with different values (an identical copy is
  dropped and reported). Nothing is repaired silently: the file is left as it was.

The file is locked while open (POSIX ``flock``), so two runs cannot interleave their records.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import attrs
import numpy as np

try:
    import fcntl
except ImportError:  # Windows: no advisory locks; a concurrent second run is then the user's responsibility
    fcntl = None


class ResultsFileError(ValueError):
    """A results file that cannot be resumed: corrupt, locked, or from another configuration."""


_CONFIG_SLOT = "\u0000pomdpkit: the configuration goes here\u0000"
_CONFIG_SLOT_JSON = json.dumps(_CONFIG_SLOT)


def canonical_json(value: Any) -> str:
    """Deterministic compact JSON (sorted keys): equal values give equal text."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True)


def fingerprint(config: Mapping[str, Any]) -> str:
    """A short hash (16 hex digits) of a configuration's canonical JSON."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()[:16]


def plain_config(value: Any) -> Any:
    """A JSON view of a configuration value, to record and compare runs by.

    attrs instances become dicts of their ``init`` fields, mappings dicts (keys as strings), sequences and arrays
    lists, numpy scalars numbers, infinities strings; any other object becomes its class name (its repr may
    hold a memory address, which would make equal configurations differ).
    """
    if attrs.has(type(value)):
        return {f.alias or f.name: plain_config(getattr(value, f.name)) for f in attrs.fields(type(value)) if f.init}
    if isinstance(value, Mapping):
        return {str(k): plain_config(v) for k, v in value.items()}
    if isinstance(value, np.ndarray | list | tuple):
        return [plain_config(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)  # "inf": standard JSON has no infinity
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return type(value).__name__


def differing_keys(a: Mapping[str, Any], b: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Dotted paths of the keys whose values differ between two (nested) mappings, sorted."""
    out = []
    for key in sorted(set(a) | set(b)):
        path = f"{prefix}{key}"
        va, vb = a.get(key, "<missing>"), b.get(key, "<missing>")
        if isinstance(va, Mapping) and isinstance(vb, Mapping):
            out.extend(differing_keys(va, vb, prefix=path + "."))
        elif canonical_json(va) != canonical_json(vb):
            out.append(path)
    return out


def _lookup(config: Mapping[str, Any], dotted: str) -> Any:
    value: Any = config
    for part in dotted.split("."):
        value = value.get(part, "<missing>") if isinstance(value, Mapping) else "<missing>"
    return value


RecordCheck = Callable[[Mapping[str, Any]], "str | None"]
"""A run's own test of a record: the reason it does not belong to the run (e.g. ``"cell x is not a cell of ..."``),
or None when it does."""


class _RecordReader:
    """The checks every record of a results file passes, whoever reads it (see the module docstring)."""

    def __init__(self, path: Path, check_record: RecordCheck | None = None, elsewhere: str = "another --out directory"):
        self.path = path
        self.check_record = check_record
        self.elsewhere = elsewhere
        self.lines: dict[tuple[str, int], tuple[int, str]] = {}  # (cell, episode) -> (line number, canonical JSON)
        self.notes: list[str] = []

    def refuse(self, number: int, problem: str, fix: str | None = None) -> ResultsFileError:
        fix = fix or ("restore or delete that line (its episode will be run again), or move the file away to start "
                      "over")
        return ResultsFileError(f"{self.path}, line {number}: {problem}; {fix}")

    def parse(self, line: bytes, number: int) -> dict:
        """The record on line ``number``, its fields checked (not yet against other lines or the run)."""
        try:
            record = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise self.refuse(number, f"not a JSON record ({error})", "restore or delete that line (its episode "
                              f"will be run again); if this is not a results file, use {self.elsewhere}") from None
        missing = [k for k in ("cell", "episode", "fingerprint", "config") if not isinstance(record, dict)
                   or k not in record]
        if missing:
            raise self.refuse(number, f"not a pomdpkit results record (missing {', '.join(missing)})",
                              f"use {self.elsewhere} or move the file away")
        episode = record["episode"]
        if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
            raise self.refuse(number, f"episode must be an integer >= 0, got {episode!r}")
        if not isinstance(record["cell"], str):
            raise self.refuse(number, f"cell must be a string, got {record['cell']!r}")
        seed = record.get("seed")
        if "seed" in record and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise self.refuse(number, f"seed must be an integer >= 0, got {seed!r}")
        if not isinstance(record["config"], dict) or record["fingerprint"] != fingerprint(record["config"]):
            raise self.refuse(number, f"its config does not match its fingerprint {record['fingerprint']!r}: the "
                              "line was edited after it was written")
        return record

    def admit(self, record: dict, number: int) -> bool:
        """Whether to keep ``record`` (False: an identical copy of an earlier line); refuse a record that the run's
        ``check_record`` rejects or that gives an episode already read different values."""
        if self.check_record is not None:
            reason = self.check_record(record)
            if reason:
                raise self.refuse(number, reason)
        key = (record["cell"], record["episode"])
        text = canonical_json(record)
        if key in self.lines:
            first, first_text = self.lines[key]
            if text == first_text:
                self.notes.append(f"{self.path}, line {number}: a copy of line {first} (episode {key[1]} of "
                                  f"{key[0]}); ignored")
                return False
            keys = differing_keys(json.loads(first_text), record)
            raise self.refuse(number, f"episode {key[1]} of {key[0]} again, with values different from line {first} "
                              f"({', '.join(keys)})", f"keep the right one of lines {first} and {number} and delete "
                              "the other, or delete both to run the episode again")
        self.lines[key] = (number, text)
        return True


class ResultsFile:
    """An open, locked results file for one configuration; use as a context manager.

    ``records`` lists the records in file order (resumed ones first, then those appended); ``notes`` lists what
    was repaired or worth telling the user on opening (e.g. a dropped truncated line). ``check_record(record)``
    (optional) returns why a record does not belong to this run, or None (see :data:`RecordCheck`); a record it
    rejects is refused with its line number, as are records that contradict themselves or each other.
    ``elsewhere`` names the other place to write to in error messages (e.g. ``"another --out file"``).
    """

    def __init__(self, path: str | os.PathLike, config: Mapping[str, Any], version: str,
                 check_record: RecordCheck | None = None, elsewhere: str = "another --out directory"):
        self.path = Path(path)
        self.config = json.loads(canonical_json(dict(config)))  # a plain JSON copy, as it will read back
        self._config_json = canonical_json(self.config)
        self.fingerprint = fingerprint(self.config)
        self.version = version
        self.records: list[dict] = []
        self.notes: list[str] = []
        self._done: set[tuple[str, int]] = set()
        self.elsewhere = elsewhere
        self._reader = _RecordReader(self.path, check_record, elsewhere)
        self._file = _open_for_appending(self.path, elsewhere)
        try:
            self._lock()
            self._load()
        except BaseException:
            self._file.close()
            raise

    # --- reading and repairing ----------------------------------------------------------------------
    def _lock(self) -> None:
        if fcntl is None:
            return
        try:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ResultsFileError(
                f"{self.path} is in use by another run; wait for it to finish or choose {self.elsewhere}"
            ) from None

    def _load(self) -> None:
        self._file.seek(0)
        data = self._file.read()
        lines = data.split(b"\n")
        tail = lines.pop()  # the text after the last newline: b"" when the file ends cleanly
        for number, line in enumerate(lines, start=1):
            if line.strip():
                self._accept(self._reader.parse(line, number), number)
        truncate = None
        if tail.strip():
            number = len(lines) + 1
            try:
                record = self._reader.parse(tail, number)
            except ResultsFileError:
                if not tail.startswith(b'{"'):  # not a record cut short: someone else's file, leave it alone
                    raise
                truncate = len(data) - len(tail)
                self.notes.append(f"{self.path}: dropped a truncated last line ({len(tail)} bytes, line {number}) "
                                  "left by an interrupted run; its episode will be run again")
            else:
                self._accept(record, number)  # complete but for its newline: keep it, finish the line
        elif tail:
            truncate = len(data) - len(tail)
        # Every line is accepted: only now repair the end of the file (a refusal above leaves it as it was).
        if truncate is not None:
            self._file.truncate(truncate)
        elif tail.strip():
            self._write(b"\n")
        self.notes[:0] = self._reader.notes
        if self.records:
            self.notes.append(f"{self.path}: resuming from {len(self.records)} finished episodes")

    def _accept(self, record: dict, number: int) -> None:
        if record["fingerprint"] != self.fingerprint:
            theirs = record["config"]
            keys = differing_keys(theirs, self.config)
            details = "; ".join(f"{k}: file has {_lookup(theirs, k)!r}, this run has {_lookup(self.config, k)!r}"
                                for k in keys) or "the fingerprints differ"
            raise ResultsFileError(
                f"{self.path} holds results of a different configuration (first at line {number}): {details}. "
                f"Use {self.elsewhere}, or delete the file to start over with this configuration"
            )
        if not self._reader.admit(record, number):
            return
        if record.get("version") != self.version:
            note = f"{self.path}: has records written by version {record.get('version')}, this is {self.version}"
            if note not in self.notes:
                self.notes.append(note)
        self._done.add((record["cell"], record["episode"]))
        self.records.append(record)

    # --- writing ------------------------------------------------------------------------------------
    def is_done(self, cell: str, episode: int) -> bool:
        """Whether episode ``episode`` of ``cell`` has a record already."""
        return (cell, int(episode)) in self._done

    def append(self, cell: str, episode: int, seed: int, fields: Mapping[str, Any], sync: bool = True) -> dict:
        """Write one finished episode's record (flushed and fsync'ed before returning) and return it.

        ``fields`` holds the episode's parameters and metrics (JSON values); the reserved keys ``cell``,
        ``episode``, ``seed``, ``config``, ``fingerprint`` and ``version`` are added here. ``sync=False`` leaves
        the record in the operating system's buffers (for many records at once, then :meth:`sync`: an fsync costs
        ~0.5 ms, more than writing a record); a crash before the sync may lose it, and the episode is then run
        again on resuming, as any episode not in the file.
        """
        if self.is_done(cell, episode):
            raise ResultsFileError(f"episode {episode} of {cell} is already in {self.path}")
        reserved = {"cell", "episode", "seed", "config", "fingerprint", "version"} & set(fields)
        if reserved:
            raise ValueError(f"fields may not use the reserved keys {sorted(reserved)}")
        record = {"cell": cell, "episode": int(episode), "seed": int(seed), **fields,
                  "config": _CONFIG_SLOT, "fingerprint": self.fingerprint, "version": self.version}
        short = canonical_json(record)
        # the configuration's JSON is written once per record but serialized once per file, and every record in
        # memory shares its one parsed copy (a run keeps tens of thousands of records)
        line = short.replace(_CONFIG_SLOT_JSON, self._config_json, 1)
        record = {**json.loads(short), "config": self.config}  # exactly what a later resume will read
        self._file.write(line.encode() + b"\n")
        if sync:
            self.sync()
        self._done.add((cell, int(episode)))
        self.records.append(record)
        return record

    def sync(self) -> None:
        """Flush the records written and fsync the file."""
        self._file.flush()
        os.fsync(self._file.fileno())

    def _write(self, data: bytes) -> None:
        self._file.write(data)
        self.sync()

    def close(self) -> None:
        """Close the file and release its lock."""
        self._file.close()  # also releases the lock

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_records(path: str | os.PathLike, check_record: RecordCheck | None = None) -> list[dict]:
    """All complete records of a results file, read only (no lock, no repair, no comparison with a run's
    configuration). A record that contradicts itself, another line or ``check_record`` is refused with its line
    number, as on resuming (see :class:`ResultsFile`); an identical copy of an earlier line is left out."""
    path = Path(path)
    reader = _RecordReader(path, check_record)
    records = []
    with open(path, "rb") as f:
        for number, line in enumerate(f, start=1):
            if not line.endswith(b"\n"):
                break  # an unterminated last line is an interrupted write
            if line.strip():
                record = reader.parse(line, number)
                if reader.admit(record, number):
                    records.append(record)
    return records


def _open_for_appending(path: Path, elsewhere: str):
    """``path`` opened for reading and appending (created with its directory if need be); an unusable location is
    a ResultsFileError naming it and the fix (choosing ``elsewhere``)."""
    directory = path.parent
    fix = f"choose {elsewhere}"
    if path.is_dir():
        raise ResultsFileError(f"cannot write {path}: it is a directory, not a results file; {fix} (a file name, "
                               f"e.g. {path / 'results.jsonl'})")
    for parent in (directory, *directory.parents):
        if parent.exists():
            if not parent.is_dir():
                raise ResultsFileError(f"cannot write {path}: {parent} is a file, not a directory; {fix}")
            break
    try:
        directory.mkdir(parents=True, exist_ok=True)
        return open(path, "a+b")  # noqa: SIM115 - held open (and locked) until close()
    except OSError as error:
        raise ResultsFileError(f"cannot write {path}: {error.strerror or error} ({error.filename or directory}); "
                               f"{fix}, one you may write to") from None


def sorted_records(records: Iterable[dict]) -> list[dict]:
    """Records ordered by (cell, episode): the same list whatever order the workers finished in."""
    return sorted(records, key=lambda r: (r["cell"], r["episode"]))
