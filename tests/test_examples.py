"""Every teaching script in examples/ runs to completion (and asserts its own claims)."""

import pathlib
import subprocess
import sys

import pytest

EXAMPLES = sorted((pathlib.Path(__file__).parent.parent / "examples").glob("*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script):
    # 1800 s: the first example to plan the T-junction may compile its numba kernels cold (see test_docs.py)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, f"{script.name} failed:\n{out.stdout}\n{out.stderr}"
    assert out.stdout.strip(), f"{script.name} printed nothing"
