"""The documentation site builds strictly (a warning fails the build), carries the API reference, and every
```python block of its pages runs: each page's blocks in order, as one script, so a stale snippet fails here."""

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).parent.parent
DOCS = ROOT / "docs"
PAGES_WITH_CODE = sorted([DOCS / "index.md", *(DOCS / "tutorials").glob("*.md")])
FENCE = re.compile(r"^```python\n(.*?)^```\s*$", re.MULTILINE | re.DOTALL)


def python_blocks(page: pathlib.Path) -> list[str]:
    """The ```python blocks of a Markdown page, in order."""
    return FENCE.findall(page.read_text())


def test_docs_build_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert out.returncode == 0, out.stdout + out.stderr
    site = tmp_path / "site"
    gym_page = (site / "api" / "gym" / "index.html").read_text()
    assert "PomdpkitEnv" in gym_page and "FiniteObservations" in gym_page
    assert (site / "tutorials" / "views" / "index.html").exists()
    assert "POMCPSolver" in (site / "api" / "solvers" / "index.html").read_text()
    assert "DiscreteBayesUpdater" in (site / "api" / "updaters" / "index.html").read_text()
    assert "LightDark1D" in (site / "api" / "problems" / "index.html").read_text()
    assert "26 min 48 s" in (site / "benchmarks" / "index.html").read_text()


def test_every_tutorial_has_code_and_is_in_the_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    for page in (DOCS / "tutorials").glob("*.md"):
        assert f"tutorials/{page.name}" in nav, f"{page.name} is not in mkdocs.yml's nav"
    assert sum(bool(python_blocks(p)) for p in PAGES_WITH_CODE) >= 8


def test_the_fence_pattern_finds_blocks_in_order():
    text = "a\n```python\nx = 1\n```\n\n```bash\nls\n```\n```python\nprint(x)\n```\n"
    assert FENCE.findall(text) == ["x = 1\n", "print(x)\n"]


@pytest.mark.parametrize("page", PAGES_WITH_CODE, ids=lambda p: p.stem)
def test_the_python_blocks_of_a_page_run(page, tmp_path):
    blocks = python_blocks(page)
    if not blocks:
        pytest.skip(f"{page.name} has no python block")
    script = tmp_path / f"docs_page_{page.stem.replace('-', '_')}.py"  # not the name of a module it imports
    script.write_text("\n".join(f"# --- block {i + 1} of {page.name}\n{b}" for i, b in enumerate(blocks)))
    # 1800 s: on a fresh clone the T-junction page compiles the planner's numba kernels cold (over 10 min on a
    # loaded 2-core machine); the page itself runs in seconds
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=1800,
                         env={**os.environ, "MPLBACKEND": "Agg"})
    assert out.returncode == 0, f"a python block of docs/{page.relative_to(DOCS)} fails:\n{out.stdout}\n{out.stderr}"
