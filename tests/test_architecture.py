"""The package's shape: no import cycles, project imports at module level, modules of one job.

Every module's imports are parsed (module level and inside functions; ``if TYPE_CHECKING:``
blocks are skipped, they never run), resolved to the project's modules, and the graph is
searched for cycles with Tarjan's algorithm. The checks are tested on a small graph with a
known cycle, so that a broken parser cannot pass them by finding nothing.
"""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
# Where the installed package's modules live: arplace_drake/ and the mapped systems/ folder.
SOURCES = {"arplace_drake": ROOT / "arplace_drake", "arplace_drake.systems": ROOT / "systems"}
# Function-local imports of project modules are allowed only here, and why.
LOCAL_IMPORTS_ALLOWED = {
    # The command modules import the library inside each command: pydrake, scikit-learn and
    # matplotlib take seconds to import, and `arplace --help` should not wait for them.
    "arplace_drake.cli",
    # The examples are programs too, and keep their imports next to the code a user copies.
    "arplace_drake.examples",
}
MAX_LINES = 400


def _modules() -> dict:
    """Module name -> source path of every project module."""
    out = {}
    for package, folder in SOURCES.items():
        for path in sorted(folder.rglob("*.py")):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            if package == "arplace_drake" and parts and parts[0] == "systems":
                continue
            out[".".join([package, *parts])] = path
    return out


def _is_type_checking(node) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports_of(source: str, module: str, is_package: bool, known: set) -> list[tuple[str, bool]]:
    """(imported project module, imported inside a function) of a module's source."""
    tree = ast.parse(source)
    found = []

    def resolve(name: str) -> str | None:
        while name and name not in known:
            name = name.rpartition(".")[0]
        return name or None

    def visit(node, in_function: bool):
        if _is_type_checking(node):
            return
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            in_function = True
        if isinstance(node, ast.Import):
            for a in node.names:
                target = resolve(a.name)
                if target:
                    found.append((target, in_function))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.split(".") if is_package else module.split(".")[:-1]
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            for a in node.names:
                target = resolve(f"{base}.{a.name}") if f"{base}.{a.name}" in known else resolve(base)
                if target:
                    found.append((target, in_function))
        for child in ast.iter_child_nodes(node):
            visit(child, in_function)

    visit(tree, False)
    return [(t, f) for t, f in found if t != module]


def graph() -> tuple[dict, dict]:
    """(module -> set of modules it imports, module -> its function-local project imports)."""
    mods = _modules()
    known = set(mods)
    edges, local = {}, {}
    for name, path in mods.items():
        found = imports_of(path.read_text(), name, path.name == "__init__.py", known)
        edges[name] = {t for t, _ in found}
        local[name] = sorted({t for t, inside in found if inside})
    return edges, local


def cycles(edges: dict) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), or a module importing itself."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in edges.get(v, ()):
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            strong(v)
    return out


def test_the_checks_find_a_known_cycle_and_a_local_import():
    known = {"p", "p.a", "p.b", "p.c"}
    a = imports_of("from p import b\nimport p.c\n", "p.a", False, known)
    b = imports_of("def f():\n    from p.a import x\n", "p.b", False, known)
    c = imports_of("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from p import a\n", "p.c", False, known)
    assert a == [("p.b", False), ("p.c", False)] and b == [("p.a", True)] and c == []
    assert imports_of("from . import b\nfrom .c import y\n", "p.a", False, known) == [("p.b", False), ("p.c", False)]
    edges = {"p.a": {"p.b", "p.c"}, "p.b": {"p.a"}, "p.c": set()}
    assert cycles(edges) == [["p.a", "p.b"]]
    assert cycles({"p.a": {"p.b"}, "p.b": set()}) == []


def test_the_real_graph_is_read():
    edges, _ = graph()
    assert len(edges) > 40
    assert "arplace_drake.frames" in edges["arplace_drake.trials.runner"]
    assert "arplace_drake.probability_map" in edges["arplace_drake.systems.arplace_system"]


def test_no_import_cycles():
    edges, _ = graph()
    assert cycles(edges) == []


def test_the_bottom_modules_import_no_project_module_above_them():
    edges, _ = graph()
    bottom = {
        "arplace_drake.errors",
        "arplace_drake.config",
        "arplace_drake.table",
        "arplace_drake.yaml_io",
        "arplace_drake.frames",
        "arplace_drake.grid",
        "arplace_drake.files",
        "arplace_drake.progress",
    }
    for m in bottom:
        assert edges[m] <= bottom, (m, edges[m] - bottom)


def test_function_local_project_imports_only_where_allowed():
    _, local = graph()
    offenders = {
        m: imps
        for m, imps in local.items()
        if imps and not any(m == a or m.startswith(a + ".") for a in LOCAL_IMPORTS_ALLOWED)
    }
    assert offenders == {}


@pytest.mark.parametrize("name, path", sorted(_modules().items()))
def test_no_library_module_over_400_lines(name, path):
    assert len(path.read_text().splitlines()) <= MAX_LINES, name


def test_no_package_hides_a_submodule_behind_a_name_it_exports():
    """``from pkg import x`` must mean one thing: a function named like a submodule shadows it."""
    import importlib

    mods = _modules()
    for name, path in mods.items():
        if path.name != "__init__.py":
            continue
        package = importlib.import_module(name)
        for sub in (m for m in mods if m.rpartition(".")[0] == name):
            attr = getattr(package, sub.rpartition(".")[2], None)
            assert attr is None or getattr(attr, "__name__", None) == sub, (name, sub, attr)


def test_every_package_and_model_folder_is_in_the_wheel():
    """pyproject's package list names every package folder, its package data every model file kind."""
    import tomllib

    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = set(conf["packages"])
    found = {
        "arplace_drake." + ".".join(p.parent.relative_to(ROOT / "arplace_drake").parts)
        for p in (ROOT / "arplace_drake").rglob("__init__.py")
        if p.parent != ROOT / "arplace_drake"
    }
    assert found - {"arplace_drake.models"} <= packages and "arplace_drake" in packages
    models = ROOT / "models"
    files = [p.relative_to(models) for p in models.rglob("*") if p.is_file() and p.suffix != ".py"]

    def shipped(f):
        package = ".".join(("arplace_drake.models", *f.parent.parts))
        return package in packages and any(
            f.name == pat or pathlib.PurePath(f.name).match(pat) for pat in conf["package-data"].get(package, [])
        )

    assert files and all(shipped(f) for f in files), [str(f) for f in files if not shipped(f)]
