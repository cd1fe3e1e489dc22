"""No module of quadtraj reads another package's underscored name.

An underscored module is private to its package (the directory it sits in); an
underscored name inside a module (a function, a class, a constant, an attribute) is private
to that module. Each module of ``src/quadtraj`` is parsed with :mod:`ast` and every use of
an underscored name is checked against its owner:

- private modules: ``from .pkg._mod import x``, ``from ..pkg import _mod``,
  ``import quadtraj.pkg._mod``: the owner is the package holding ``_mod``;
- private names: ``from .mod import _x``, ``obj._x``, ``getattr(obj, "_x")``: the owner is
  the module (or the modules) defining ``_x`` (a ``def``/``class``, an assignment
  ``self._x = ...``, a ``__slots__`` entry, a module-level name); an attribute defined
  nowhere in the package (a third-party private) is a crossing everywhere.

So a module may use the private modules of its own package (``sim/_setup.py`` from
``sim/single.py``), and its own private names. The package root's shared
internals are open to every module of the package: :mod:`quadtraj._checks` (argument
checks), :mod:`quadtraj._core` (the compiled core), :mod:`quadtraj._json` (strict JSON)
and the CLI's ``quadtraj._cli_*`` helpers; only their public names, though. Dunder names
and the namedtuple API (``_replace``, ``_asdict``, ``_fields``, ``_make``) are not private.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT = "quadtraj"

SHARED_INTERNALS = ("quadtraj._checks", "quadtraj._core", "quadtraj._json")
SHARED_PREFIXES: tuple[str, ...] = ()
NOT_PRIVATE = {"_replace", "_asdict", "_fields", "_make", "_field_defaults"}

# Known crossings, each (module, the private name it reads), with the reason; an entry
# that no longer matches a crossing fails ``test_the_allow_list_is_not_stale``.
ALLOWED: set[tuple[str, str]] = set()


@dataclass(frozen=True)
class Crossing:
    """One use of a private name outside its package."""

    module: str
    line: int
    name: str  # the private module or attribute read

    def __str__(self) -> str:
        return f"{self.module}:{self.line} reads {self.name}"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _package_of(module: str, is_package: bool) -> str:
    return module if is_package else module.rpartition(".")[0]


def _is_private(part: str) -> bool:
    return part.startswith("_") and not part.startswith("__") and part not in NOT_PRIVATE


def _owner_of_module(target: str) -> str | None:
    """The package owning the first private component of ``target``, or None if public."""
    parts = target.split(".")
    for i, part in enumerate(parts):
        if _is_private(part):
            private = ".".join(parts[: i + 1])
            if private in SHARED_INTERNALS or private.startswith(SHARED_PREFIXES):
                continue  # a shared internal: open to the whole package
            return ".".join(parts[:i])
    return None


def _resolve(package: str, level: int, module: str | None) -> str:
    base = package.split(".")
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _defined_private_attributes(tree: ast.AST) -> set[str]:
    """Underscored names a module defines: functions, classes, assignments, slots."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, (ast.AnnAssign, ast.Assign)):
            targets = [node.target] if isinstance(node, ast.AnnAssign) else node.targets
            if any(isinstance(t, ast.Name) and t.id == "__slots__" for t in targets):
                value = node.value
                if isinstance(value, (ast.Tuple, ast.List)):
                    names |= {e.value for e in value.elts if isinstance(e, ast.Constant)}
    return {n for n in names if isinstance(n, str) and _is_private(n)}


def find_crossings(sources: dict[str, tuple[str, bool]]) -> list[Crossing]:
    """The crossings in ``sources``: module name -> (source text, is a package ``__init__``).

    Parameters
    ----------
    sources : dict
        The modules to check, by dotted name, with their source and whether the module is
        a package's ``__init__``.

    Returns
    -------
    list of Crossing
        Every read of an underscored name outside the package that owns it.
    """
    trees = {m: ast.parse(src) for m, (src, _) in sources.items()}
    packages = {m: _package_of(m, is_pkg) for m, (_, is_pkg) in sources.items()}
    owners: dict[str, set[str]] = {}
    for m, tree in trees.items():
        for name in _defined_private_attributes(tree):
            owners.setdefault(name, set()).add(m)
    crossings = []
    for m, tree in trees.items():
        for node in ast.walk(tree):
            crossings += _check_node(m, packages[m], node, owners)
    return sorted(crossings, key=lambda c: (c.module, c.line))


def _check_node(module, package, node, owners) -> list[Crossing]:
    """The crossings of one node: the private module or name read, and its owner."""
    found: list[tuple[str, str]] = []  # (name read, owning package or module)
    if isinstance(node, ast.ImportFrom):
        target = _resolve(package, node.level, node.module) if node.level else node.module or ""
        owner = _owner_of_module(target)
        if owner is not None:
            found.append((target, owner))
        for alias in node.names:
            if _is_private(alias.name) and target.startswith(ROOT):
                # a private submodule (``from ..vehicle import _algebra``: its package
                # owns it) or a private name (``from .pd import _gain``: pd owns it)
                full = f"{target}.{alias.name}"
                if (sub := _owner_of_module(full)) is not None:
                    found.append((full, sub))
    elif isinstance(node, ast.Import):
        for alias in node.names:
            owner = _owner_of_module(alias.name)
            if owner is not None and alias.name.startswith(ROOT):
                found.append((alias.name, owner))
    elif isinstance(node, ast.Attribute) and _is_private(node.attr):
        found += [(node.attr, o) for o in _attribute_owner(node.attr, module, owners)]
    elif (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in {"getattr", "hasattr", "setattr"}
        and len(node.args) >= 2
        and isinstance(node.args[1], ast.Constant)
        and isinstance(node.args[1].value, str)
        and _is_private(node.args[1].value)
    ):
        name = node.args[1].value
        found += [(name, o) for o in _attribute_owner(name, module, owners)]
    line = getattr(node, "lineno", 0)
    return [Crossing(module, line, name) for name, owner in found if owner not in (module, package)]


def _attribute_owner(name: str, module: str, owners: dict[str, set[str]]) -> list[str]:
    """[] when ``module`` defines ``name``, else the modules that do (or '?' if none)."""
    defined = owners.get(name, set())
    if module in defined:
        return []
    return sorted(defined) or ["?"]


def _package_sources() -> dict[str, tuple[str, bool]]:
    return {
        _module_name(path): (path.read_text(encoding="utf-8"), path.name == "__init__.py")
        for path in sorted((SRC / ROOT).rglob("*.py"))
    }


def _allowed(crossing: Crossing) -> bool:
    return (crossing.module, crossing.name) in ALLOWED


def test_no_module_reads_another_packages_private_names():
    crossings = [c for c in find_crossings(_package_sources()) if not _allowed(c)]
    assert not crossings, "private names read outside their package:\n" + "\n".join(
        map(str, crossings)
    )


def test_the_allow_list_is_not_stale():
    found = {(c.module, c.name) for c in find_crossings(_package_sources())}
    assert not ALLOWED - found, f"allowed crossings that no longer occur: {ALLOWED - found}"


def test_the_whole_package_is_scanned():
    sources = _package_sources()
    assert {"quadtraj", "quadtraj.polynomial", "quadtraj.planning.solver"} <= set(sources)
    assert len(sources) > 50


# --- the check itself, on small synthetic packages --------------------------------------

_VEHICLE = {
    "quadtraj.vehicle": ("", True),
    "quadtraj.vehicle._algebra": ("def cross(a, b):\n    return a\n", False),
    "quadtraj.vehicle.flatness": ("from . import _algebra as al\n", False),
}
_POLY = (
    "class PiecewisePolynomial:\n"
    "    __slots__ = ('_breaks',)\n"
    "    @classmethod\n"
    "    def _trusted(cls, b):\n"
    "        return cls()\n"
    "    @property\n"
    "    def _contiguous(self):\n"
    "        return self._breaks\n"
)


@pytest.mark.parametrize(
    ("module", "source", "read"),
    [
        ("quadtraj.planning.limits", "from ..vehicle import _algebra\n", "_algebra"),
        ("quadtraj.control.pd", "from ..vehicle._algebra import cross\n", "_algebra"),
        ("quadtraj.cli", "from .io._common import atomic_path\n", "quadtraj.io._common"),
        ("quadtraj.cli", "import quadtraj.vehicle._algebra\n", "quadtraj.vehicle._algebra"),
        ("quadtraj.control.geometric", "from .pd import _gain\n", "quadtraj.control.pd._gain"),
        ("quadtraj.planning.solver", "P = PiecewisePolynomial._trusted\n", "_trusted"),
        ("quadtraj.references", "P = PiecewisePolynomial._trusted\n", "_trusted"),
        ("quadtraj.vehicle.dynamics", "from .flatness import _helper\n", "_helper"),
        ("quadtraj.planning.sensitivity", "b = traj._contiguous\n", "_contiguous"),
        ("quadtraj.planning.sensitivity", "b = getattr(t, '_breaks')\n", "_breaks"),
        ("quadtraj.sim.single", "x = np._no_such_private\n", "_no_such_private"),
    ],
)
def test_a_crossing_is_found(module, source, read):
    sources = dict(_VEHICLE)
    sources["quadtraj.polynomial"] = (_POLY, False)
    sources["quadtraj.control.pd"] = ("def _gain(k):\n    return k\n", False)
    sources[module] = (source, False)
    crossings = [c for c in find_crossings(sources) if c.module == module]
    assert crossings and any(read in c.name for c in crossings), crossings


@pytest.mark.parametrize(
    ("module", "source"),
    [
        ("quadtraj.vehicle.dynamics", "from . import _algebra as al\nal.cross(1, 2)\n"),
        ("quadtraj.vehicle.dynamics", "from ._algebra import cross\n"),
        ("quadtraj.planning.solver", "from .. import _core\nfrom .._checks import readonly\n"),
        ("quadtraj.cli", "from ._cli_files import load\nfrom ._json import dumps\n"),
        ("quadtraj.sim.single", "r = rec._replace(a=1)\nclass A:\n    __dict__ = {}\n"),
        ("quadtraj.sim.single", "class A:\n    def _run(self):\n        self._run()\n"),
    ],
)
def test_a_permitted_use_is_not_flagged(module, source):
    sources = dict(_VEHICLE)
    sources["quadtraj.polynomial"] = (_POLY, False)
    sources[module] = (source, False)
    assert not [c for c in find_crossings(sources) if c.module == module]
