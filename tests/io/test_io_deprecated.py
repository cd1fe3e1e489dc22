"""The released name ``quadtraj.io.RotorPyTrajectory`` still works, and warns; the module
paths that were never part of the documented API are gone."""

from __future__ import annotations

import importlib

import pytest

import quadtraj.interop
import quadtraj.io


def test_the_rotorpy_adapter_from_io_warns():
    with pytest.warns(DeprecationWarning, match="quadtraj.interop"):
        cls = quadtraj.io.RotorPyTrajectory
    assert cls is quadtraj.interop.RotorPyTrajectory
    assert "RotorPyTrajectory" not in quadtraj.io.__all__
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        quadtraj.io.nothing  # noqa: B018


@pytest.mark.parametrize("old", ["quadtraj.io.mission", "quadtraj.io.rotorpy_adapter"])
def test_the_old_module_paths_are_gone(old):
    """One name for the mission module: ``quadtraj.io`` (its records in ``mission_spec``,
    files in ``mission_file``) and ``quadtraj.missions`` for what a mission runs."""
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(old)
