"""One registry of the trajectory file formats, so an export is a single lookup.

==========================  ========  ====================================================
name                        suffix    what
==========================  ========  ====================================================
``crazyflie-csv``           .csv      uav_trajectories polynomial CSV (cflib, Crazyswarm)
``poly4d``                  .bin      raw bytes of a Crazyflie's trajectory memory
``crazyflie-compressed``    .cbin     the firmware's compressed bytes (Bezier points, mm)
``setpoints-csv``           .csv      sampled setpoints at a rate (ENU or PX4 NED)
``mav-yaml``                .yaml     mav_trajectory_generation segment file
``json``                    .json     quadtraj's own lossless trajectory file
``ros-json``                .json     mav_planning_msgs/PolynomialTrajectory4D as JSON
``rosbag2``                 (folder)  ROS 2 bag: nav_msgs/Path, MultiDOFJointTrajectory
==========================  ========  ====================================================

>>> from quadtraj.io.formats import export_trajectory
>>> export_trajectory(traj, "out.csv", "setpoints-csv", rate_hz=50, frame="NED")  # doctest: +SKIP

Which format a file holds is :func:`detect_format` (by its suffix and, for text files,
its content); which formats an output suffix fits is :func:`formats_for_suffix`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from types import MappingProxyType

from .._checks import describe
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from . import crazyflie, crazyflie_compressed, mav, rosbag, setpoints, trajectory_json
from .files import load_json, load_yaml, read_text

__all__ = ["FORMATS", "export_trajectory", "get_format", "read_as"]


@dataclass(frozen=True)
class TrajectoryFormat:
    """A file format a trajectory can be written in.

    Attributes
    ----------
    name : str
        The registry key (``--format`` on the command line).
    suffix : str
        The usual file suffix.
    description : str
        One line for help texts.
    write : callable
        ``write(trajectory, path, **options)``.
    options : tuple of str
        The keyword options ``write`` accepts.
    read : callable or None
        ``read(path) -> PiecewisePolynomial``, or None when the format cannot be read
        back into a trajectory (sampled setpoints).
    binary : bool
        Whether the file is binary.
    """

    name: str
    suffix: str
    description: str
    write: Callable[..., object]
    options: tuple[str, ...]
    read: Callable[..., PiecewisePolynomial] | None
    binary: bool = False


_CF_OPTIONS = ("yaw_if_missing", "capacity")

FORMATS = MappingProxyType(
    {
        f.name: f
        for f in (
            TrajectoryFormat(
                "crazyflie-csv",
                ".csv",
                "Crazyflie polynomial CSV (uav_trajectories layout)",
                crazyflie.write_crazyflie_csv,
                ("yaw_if_missing",),
                crazyflie.read_crazyflie_csv,
            ),
            TrajectoryFormat(
                "poly4d",
                ".bin",
                "Crazyflie trajectory-memory bytes (cflib Poly4D, float32)",
                crazyflie.write_poly4d,
                _CF_OPTIONS,
                crazyflie.read_poly4d,
                binary=True,
            ),
            TrajectoryFormat(
                "crazyflie-compressed",
                ".cbin",
                "Crazyflie compressed trajectory bytes (Bezier control points, mm, 0.1 deg, ms)",
                crazyflie_compressed.write_compressed,
                _CF_OPTIONS,
                crazyflie_compressed.read_compressed,
                binary=True,
            ),
            TrajectoryFormat(
                "setpoints-csv",
                ".csv",
                "sampled position/velocity/acceleration/yaw setpoints",
                setpoints.write_setpoints_csv,
                ("rate_hz", "frame", "yaw_if_missing", "include_end"),
                None,
            ),
            TrajectoryFormat(
                "mav-yaml",
                ".yaml",
                "mav_trajectory_generation segments YAML",
                mav.write_mav_yaml,
                (),
                mav.read_mav_yaml,
            ),
            TrajectoryFormat(
                "json",
                ".json",
                "quadtraj trajectory JSON (lossless)",
                partial(trajectory_json.write_trajectory, format="json"),
                ("axes", "metadata"),
                trajectory_json.read_trajectory,
            ),
            TrajectoryFormat(
                "ros-json",
                ".json",
                "mav_planning_msgs/PolynomialTrajectory4D as JSON",
                mav.write_ros_json,
                ("frame_id", "stamp"),
                mav.read_ros_json,
            ),
            TrajectoryFormat(
                "rosbag2",
                "",
                "ROS 2 bag (nav_msgs/Path and MultiDOFJointTrajectory, sampled)",
                rosbag.write_rosbag,
                ("rate_hz", "frame_id", "stamp", "yaw_if_missing"),
                rosbag.read_rosbag_polynomial,
                binary=True,
            ),
        )
    }
)
"""Format name -> :class:`TrajectoryFormat` (read-only)."""


def get_format(name: str) -> TrajectoryFormat:
    """The registered format called ``name``, or an error listing the known ones.

    Parameters
    ----------
    name : str
        A key of :data:`FORMATS`.

    Returns
    -------
    TrajectoryFormat
    """
    try:
        return FORMATS[name]
    except (KeyError, TypeError):
        raise InvalidInputError(
            f"`format` must be one of {', '.join(FORMATS)}; got {describe(name)}"
        ) from None


def export_trajectory(trajectory: PiecewisePolynomial, path, format: str, **options) -> None:
    """Write ``trajectory`` to ``path`` in the registered ``format``.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        What to write (positions in metres, yaw in radians, times in seconds).
    path : str or os.PathLike
        The file, written atomically.
    format : str
        A registered format name (the keys of ``quadtraj.io.FORMATS``), such as
        "crazyflie-csv", "poly4d", "mav-yaml", "json" or "rosbag2".
    **options
        Passed to the format's writer; an option it does not accept is an error
        (see :attr:`TrajectoryFormat.options`).
    """
    fmt = get_format(format)
    unknown = sorted(set(options) - set(fmt.options))
    if unknown:
        raise InvalidInputError(
            f"format {describe(fmt.name)} takes the options {list(fmt.options)}; got {unknown}"
        )
    fmt.write(trajectory, path, **options)


def read_as(path, format: str) -> PiecewisePolynomial:
    """Read a trajectory file written in the registered ``format``.

    Parameters
    ----------
    path : path
        The file.
    format : str
        A key of :data:`FORMATS` whose files hold polynomials.

    Returns
    -------
    PiecewisePolynomial
    """
    fmt = get_format(format)
    if fmt.read is None:
        raise InvalidInputError(
            f"format {describe(fmt.name)} holds samples, not polynomials; it cannot be read back "
            "into a trajectory"
        )
    return fmt.read(path)


def formats_for_suffix(suffix: str) -> list[str]:
    """The names of the registered formats whose files end in ``suffix`` (``.yml`` is ``.yaml``).

    Parameters
    ----------
    suffix : str
        A file suffix with its dot, any case (``".csv"``), or ``""`` for none.
    """
    suffix = suffix.lower()
    suffix = ".yaml" if suffix == ".yml" else suffix
    return [f.name for f in FORMATS.values() if f.suffix == suffix]


def load_document(text: str, path) -> object:
    """A JSON (``.json`` suffix) or YAML (any other) document, read with the strict loaders.

    Parameters
    ----------
    text : str
        The file's text.
    path : str or os.PathLike
        The file, for its suffix and the error messages.
    """
    if Path(path).suffix.lower() == ".json":
        return load_json(text, str(path))
    return load_yaml(text, str(path))


_TEXT_SUFFIXES = (".yaml", ".yml", ".json", ".csv")


def detect_format(path) -> str | None:
    """The registered format a trajectory file holds, or None for a mission.

    A rosbag2 folder (with ``metadata.yaml``) is ``rosbag2``; ``.bin`` is ``poly4d`` and
    ``.cbin`` ``crazyflie-compressed``; a ``.csv`` whose first word is ``duration`` is
    ``crazyflie-csv``; a JSON/YAML document is ``json`` when its ``format`` is quadtraj's
    trajectory format, ``ros-json`` or ``mav-yaml`` when it holds ``segments`` (with or
    without a ROS ``header``) and no ``waypoints``. Any other ``.csv``, ``.json``,
    ``.yaml`` or ``.yml`` file is taken for a mission (None).

    Parameters
    ----------
    path : pathlib.Path
        The file or folder.

    Raises
    ------
    InvalidInputError
        When the path does not exist, is not a regular file (nor a rosbag2 folder), or
        has another suffix.
    """
    if path.is_dir() and (path / "metadata.yaml").is_file():
        return "rosbag2"
    if not path.exists():
        raise InvalidInputError(f"trajectory file not found: {str(path)!r}")
    if not path.is_file():
        raise InvalidInputError(
            f"trajectory path {str(path)!r} is not a regular file (a folder other than a "
            "rosbag2 bag, a FIFO or a device is refused)"
        )
    suffix = path.suffix.lower()
    binary = {f.suffix: f.name for f in FORMATS.values() if f.binary and f.suffix}
    if suffix in binary:
        return binary[suffix]
    if suffix not in _TEXT_SUFFIXES:
        raise InvalidInputError(
            f"{path}: unknown file type {describe(suffix)}; expected .json, .yaml, .yml, .csv, .bin "
            "or .cbin"
        )
    text = read_text(path, "trajectory")
    if suffix == ".csv":
        return "crazyflie-csv" if text.lstrip().lower().startswith("duration") else None
    data = load_document(text, path)
    if isinstance(data, dict) and data.get("format") == trajectory_json.FORMAT_NAME:
        return "json"
    if isinstance(data, dict) and "segments" in data and "waypoints" not in data:
        return "ros-json" if "header" in data else "mav-yaml"
    return None
