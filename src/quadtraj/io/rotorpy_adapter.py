"""Deprecated: the RotorPy adapter moved to :mod:`quadtraj.interop.rotorpy`.

It is an adapter, not a file format. ``RotorPyTrajectory`` still imports from here,
with a :class:`DeprecationWarning`.
"""

from __future__ import annotations

import warnings

from ..interop.rotorpy import RotorPyTrajectory

__all__ = ["RotorPyTrajectory"]

warnings.warn(
    "quadtraj.io.rotorpy_adapter is deprecated: import RotorPyTrajectory from quadtraj.interop",
    DeprecationWarning,
    stacklevel=2,
)
