"""Adapters that let other projects' tools fly quadtraj trajectories.

:class:`RotorPyTrajectory` (in :mod:`quadtraj.interop.rotorpy`) gives RotorPy's
simulator the ``update(t)`` flat-output dictionary it expects.
"""

from .rotorpy import RotorPyTrajectory

__all__ = ["RotorPyTrajectory"]
