"""File formats: missions, trajectories and what quadrotors fly."""

from .._checks import describe
from .crazyflie import (
    decode_poly4d,
    encode_poly4d,
    read_crazyflie_csv,
    split_uploads,
    write_crazyflie_csv,
)
from .formats import FORMATS, export_trajectory, get_format, read_as
from .mission_file import dump_mission, load_mission, mission_from_dict
from .mission_spec import Mission, MissionError
from .setpoints import Setpoints, read_setpoints_csv, sample_setpoints, write_setpoints_csv
from .trajectory_json import read_trajectory, write_trajectory

__all__ = [
    "FORMATS",
    "Mission",
    "MissionError",
    "Setpoints",
    "decode_poly4d",
    "dump_mission",
    "encode_poly4d",
    "export_trajectory",
    "get_format",
    "load_mission",
    "mission_from_dict",
    "read_as",
    "read_crazyflie_csv",
    "read_setpoints_csv",
    "read_trajectory",
    "sample_setpoints",
    "split_uploads",
    "write_crazyflie_csv",
    "write_setpoints_csv",
    "write_trajectory",
]


def __getattr__(name: str):
    """``quadtraj.io.RotorPyTrajectory``: deprecated, now ``quadtraj.interop.RotorPyTrajectory``."""
    if name == "RotorPyTrajectory":
        import warnings

        from ..interop.rotorpy import RotorPyTrajectory

        warnings.warn(
            "quadtraj.io.RotorPyTrajectory is deprecated: import it from quadtraj.interop",
            DeprecationWarning,
            stacklevel=2,
        )
        return RotorPyTrajectory
    raise AttributeError(f"module {describe(__name__)} has no attribute {describe(name)}")
