"""Every public callable documents its parameters (numpydoc's validation).

Over ``quadtraj.__all__`` and each public subpackage's ``__all__`` (what users call):
the functions, and the classes (whose docstring documents the
constructor's parameters). The checks are numpydoc's PR01 (a parameter of the signature
is not documented), PR02 (a documented parameter is not in the signature) and GL08
(no docstring at all). A record (a dataclass users read more than they build) may
document its constructor's parameters as its ``Attributes``: the fields are both.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import warnings
from pathlib import Path

import pytest

import quadtraj

validate = pytest.importorskip("numpydoc.validate", reason="numpydoc (the test extra) is absent")
docscrape = pytest.importorskip("numpydoc.docscrape")

CHECKS = {"PR01", "PR02", "GL08"}

# Other rooms' public callables whose docstrings still miss a section (an entry that is
# no longer needed warns).
PENDING: set[str] = set()  # public names whose docstrings are not complete yet


SUBPACKAGES = sorted(
    p.name
    for p in Path(quadtraj.__file__).parent.iterdir()
    if (p / "__init__.py").exists() and not p.name.startswith("_")
)


def _public_callables() -> list[str]:
    """Qualified names: ``quadtraj.X`` for the top level, else ``quadtraj.<sub>.X``."""
    names, seen = [], set()
    for module in ["quadtraj"] + [f"quadtraj.{s}" for s in SUBPACKAGES]:
        mod = importlib.import_module(module)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isclass(obj) and issubclass(obj, Exception):
                continue  # the exceptions take a message, documented by the hierarchy
            if inspect.isclass(obj) and getattr(obj, "_is_protocol", False):
                continue  # a protocol is not constructed
            if inspect.isfunction(obj) or inspect.isclass(obj):
                names.append(f"{module}.{name}")
    return names


PUBLIC = _public_callables()


def test_the_public_callables_are_found():
    assert {"quadtraj.plan", "quadtraj.PiecewisePolynomial", "quadtraj.Hoop"} <= set(PUBLIC)
    assert {"quadtraj.io.write_crazyflie_csv", "quadtraj.plotting.plot_course"} <= set(PUBLIC)
    assert "quadtraj.CRAZYFLIE_2" not in PUBLIC and "quadtraj.QuadtrajError" not in PUBLIC


def _names(section) -> set[str]:
    """Parameter names of a docstring section (``a, b : type`` entries count twice)."""
    return {n.strip().lstrip("*") for p in section for n in p.name.split(",") if n.strip()}


def _signature_names(obj) -> set[str]:
    kinds = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    return {p.name for p in inspect.signature(obj).parameters.values() if p.kind not in kinds}


@pytest.mark.parametrize("name", PUBLIC)
def test_parameters_are_documented(name):
    module, _, attr = name.rpartition(".")
    obj = getattr(importlib.import_module(module), attr)
    result = validate.validate(name)
    errors = [(code, message) for code, message in result["errors"] if code in CHECKS]
    if dataclasses.is_dataclass(obj) and errors and {c for c, _ in errors} <= {"PR01"}:
        doc = docscrape.ClassDoc(obj)
        missing = _signature_names(obj) - _names(doc["Parameters"]) - _names(doc["Attributes"])
        errors = [("PR01", f"fields {sorted(missing)} not documented")] if missing else []
    if name in PENDING:
        if not errors:
            warnings.warn(f"{name}: PENDING no longer needed", stacklevel=2)
        return
    assert not errors, f"{name}: " + "; ".join(f"{c}: {m}" for c, m in errors)


def test_the_check_finds_an_undocumented_parameter():
    """The oracle itself: a function with a parameter its docstring omits is flagged."""
    codes = {code for code, _ in validate.validate("tests.test_docstrings._undocumented")["errors"]}
    assert "PR01" in codes and "PR02" in codes


def _undocumented(a, b):
    """Do nothing.

    Parameters
    ----------
    a : int
        Documented.
    c : int
        Not in the signature.
    """
