"""Flight logs: a simulated flight's states, commands and errors, with units.

:func:`write_flight_log` writes one row per control instant ``t_0 .. t_n`` in CSV
(one header line of ``name[unit]`` columns, then repr-exact numbers) or NPZ (one
array per column under its plain name, plus ``columns`` and ``units``). The columns
(:func:`flight_log_columns`):

* ``t[s]``; position ``x, y, z [m]``, velocity ``vx, vy, vz [m/s]`` (world ENU);
  attitude ``qx, qy, qz, qw`` and ZXY Euler ``roll, pitch, yaw [rad]``; body rates
  ``p, q, r [rad/s]`` (body FLU);
* the reference: ``x_ref .. vz_ref``, ``yaw_ref [rad]``;
* errors, reference minus flown: ``ex, ey, ez [m]``, ``evx, evy, evz [m/s]``,
  ``eyaw [rad]`` (wrapped to ``[-pi, pi)``);
* commands: ``thrust_cmd [N]``, ``mx_cmd, my_cmd, mz_cmd [N m]``, the rotor forces
  after clamping ``f1 .. f4 [N]`` and ``saturated`` (0 or 1). A command acts from its
  instant to the next; the last row, the final state, repeats the last command.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ..vehicle.rotations import euler_zxy_from_rotation, quat_to_rotation
from ._common import exact_number
from .files import atomic_path, atomic_write, read_bytes, read_text

__all__: list[str] = []

_GROUPS = (
    (("t",), "s"),
    (("x", "y", "z"), "m"),
    (("vx", "vy", "vz"), "m/s"),
    (("qx", "qy", "qz", "qw"), "1"),
    (("roll", "pitch", "yaw"), "rad"),
    (("p", "q", "r"), "rad/s"),
    (("x_ref", "y_ref", "z_ref"), "m"),
    (("vx_ref", "vy_ref", "vz_ref"), "m/s"),
    (("yaw_ref",), "rad"),
    (("ex", "ey", "ez"), "m"),
    (("evx", "evy", "evz"), "m/s"),
    (("eyaw",), "rad"),
    (("thrust_cmd",), "N"),
    (("mx_cmd", "my_cmd", "mz_cmd"), "N m"),
    (("f1", "f2", "f3", "f4"), "N"),
    (("saturated",), "1"),
)
_SUFFIXES = (".csv", ".npz")


def flight_log_columns() -> list[tuple[str, str]]:
    """``(name, unit)`` of every column, in order."""
    return [(n, unit) for names, unit in _GROUPS for n in names]


def flight_log_table(sim) -> np.ndarray:
    """The log of a :class:`~quadtraj.sim.SimulationResult`, shape (n + 1, 38)."""
    euler = euler_zxy_from_rotation(quat_to_rotation(sim.quat_xyzw))
    d = sim.desired
    eyaw = (d.yaw - euler[:, 2] + np.pi) % (2 * np.pi) - np.pi
    held = np.vstack([sim.command, sim.command[-1:]]) if sim.command.size else np.zeros((1, 4))
    forces = (
        np.vstack([sim.rotor_forces, sim.rotor_forces[-1:]])
        if sim.rotor_forces.size
        else np.zeros((1, 4))
    )
    sat = np.append(sim.saturated, sim.saturated[-1:] if sim.saturated.size else [False])
    return np.column_stack(
        [
            sim.time,
            sim.position,
            sim.velocity,
            sim.quat_xyzw,
            euler,
            sim.body_rates,
            d.position,
            d.velocity,
            d.yaw,
            sim.position_error,
            sim.velocity_error,
            eyaw,
            held,
            forces,
            sat.astype(float),
        ]
    )


def _suffix(path) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in _SUFFIXES:
        raise InvalidInputError(
            f"flight log {str(path)!r}: the suffix must be .csv or .npz; got {describe(suffix or '(none)')}"
        )
    return suffix


def write_flight_log(sim, path) -> Path:
    """Write the flight's log as CSV or NPZ, chosen by the suffix of ``path``, atomically."""
    suffix = _suffix(path)
    table = flight_log_table(sim)
    cols = flight_log_columns()
    out = Path(path)
    if suffix == ".csv":
        header = ",".join(f"{n}[{u}]" for n, u in cols)
        rows = (",".join(exact_number(v) for v in row) for row in table)
        atomic_write(out, header + "\n" + "\n".join(rows) + "\n", "flight log")
    else:
        arrays = {n: table[:, j] for j, (n, _) in enumerate(cols)}
        with atomic_path(out, "flight log") as tmp, open(tmp, "wb") as f:
            np.savez(
                f,
                columns=np.array([n for n, _ in cols]),
                units=np.array([u for _, u in cols]),
                **arrays,  # type: ignore[arg-type]
            )
    return out


def read_flight_log(path) -> dict[str, np.ndarray]:
    """Read a flight log back: column name -> values, shape (n + 1,); units under ``units``.

    ``units`` maps each column name to its unit.
    """
    suffix = _suffix(path)
    cols = flight_log_columns()
    if suffix == ".npz":
        raw = io.BytesIO(read_bytes(path, "flight log"))
        try:
            with np.load(raw, allow_pickle=False) as data:
                names = [str(n) for n in data["columns"]]
                out: dict[str, Any] = {n: np.array(data[n]) for n in names}
                out["units"] = dict(zip(names, (str(u) for u in data["units"]), strict=True))
        except (ValueError, KeyError, OSError, zipfile.BadZipFile) as exc:
            text = " ".join(str(exc).split())
            raise InvalidInputError(f"{path}: not a quadtraj flight log (NPZ): {text}") from None
        return out
    lines = read_text(path, "flight log").splitlines()
    expected = ",".join(f"{n}[{u}]" for n, u in cols)
    if not lines or lines[0] != expected:
        raise InvalidInputError(
            f"{path}: line 1: expected the flight-log header {describe(expected)}"
        )
    try:
        table = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:] if ln], ndmin=2)
    except ValueError as exc:
        raise InvalidInputError(f"{path}: not a number: {exc}") from None
    if table.shape[1] != len(cols):
        raise InvalidInputError(f"{path}: expected {len(cols)} columns; got {table.shape[1]}")
    out = {n: table[:, j] for j, (n, _) in enumerate(cols)}
    out["units"] = dict(cols)
    return out
