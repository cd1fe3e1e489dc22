"""The old import paths of the mission files and the RotorPy adapter still work, and warn."""

from __future__ import annotations

import importlib
import sys

import pytest

import quadtraj.interop
import quadtraj.io
from quadtraj.io import mission_file, mission_spec


@pytest.mark.parametrize(
    "old, new",
    [
        ("quadtraj.io.mission", (mission_spec, mission_file)),
        ("quadtraj.io.rotorpy_adapter", (quadtraj.interop,)),
    ],
)
def test_an_old_module_warns_and_gives_the_same_objects(old, new):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=old.replace(".", r"\.") + " is deprecated"):
        module = importlib.import_module(old)
    for name in module.__all__:
        homes = [getattr(m, name) for m in new if hasattr(m, name)]
        assert homes and getattr(module, name) is homes[0], name


def test_the_rotorpy_adapter_from_io_warns():
    with pytest.warns(DeprecationWarning, match="quadtraj.interop"):
        cls = quadtraj.io.RotorPyTrajectory
    assert cls is quadtraj.interop.RotorPyTrajectory
    assert "RotorPyTrajectory" not in quadtraj.io.__all__
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        quadtraj.io.nothing  # noqa: B018
