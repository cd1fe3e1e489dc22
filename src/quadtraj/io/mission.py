"""Deprecated: the old home of the mission files; import from :mod:`quadtraj.io`.

The records moved to :mod:`quadtraj.io.mission_spec`, reading and writing to
:mod:`quadtraj.io.mission_file`. Every name this module had still works here, with a
:class:`DeprecationWarning` on import.
"""

from __future__ import annotations

import warnings

from .mission_file import (
    dump_mission,
    load_mission,
    mission_from_dict,
    mission_from_waypoint_csv,
    mission_to_dict,
)
from .mission_spec import (
    LIMIT_KEYS,
    ControllerSpec,
    HoopSpec,
    LimitsSpec,
    Mission,
    MissionError,
    SimulationSpec,
    TimingSpec,
    VehicleSpec,
)

__all__ = [
    "LIMIT_KEYS",
    "ControllerSpec",
    "HoopSpec",
    "LimitsSpec",
    "Mission",
    "MissionError",
    "SimulationSpec",
    "TimingSpec",
    "VehicleSpec",
    "dump_mission",
    "load_mission",
    "mission_from_dict",
    "mission_from_waypoint_csv",
    "mission_to_dict",
]

warnings.warn(
    "quadtraj.io.mission is deprecated: import the records from quadtraj.io.mission_spec and "
    "load_mission, dump_mission, ... from quadtraj.io (or quadtraj.io.mission_file)",
    DeprecationWarning,
    stacklevel=2,
)
