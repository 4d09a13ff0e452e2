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
TREES = {"pomdpkit": "pomdpkit", "solvers": "pomdpkit.solvers", "problems": "pomdpkit.problems"}  # package-dir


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


# --- the T-junction in wings -----------------------------------------------------------------------------------
INTERSECTION = ROOT / "problems" / "intersection"
INTERSECTION_PACKAGE = "pomdpkit.problems.intersection"
MAX_LINES = 400
# wing -> the wings it must never import (the shared top-level modules are the root, "")
FORBIDDEN_WINGS = {
    "": ("planning", "policies", "sumo", "experiments"),  # geometry, observation, reward, gym_spaces
    "planning": ("policies", "sumo", "experiments"),
    "policies": ("sumo", "experiments"),
    "sumo": ("planning", "policies", "experiments"),  # the test world knows nothing of the planner's model
}


def module_name(path: pathlib.Path, root: pathlib.Path) -> str:
    """The dotted name of ``path`` inside the package at ``root`` ("" for its ``__init__``)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def run_time_nodes(tree: ast.AST):
    """Every node of ``tree`` (in functions too) except those under ``if TYPE_CHECKING:``, which never run."""
    def type_checking(node: ast.AST) -> bool:
        test = getattr(node, "test", None)
        return isinstance(node, ast.If) and (
            (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
            or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))

    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        if type_checking(node):
            todo.extend(node.orelse)
        else:
            todo.extend(ast.iter_child_nodes(node))


def imports_in(path: pathlib.Path, own: str, modules: set[str]) -> set[str]:
    """The dotted names that ``path`` (module ``own``) imports anywhere in the file (lazy imports in functions
    too): ``from X import n`` imports module ``X.n`` when every such name is one of ``modules``, else ``X`` itself
    (its ``__init__`` when it is a package)."""
    package_of = own if path.name == "__init__.py" else own.rpartition(".")[0]
    found = set()

    def add(base: str, names) -> None:
        targets = [f"{base}.{n}".strip(".") for n in names]
        if names and all(t in modules for t in targets):
            found.update(targets)  # submodules themselves
        else:
            found.add(base)  # through the package or module `base`

    for node in run_time_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            parts = package_of.split(".") if package_of else []
            parts = parts[: len(parts) - (node.level - 1)]
            add(".".join(parts + ([node.module] if node.module else [])), [a.name for a in node.names])
        elif isinstance(node, ast.ImportFrom) and node.module:
            add(node.module, [a.name for a in node.names])
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return found


def internal_imports(path: pathlib.Path, root: pathlib.Path, package: str, modules: set[str]) -> set[str]:
    """The modules of the package at ``root`` that ``path`` imports (:func:`imports_in`), as names from
    :func:`module_name`: ``from . import x`` imports module ``x`` when it is one, else the package's ``__init__``
    (named by the package itself, "")."""
    def full(name: str) -> str:
        return f"{package}.{name}" if name else package

    found = imports_in(path, full(module_name(path, root)), {full(m) for m in modules})
    return {t[len(package):].strip(".") for t in found if t == package or t.startswith(package + ".")}


def import_graph(root: pathlib.Path, package: str) -> dict[str, set[str]]:
    """Module -> the package's modules it imports, for every module under ``root``."""
    paths = sorted(root.rglob("*.py"))
    modules = {module_name(p, root) for p in paths}
    return {module_name(p, root): internal_imports(p, root, package, modules) for p in paths}


def project_graph(root: pathlib.Path = ROOT, trees: dict[str, str] = TREES) -> dict[str, set[str]]:
    """Full dotted module name -> the project's modules it imports (lazy imports too), over the folders of
    ``trees`` (folder -> the package it installs as)."""
    paths = {}
    for folder, package in trees.items():
        for path in sorted((root / folder).rglob("*.py")):
            name = module_name(path, root / folder)
            paths[f"{package}.{name}" if name else package] = path
    modules = set(paths)
    return {m: {t for t in imports_in(p, m, modules) if t in modules and t != m} for m, p in paths.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (its modules in order, the first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def wing(module: str) -> str:
    """The wing of a module: its first package ("" for the shared top-level modules)."""
    first, _, rest = module.partition(".")
    return first if rest or (INTERSECTION / first).is_dir() else ""


def test_the_intersection_has_no_import_circle():
    assert find_cycle(import_graph(INTERSECTION, INTERSECTION_PACKAGE)) is None


def test_the_project_has_no_import_circle_not_even_through_lazy_imports():
    cycle = find_cycle(project_graph())
    assert cycle is None, f"import circle (move the shared piece down a layer): {' -> '.join(cycle)}"


def test_inside_the_intersection_imports_go_to_modules_never_through_a_package_init():
    graph = import_graph(INTERSECTION, INTERSECTION_PACKAGE)
    packages = {module_name(p, INTERSECTION) for p in INTERSECTION.rglob("__init__.py")}
    offenders = {m: sorted(targets & packages) for m, targets in graph.items() if targets & packages}
    assert not offenders, f"import the module itself (from .planning.model import TJunction), not: {offenders}"


def test_each_wing_imports_only_what_it_may():
    offenders = {}
    for module, targets in import_graph(INTERSECTION, INTERSECTION_PACKAGE).items():
        if module == "":  # the package's __init__: the users' re-export list, imported by no module inside
            continue
        bad = sorted(t for t in targets if wing(t) in FORBIDDEN_WINGS.get(wing(module), ()))
        if bad:
            offenders[module] = bad
    assert not offenders, f"wings imported against the rules {FORBIDDEN_WINGS}: {offenders}"


def test_every_intersection_file_is_short():
    long = {str(p.relative_to(ROOT)): n for p in INTERSECTION.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"files over {MAX_LINES} lines, split them by concept: {long}"


def write_files(root: pathlib.Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)


def test_the_project_check_sees_lazy_imports_across_trees_but_not_type_checking_ones(tmp_path):
    files = {
        "pomdpkit/__init__.py": "from .core import a\n",
        "pomdpkit/core.py": "import typing\nif typing.TYPE_CHECKING:\n    from .late import T\n",
        "pomdpkit/late.py": "from .core import a\n",
        "solvers/__init__.py": "",
        "solvers/x.py": "from pomdpkit import core\ndef f():\n    from .y import g\n",
        "solvers/y.py": "import pomdpkit.solvers.x\n",
    }
    write_files(tmp_path, files)
    trees = {"pomdpkit": "pomdpkit", "solvers": "pomdpkit.solvers"}
    graph = project_graph(tmp_path, trees)
    assert graph == {"pomdpkit": {"pomdpkit.core"}, "pomdpkit.core": set(), "pomdpkit.late": {"pomdpkit.core"},
                     "pomdpkit.solvers": set(), "pomdpkit.solvers.x": {"pomdpkit.core", "pomdpkit.solvers.y"},
                     "pomdpkit.solvers.y": {"pomdpkit.solvers.x"}}
    assert find_cycle(graph) == ["pomdpkit.solvers.x", "pomdpkit.solvers.y", "pomdpkit.solvers.x"]
    (tmp_path / "solvers/y.py").write_text("")
    assert find_cycle(project_graph(tmp_path, trees)) is None


def test_the_wing_checks_see_circles_and_imports_through_an_init(tmp_path):
    files = {
        "__init__.py": "from .a import x\n",
        "a.py": "def f():\n    from .sub.b import y\n",
        "sub/__init__.py": "",
        "sub/b.py": "from .. import a\nfrom . import c\nfrom pomdpkit.problems.x.sub import c\n",
        "sub/c.py": "from pomdpkit.problems.x import x\nfrom .. import a, x\n",
    }
    write_files(tmp_path, files)
    graph = import_graph(tmp_path, "pomdpkit.problems.x")
    # a name that is not a module (x) is imported through the package's __init__ (""): the lazy import counts
    assert graph == {"": {"a"}, "a": {"sub.b"}, "sub": set(), "sub.b": {"a", "sub.c"}, "sub.c": {""}}
    assert find_cycle(graph) == ["a", "sub.b", "a"]
    graph["sub.b"] = {"sub.c"}
    assert find_cycle(graph) == ["", "a", "sub.b", "sub.c", ""]
    graph["sub.c"] = set()
    assert find_cycle(graph) is None
    assert wing("planning.model") == "planning" and wing("geometry") == ""
