"""The package's layers: no module imports one that imports it back (at run time, lazily or not), `core/` imports
neither `profiles/` nor `cli/`, `profiles/` imports no `cli/`, and the version is stated once."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SKIP = {"tests", "bench", ".venv", "build", "dist", ".git", ".ci"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in SKIP or rel.parts[0].endswith(".egg-info"):
            continue
        parts = rel.with_suffix("").parts
        name = ".".join(("robotask", *parts))
        out[name.removesuffix(".__init__")] = path
    return out


def _imports(tree: ast.AST) -> list[tuple[str, list[str]]]:
    """Every robotask import of a module, inside functions too, except those for type checkers only."""
    found: list[tuple[str, list[str]]] = []

    def walk(node: ast.AST) -> None:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            return
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("robotask"):
            found.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            found.extend((a.name, []) for a in node.names if a.name.startswith("robotask"))
        for child in ast.iter_child_nodes(node):
            walk(child)

    walk(tree)
    return found


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        for target, names in _imports(ast.parse(path.read_text())):
            graph[name] |= {t for t in (target, *(f"{target}.{n}" for n in names)) if t in mods and t != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(component)

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_module_imports_one_that_imports_it_back():
    assert _cycles(_graph()) == []


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in ("core", "profiles", "cli") else "robotask"


def test_layers_import_downwards_only():
    order = {"core": 0, "profiles": 1, "cli": 2, "robotask": 3}  # robotask: the package's own __init__
    upward = sorted(
        f"{a} -> {b}"
        for a, targets in _graph().items()
        for b in targets
        if order[_layer(b)] > order[_layer(a)] and _layer(a) != "robotask"
    )
    assert upward == []


def test_the_version_is_the_one_of_pyproject():
    from robotask import __version__

    stated = re.search(r'^version = "([^"]+)"', (ROOT / "pyproject.toml").read_text(), re.M).group(1)
    assert __version__ == stated


def _folder(module: str, mods: dict[str, Path]) -> str:
    """The folder a module's file lies in (a package's __init__ lies in its own folder)."""
    return mods[module].parent.relative_to(ROOT).as_posix() or "."


def test_no_folder_imports_one_that_imports_it_back():
    mods = _modules()
    folders: dict[str, set[str]] = {}
    for a, targets in _graph().items():
        for b in targets:
            fa, fb = _folder(a, mods), _folder(b, mods)
            folders.setdefault(fa, set())
            folders.setdefault(fb, set())
            if fa != fb:
                folders[fa].add(fb)
    assert _cycles(folders) == []
