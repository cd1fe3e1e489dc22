"""quadtraj's own trajectory file: lossless JSON (or the same structure in YAML).

What ``quadtraj plan MISSION -o OUT.json`` writes and every other command reads::

    {
      "format": "quadtraj-trajectory",
      "version": 1,
      "degree": 7,
      "dimension": 4,
      "axes": ["x", "y", "z", "yaw"],
      "outside": "raise",
      "breaks": [0.0, 1.0, 3.0, 5.0],
      "coefficients": [[[c000, c001, ...], ...], ...],
      "metadata": {...}
    }

``coefficients[i][j][d]`` multiplies ``(t - breaks[i])**j`` on segment ``i`` of axis ``d``,
exactly as :attr:`PiecewisePolynomial.coefficients` (ascending powers). Breaks in
seconds; x, y, z in metres (ENU) and yaw in radians by convention, named by ``axes``.
Numbers are written repr-exact (JSON and PyYAML both print the shortest text that
reads back to the same float64), so a write and a read reproduce the trajectory bit
for bit. ``metadata`` is a free mapping of plain values (the mission, the order,
the cost, ...). A file of a newer ``version`` is refused with a clear error.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .._checks import describe, renamed_keyword
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from ._common import check_trajectory
from .files import atomic_write, load_json, load_yaml, read_text

__all__ = ["read_trajectory", "write_trajectory"]

#: The ``format`` and ``version`` fields that identify a trajectory JSON document.
FORMAT_NAME = "quadtraj-trajectory"
FORMAT_VERSION = 1
_KEYS = (
    "format",
    "version",
    "degree",
    "dimension",
    "axes",
    "outside",
    "breaks",
    "coefficients",
    "metadata",
)


@dataclass(frozen=True, eq=False)
class TrajectoryDocument:
    """A trajectory file's content.

    Attributes
    ----------
    trajectory : PiecewisePolynomial
        The trajectory, with its ``outside`` policy.
    axes : tuple of str
        One name per axis (``("x", "y", "z", "yaw")`` is typical).
    metadata : dict
        Free plain values stored beside the trajectory.
    """

    trajectory: PiecewisePolynomial
    axes: tuple[str, ...]
    metadata: dict = field(default_factory=dict)


def default_axes(dimension: int) -> tuple[str, ...]:
    """``x, y, z[, yaw]`` for 3 or 4 axes, else ``axis0, axis1, ...``."""
    if dimension == 3:
        return ("x", "y", "z")
    if dimension == 4:
        return ("x", "y", "z", "yaw")
    return tuple(f"axis{d}" for d in range(dimension))


def _plain(value: object, where: str) -> object:
    """``value`` with numpy scalars and arrays turned into JSON-compatible values."""
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), where)
    if isinstance(value, np.generic):
        return _plain(value.item(), where)
    if isinstance(value, float) and not np.isfinite(value):
        raise InvalidInputError(
            f"`{where}` must be finite (JSON has no NaN or infinity); got {describe(value)}"
        )
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if value is None or isinstance(value, str | bool | int | float):
        return value
    raise InvalidInputError(
        f"`{where}` must hold plain values (numbers, strings, lists, mappings); "
        f"got {type(value).__name__}"
    )


def trajectory_to_dict(
    trajectory: PiecewisePolynomial, *, axes=None, metadata: Mapping | None = None
) -> dict:
    """The file's structure as a dictionary of plain values (see the module notes)."""
    traj = check_trajectory(trajectory)
    if axes is not None and (
        not isinstance(axes, list | tuple) or not all(isinstance(a, str) for a in axes)
    ):
        raise InvalidInputError(
            f"`axes` must be a list of {traj.dimension} axis names (strings); got {describe(axes)}"
        )
    if metadata is not None and not isinstance(metadata, Mapping):
        raise InvalidInputError(f"`metadata` must be a mapping or None; got {describe(metadata)}")
    names = default_axes(traj.dimension) if axes is None else tuple(axes)
    if len(names) != traj.dimension:
        raise InvalidInputError(
            f"`axes` must name {traj.dimension} axes; got {len(names)}: {list(names)}"
        )
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "degree": traj.degree,
        "dimension": traj.dimension,
        "axes": list(names),
        "outside": traj.outside,
        "breaks": traj.breaks.tolist(),
        "coefficients": traj.coefficients.tolist(),
        "metadata": _plain(dict(metadata or {}), "metadata"),
    }


def _require_int(data: dict, key: str, source: str) -> int:
    v = data.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise InvalidInputError(
            f"{source}: {key}: expected a non-negative integer, got {describe(v)}"
        )
    return v


def _check_header(data: object, source: str) -> dict:
    if not isinstance(data, dict):
        raise InvalidInputError(f"{source}: expected a mapping, got {type(data).__name__}")
    if data.get("format") != FORMAT_NAME:
        raise InvalidInputError(
            f"{source}: format: expected {describe(FORMAT_NAME)}, got {describe(data.get('format'))}"
        )
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise InvalidInputError(f"{source}: unknown keys {unknown}; expected some of {_KEYS}")
    version = _require_int(data, "version", source)
    if version > FORMAT_VERSION or version < 1:
        raise InvalidInputError(
            f"{source}: version: this quadtraj reads version {FORMAT_VERSION}; got {version}"
        )
    return data


def trajectory_from_dict(data: object, *, source: str = "<dict>") -> TrajectoryDocument:
    """Build a :class:`TrajectoryDocument` from the structure of :func:`trajectory_to_dict`."""
    d = _check_header(data, source)
    degree = _require_int(d, "degree", source)
    dim = _require_int(d, "dimension", source)
    try:
        coef = np.array(d.get("coefficients"), dtype=float)
        breaks = np.array(d.get("breaks"), dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{source}: breaks/coefficients must be numbers: {exc}") from exc
    if coef.ndim != 3 or coef.shape[1:] != (degree + 1, dim):
        raise InvalidInputError(
            f"{source}: coefficients: expected shape (segments, {degree + 1}, {dim}) from degree "
            f"{degree} and dimension {dim}; got {coef.shape}"
        )
    axes = d.get("axes", list(default_axes(dim)))
    if not isinstance(axes, list) or len(axes) != dim or not all(isinstance(a, str) for a in axes):
        raise InvalidInputError(f"{source}: axes: expected {dim} names, got {describe(axes)}")
    metadata = d.get("metadata", {}) or {}
    if not isinstance(metadata, dict):
        raise InvalidInputError(f"{source}: metadata: expected a mapping, got {describe(metadata)}")
    try:
        traj = PiecewisePolynomial(breaks, coef, outside=d.get("outside", "raise"))
    except InvalidInputError as exc:
        raise InvalidInputError(f"{source}: {exc}") from exc
    return TrajectoryDocument(traj, tuple(axes), metadata)


def _format_for(path, format: str | None) -> str:
    if format is None:
        format = "yaml" if Path(path).suffix.lower() in (".yaml", ".yml") else "json"
    if format not in ("json", "yaml"):
        raise InvalidInputError(f"`format` must be 'json' or 'yaml'; got {describe(format)}")
    return format


def dumps_trajectory(
    trajectory: PiecewisePolynomial,
    *,
    axes=None,
    metadata: Mapping | None = None,
    format: str = "json",
    fmt: str | None = None,
) -> str:
    """The file's text, JSON (default) or YAML (``fmt``: the deprecated name of ``format``)."""
    format = renamed_keyword("dumps_trajectory", "fmt", "format", fmt, format, "json")
    data = trajectory_to_dict(trajectory, axes=axes, metadata=metadata)
    if _format_for("", format) == "yaml":
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    return json.dumps(data, indent=1) + "\n"


def write_trajectory(
    trajectory: PiecewisePolynomial,
    path,
    *,
    axes=None,
    metadata: Mapping | None = None,
    format: str | None = None,
    fmt: str | None = None,
) -> None:
    """Write the trajectory file; YAML for a ``.yaml``/``.yml`` suffix, else JSON.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
    path : str or Path
    axes : sequence of str, optional
        Axis names (default ``x, y, z[, yaw]`` for 3 or 4 axes).
    metadata : mapping, optional
        Plain values stored beside the trajectory.
    format : {"json", "yaml"}, optional
        Overrides the choice by suffix.
    fmt : {"json", "yaml"}, optional
        The deprecated name of ``format`` (it warns).
    """
    format = renamed_keyword("write_trajectory", "fmt", "format", fmt, format)
    text = dumps_trajectory(
        trajectory, axes=axes, metadata=metadata, format=_format_for(path, format)
    )
    atomic_write(path, text)


def loads_trajectory(text: str, *, source: str = "<text>") -> TrajectoryDocument:
    """Parse a trajectory file's text (JSON or YAML; JSON is also YAML)."""
    try:
        data = load_json(text, source)
    except InvalidInputError as exc:
        if "not valid JSON" not in str(exc):
            raise  # valid JSON with duplicate keys, too deep, ...
        try:
            data = load_yaml(text, source)
        except InvalidInputError as yaml_exc:
            if "not valid YAML" not in str(yaml_exc):
                raise
            reason = str(yaml_exc).split("not valid YAML: ", 1)[-1]
            raise InvalidInputError(f"{source}: neither JSON nor YAML: {reason}") from None
    return trajectory_from_dict(data, source=source)


def read_trajectory_document(path) -> TrajectoryDocument:
    """Read a trajectory file with its axis names and metadata."""
    return loads_trajectory(read_text(path, "trajectory"), source=str(path))


def read_trajectory(path) -> PiecewisePolynomial:
    """Read a trajectory file's :class:`~quadtraj.PiecewisePolynomial`.

    Parameters
    ----------
    path : str or os.PathLike
        A quadtraj trajectory file (JSON, or the same document in YAML).

    Returns
    -------
    PiecewisePolynomial
        The trajectory, with the outside policy it was written with.
    """
    return read_trajectory_document(path).trajectory
