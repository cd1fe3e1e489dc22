"""The package's imports form no cycle, and each io module imports alone."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import quadtraj

SRC = Path(quadtraj.__file__).parent


def _module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(tree: ast.Module):
    """Every import statement, deferred ones inside functions included (a cycle through a
    deferred import is still a cycle of concepts), but not those under TYPE_CHECKING."""
    stack: list[ast.AST] = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            stack.extend(node.orelse)
        else:
            stack.extend(ast.iter_child_nodes(node))


def import_graph(root: Path = SRC) -> dict[str, set[str]]:
    """Module -> the package modules it imports (its own ancestor packages left out)."""
    files = {_module_name(p, root): p for p in root.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in _imports(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = package.split(".")
                if node.level:
                    base = base[: len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                targets = [target] + [f"{target}.{a.name}" for a in node.names]
            # a package's own __init__ is loaded before its modules: no edge up to it
            edges |= {t for t in targets if t in files and not name.startswith(t)}
        graph[name] = edges
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules (first == last), or None."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[node] = 2
        path.pop()
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start)):
            return found
    return None


def tangles(graph: dict[str, set[str]]) -> set[frozenset[str]]:
    """The sets of modules that import each other, directly or round a loop (the strongly
    connected components with more than one module)."""
    reach = {m: _reachable(graph, m) for m in graph}
    return {
        frozenset(m2 for m2 in reach[m] if m in reach[m2]) | {m}
        for m in graph
        if any(m in reach[m2] for m2 in reach[m])
    }


def _reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen: set[str] = set()
    todo = list(graph[start])
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(graph[m])
    return seen


# Deferred imports inside functions that still loop (none left); a new one fails.
KNOWN_TANGLES: set[frozenset[str]] = set()


def test_the_package_has_no_import_cycle():
    graph = import_graph()
    assert "quadtraj.io.mission_parse" in graph and "quadtraj.io.mission_spec" in graph
    assert tangles(graph) == KNOWN_TANGLES
    outside = {m for m in graph if not m.startswith("quadtraj.planning.")}
    mission_io = {m: graph[m] & outside for m in outside}
    assert find_cycle(mission_io) is None, " -> ".join(find_cycle(mission_io) or [])


def test_the_cycle_check_finds_a_cycle(tmp_path):
    pkg = tmp_path / "quadtraj"
    (pkg / "io").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "io" / "__init__.py").write_text("")
    (pkg / "io" / "a.py").write_text("from .b import thing\n")
    (pkg / "io" / "b.py").write_text("def f():\n    from .a import x\n")
    assert find_cycle(import_graph(pkg)) == ["quadtraj.io.a", "quadtraj.io.b", "quadtraj.io.a"]
    assert tangles(import_graph(pkg)) == {frozenset({"quadtraj.io.a", "quadtraj.io.b"})}
    (pkg / "io" / "b.py").write_text("from quadtraj.io import c\n")
    assert find_cycle(import_graph(pkg)) is None
    (pkg / "io" / "b.py").write_text("from quadtraj.io import a\n")
    assert find_cycle(import_graph(pkg)) == ["quadtraj.io.a", "quadtraj.io.b", "quadtraj.io.a"]


@pytest.mark.parametrize(
    "module",
    [
        "quadtraj.io.mission_parse",
        "quadtraj.io.mission_spec",
        "quadtraj.io.mission_file",
        "quadtraj.io.formats",
        "quadtraj.io.files",
        "quadtraj.interop.rotorpy",
    ],
)
def test_each_mission_and_io_module_imports_alone(module):
    code = f"import {module}"
    subprocess.run(
        [sys.executable, "-W", "error::DeprecationWarning", "-c", code], check=True, timeout=120
    )
