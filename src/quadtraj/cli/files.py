"""The command line's files: reading any trajectory or mission, naming output formats.

Private to :mod:`quadtraj.cli` (which prints; this module does not): a path is
classified by the format registry (:func:`load_any_trajectory`, with
:func:`quadtraj.io.formats.detect_format`), a mission is read
and checked whole (:func:`load_checked_mission`), and an export's format follows
``--format`` or the output's suffix (:func:`export_format`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .._checks import describe
from ..errors import InvalidInputError
from ..io.crazyflie import MAX_PIECES
from ..io.crazyflie_compressed import MAX_COMPRESSED_PIECES
from ..io.formats import FORMATS, detect_format, formats_for_suffix, load_document, read_as
from ..io.mission_file import load_mission
from ..io.mission_spec import Mission
from ..io.trajectory_json import read_trajectory
from ..missions import PlannedMission, check_mission, plan_mission
from ..polynomial import PiecewisePolynomial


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
    """A trajectory file of any readable format, or a mission planned on the fly.

    The format is :func:`quadtraj.io.formats.detect_format`'s; a file it takes for a
    mission is read, checked and planned.
    """
    kind = detect_format(path)
    if kind == "json":
        return LoadedTrajectory(read_trajectory(path), "json")
    if kind is not None:
        return LoadedTrajectory(read_as(path, kind), kind)
    mission = load_checked_mission(path, args)
    planned = plan_mission(mission)
    return LoadedTrajectory(planned.trajectory, "mission", mission, planned)


def parse_document(text: str, path: Path):
    """A JSON or YAML document (by the suffix): :func:`quadtraj.io.formats.load_document`."""
    return load_document(text, path)


def export_format(fmt_name: str | None, output: str):
    """The export format: ``--format``, or the only one with the output's suffix.

    A suffix that does not match the given format is refused (``-o x.csv --format
    json`` would write JSON into a ``.csv``).
    """
    suffix = Path(output).suffix.lower()
    suffix = ".yaml" if suffix == ".yml" else suffix
    if fmt_name is None:
        matches = formats_for_suffix(suffix)
        if len(matches) != 1:
            raise InvalidInputError(
                f"--format: not given, and the suffix {describe(suffix or '(none)')} of -o "
                f"{output!r} "
                + (
                    f"fits {' and '.join(matches)}; choose one"
                    if matches
                    else f"fits no format ({', '.join(FORMATS)})"
                )
            )
        return FORMATS[matches[0]]
    fmt = FORMATS[fmt_name]
    if suffix != fmt.suffix:
        raise InvalidInputError(
            f"-o/--output: {output!r} does not end in {describe(fmt.suffix)}, the suffix of format "
            f"{describe(fmt.name)}; rename the output or choose another --format"
        )
    return fmt


UPLOAD_FORMATS = {"poly4d": MAX_PIECES, "crazyflie-compressed": MAX_COMPRESSED_PIECES}
"""Formats bounded by the Crazyflie's memory, and the segments per upload of ``--split``."""


def output_size(path: Path) -> int:
    """Bytes of a file, or of the files in a folder (a rosbag2 bag)."""
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size
