"""Every public callable documents its parameters (numpydoc's validation).

Over ``quadtraj.__all__``: the functions, and the classes (whose docstring documents the
constructor's parameters). The checks are numpydoc's PR01 (a parameter of the signature
is not documented), PR02 (a documented parameter is not in the signature) and GL08
(no docstring at all). A record (a dataclass users read more than they build) may
document its constructor's parameters as its ``Attributes``: the fields are both.
"""

from __future__ import annotations

import dataclasses
import inspect

import pytest

import quadtraj

validate = pytest.importorskip("numpydoc.validate", reason="numpydoc (the test extra) is absent")
docscrape = pytest.importorskip("numpydoc.docscrape")

CHECKS = {"PR01", "PR02", "GL08"}


def _public_callables() -> list[str]:
    names = []
    for name in quadtraj.__all__:
        obj = getattr(quadtraj, name)
        if inspect.isclass(obj) and issubclass(obj, Exception):
            continue  # the exceptions take a message, documented by the hierarchy
        if inspect.isclass(obj) and getattr(obj, "_is_protocol", False):
            continue  # a protocol is not constructed
        if inspect.isfunction(obj) or inspect.isclass(obj):
            names.append(name)
    return names


PUBLIC = _public_callables()


def test_the_public_callables_are_found():
    assert {"plan", "PiecewisePolynomial", "simulate", "Hoop"} <= set(PUBLIC)
    assert "CRAZYFLIE_2" not in PUBLIC and "QuadtrajError" not in PUBLIC


def _names(section) -> set[str]:
    """Parameter names of a docstring section (``a, b : type`` entries count twice)."""
    return {n.strip().lstrip("*") for p in section for n in p.name.split(",") if n.strip()}


def _signature_names(obj) -> set[str]:
    kinds = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    return {p.name for p in inspect.signature(obj).parameters.values() if p.kind not in kinds}


@pytest.mark.parametrize("name", PUBLIC)
def test_parameters_are_documented(name):
    obj = getattr(quadtraj, name)
    result = validate.validate(f"quadtraj.{name}")
    errors = [(code, message) for code, message in result["errors"] if code in CHECKS]
    if dataclasses.is_dataclass(obj) and errors and {c for c, _ in errors} <= {"PR01"}:
        doc = docscrape.ClassDoc(obj)
        missing = _signature_names(obj) - _names(doc["Parameters"]) - _names(doc["Attributes"])
        errors = [("PR01", f"fields {sorted(missing)} not documented")] if missing else []
    assert not errors, f"quadtraj.{name}: " + "; ".join(f"{c}: {m}" for c, m in errors)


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
