"""The folders show the architecture: the core imports no solver or problem; solvers and problems import only the
core (never each other)."""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).parent.parent
LAYERS = {
    "pomdpkit": ("pomdpkit.solvers", "pomdpkit.problems"),
    "solvers": ("pomdpkit.problems",),
    "problems": ("pomdpkit.solvers",),
}


def imported_modules(path: pathlib.Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


@pytest.mark.parametrize("folder", sorted(LAYERS))
def test_layer_imports_only_what_it_may(folder):
    forbidden = LAYERS[folder]
    offenders = {}
    for path in (ROOT / folder).rglob("*.py"):
        bad = sorted(m for m in imported_modules(path) if m.startswith(forbidden))
        if bad:
            offenders[str(path.relative_to(ROOT))] = bad
    assert not offenders, f"layering violated (forbidden prefixes {forbidden}): {offenders}"


def test_core_imports_no_optional_library_at_import_time():
    import subprocess
    import sys

    code = ("import sys, pomdpkit, pomdpkit.cli; bad = [m for m in ('libsumo', 'matplotlib', 'numba', 'dask', "
            "'gymnasium', 'pomdpkit.solvers', 'pomdpkit.problems') if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
