"""pomdpkit.numba_cache: a package's numba cache files go when a source they may inline changes, and only then."""

from pomdpkit.numba_cache import drop_stale


def test_cache_files_are_dropped_when_a_source_changes_and_kept_otherwise(tmp_path):
    source, cache = tmp_path / "layout.py", tmp_path / "__pycache__"
    cache.mkdir()
    source.write_text("N_PARAMS = 20\n")
    stamp = cache / "sources.sha1"
    assert drop_stale([cache], [source], stamp)  # no stamp yet: whatever is cached is of unknown sources
    (cache / "kernels.step-1.py311.nbi").write_text("index")
    (cache / "kernels.step-1.py311.1.nbc").write_text("code")
    (cache / "kernels.cpython-311.pyc").write_text("bytecode")
    assert not drop_stale([cache], [source], stamp)
    assert len(list(cache.glob("*.nb?"))) == 2
    source.write_text("N_PARAMS = 21\n")
    assert drop_stale([cache], [source], stamp)
    assert not list(cache.glob("*.nb?")) and (cache / "kernels.cpython-311.pyc").exists()
    assert not drop_stale([cache], [source], stamp)
