"""The command line's files: reading any trajectory or mission, naming output formats.

Private to :mod:`quadtraj.cli` (which prints; this module does not): a path is
classified by its suffix and content (:func:`load_any_trajectory`), a mission is read
and checked whole (:func:`load_checked_mission`), and an export's format follows
``--format`` or the output's suffix (:func:`export_format`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .errors import InvalidInputError
from .io._common import load_json, load_yaml, read_text
from .io.crazyflie import MAX_PIECES
from .io.crazyflie_compressed import MAX_COMPRESSED_PIECES
from .io.formats import FORMATS, read_as
from .io.mission import Mission, load_mission
from .io.trajectory_json import FORMAT_NAME, read_trajectory
from .missions import PlannedMission, check_mission, plan_mission
from .polynomial import PiecewisePolynomial

__all__ = [
    "UPLOAD_FORMATS",
    "LoadedTrajectory",
    "export_format",
    "load_any_trajectory",
    "load_checked_mission",
    "output_size",
    "parse_document",
]


def load_checked_mission(path, args=None) -> Mission:
    """A mission file, read and checked whole (vehicle and controller included).

    ``--yaw-policy``, when given, replaces the mission's yaw policy.
    """
    mission = check_mission(load_mission(path))
    policy = getattr(args, "yaw_policy", None)
    if policy is not None:
        mission = dataclasses.replace(mission, yaw_policy=policy.replace("-", "_"))
    return mission


@dataclasses.dataclass(frozen=True)
class LoadedTrajectory:
    """A trajectory read from a file, and the mission it was planned from (if any)."""

    trajectory: PiecewisePolynomial
    kind: str
    mission: Mission | None = None
    planned: PlannedMission | None = None


def load_any_trajectory(path: Path, args=None) -> LoadedTrajectory:
    """A trajectory file of any readable format, or a mission planned on the fly."""
    if path.is_dir() and (path / "metadata.yaml").is_file():  # a rosbag2 folder
        return LoadedTrajectory(read_as(path, "rosbag2"), "rosbag2")
    if not path.exists():
        raise InvalidInputError(f"trajectory file not found: {str(path)!r}")
    if not path.is_file():
        raise InvalidInputError(
            f"trajectory path {str(path)!r} is not a regular file (a folder other than a "
            "rosbag2 bag, a FIFO or a device is refused)"
        )
    suffix = path.suffix.lower()
    if suffix == ".bin":
        return LoadedTrajectory(read_as(path, "poly4d"), "poly4d")
    if suffix == ".cbin":
        return LoadedTrajectory(read_as(path, "crazyflie-compressed"), "crazyflie-compressed")
    if suffix not in (".yaml", ".yml", ".json", ".csv"):
        raise InvalidInputError(
            f"{path}: unknown file type {suffix!r}; expected .json, .yaml, .yml, .csv, .bin "
            "or .cbin"
        )
    text = read_text(path, "trajectory")
    if suffix == ".csv":
        if text.lstrip().lower().startswith("duration"):
            return LoadedTrajectory(read_as(path, "crazyflie-csv"), "crazyflie-csv")
    else:
        data = parse_document(text, path)
        if isinstance(data, dict) and data.get("format") == FORMAT_NAME:
            return LoadedTrajectory(read_trajectory(path), "json")
        if isinstance(data, dict) and "segments" in data and "waypoints" not in data:
            kind = "ros-json" if "header" in data else "mav-yaml"
            return LoadedTrajectory(read_as(path, kind), kind)
    mission = load_checked_mission(path, args)
    planned = plan_mission(mission)
    return LoadedTrajectory(planned.trajectory, "mission", mission, planned)


def parse_document(text: str, path: Path):
    """A JSON or YAML document (by the suffix), read with the bounded, strict loaders."""
    if path.suffix.lower() == ".json":
        return load_json(text, str(path))
    return load_yaml(text, str(path))


def export_format(fmt_name: str | None, output: str):
    """The export format: ``--format``, or the only one with the output's suffix.

    A suffix that does not match the given format is refused (``-o x.csv --format
    json`` would write JSON into a ``.csv``).
    """
    suffix = Path(output).suffix.lower()
    suffix = ".yaml" if suffix == ".yml" else suffix
    if fmt_name is None:
        matches = [f.name for f in FORMATS.values() if f.suffix == suffix]
        if len(matches) != 1:
            raise InvalidInputError(
                f"--format: not given, and the suffix {suffix or '(none)'!r} of -o "
                f"{output!r} " + (f"fits {' and '.join(matches)}; choose one" if matches else
                                  f"fits no format ({', '.join(FORMATS)})"))  # fmt: skip
        return FORMATS[matches[0]]
    fmt = FORMATS[fmt_name]
    if suffix != fmt.suffix:
        raise InvalidInputError(
            f"-o/--output: {output!r} does not end in {fmt.suffix!r}, the suffix of format "
            f"{fmt.name!r}; rename the output or choose another --format"
        )
    return fmt


UPLOAD_FORMATS = {"poly4d": MAX_PIECES, "crazyflie-compressed": MAX_COMPRESSED_PIECES}
"""Formats bounded by the Crazyflie's memory, and the pieces per upload of ``--split``."""


def output_size(path: Path) -> int:
    """Bytes of a file, or of the files in a folder (a rosbag2 bag)."""
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size
