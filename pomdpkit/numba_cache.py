"""numba's disk cache (``@njit(cache=True)``) keys a kernel on the one file that defines it: a kernel that inlines
functions or constants of other files keeps its old machine code after those change, and computes with stale
offsets, silently. :func:`drop_stale` deletes a package's cache files whenever any source it may inline changed."""

from __future__ import annotations

import hashlib
import itertools
import pathlib
from collections.abc import Iterable


def sources_digest(sources: Iterable[pathlib.Path]) -> str:
    """SHA-1 over the names and contents of ``sources`` (in sorted order)."""
    digest = hashlib.sha1()
    for path in sorted(pathlib.Path(p) for p in sources):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def drop_stale(cache_dirs: Iterable[pathlib.Path], sources: Iterable[pathlib.Path], stamp: pathlib.Path) -> bool:
    """Delete numba's cache files (``*.nbi``, ``*.nbc``) in ``cache_dirs`` unless ``stamp`` holds the digest of
    ``sources`` (then write it there). Returns True when it deleted. A directory it cannot write is left alone
    (numba cannot cache there either)."""
    value = sources_digest(sources)
    try:
        if stamp.read_text() == value:
            return False
    except OSError:
        pass
    for directory in cache_dirs:
        for path in itertools.chain(directory.glob("*.nbi"), directory.glob("*.nbc")):
            path.unlink(missing_ok=True)
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(value)
    except OSError:
        pass
    return True
