"""The per-flight table of a Monte-Carlo study, as CSV with units.

:func:`write_monte_carlo_table` writes one row per flight (in flight order): one header
line of ``name[unit]`` columns, then repr-exact numbers. The columns
(:func:`monte_carlo_columns`):

* ``flight`` (its index in the study) and ``status`` (completed, diverged or crashed);
* ``max_ex, max_ey, max_ez [m]`` and ``rms_ex, rms_ey, rms_ez [m]``, the per-axis
  position errors over the valid part of the flight;
* ``saturation_count`` (control periods with a clamped rotor);
* ``mass_scale``, ``inertia_scale``: the factors applied to the vehicle;
* the start ``x0, y0, z0 [m]``, ``vx0, vy0, vz0 [m/s]``, ``qx0, qy0, qz0, qw0``
  (world ENU, ``quat_xyzw``) and the final position ``xf, yf, zf [m]``.

:func:`read_monte_carlo_table` reads it back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ._common import exact_number
from .files import atomic_write, read_text

__all__: list[str] = []

_NUMERIC = (
    (("max_ex", "max_ey", "max_ez"), "m"),
    (("rms_ex", "rms_ey", "rms_ez"), "m"),
    (("saturation_count",), "1"),
    (("mass_scale", "inertia_scale"), "1"),
    (("x0", "y0", "z0"), "m"),
    (("vx0", "vy0", "vz0"), "m/s"),
    (("qx0", "qy0", "qz0", "qw0"), "1"),
    (("xf", "yf", "zf"), "m"),
)


def monte_carlo_columns() -> list[tuple[str, str]]:
    """``(name, unit)`` of every column, in order."""
    return [("flight", "1"), ("status", "")] + [(n, u) for names, u in _NUMERIC for n in names]


def _header() -> str:
    return ",".join(f"{n}[{u}]" if u else n for n, u in monte_carlo_columns())


def write_monte_carlo_table(result, path) -> Path:
    """Write ``result``'s per-flight table to ``path`` (``.csv``), atomically.

    Parameters
    ----------
    result : MonteCarloResult
    path : str or Path

    Returns
    -------
    Path
    """
    out = Path(path)
    if out.suffix.lower() != ".csv":
        raise InvalidInputError(f"Monte-Carlo table {str(path)!r}: the suffix must be .csv")
    errors = np.column_stack([result.max_error_m, result.rms_error_m])
    rest = np.column_stack(
        [
            result.mass_scale,
            result.inertia_scale,
            result.initial_states[:, 0:10],
            result.final_state[:, 0:3],
        ]
    )
    rows = (
        f"{i},{s},"
        + ",".join(exact_number(v) for v in e)
        + f",{int(c)},"
        + ",".join(exact_number(v) for v in r)
        for i, (s, e, c, r) in enumerate(
            zip(result.status.tolist(), errors, result.saturation_count.tolist(), rest, strict=True)
        )
    )
    atomic_write(out, _header() + "\n" + "\n".join(rows) + "\n", "Monte-Carlo table")
    return out


def read_monte_carlo_table(path) -> dict[str, np.ndarray]:
    """Read a table written by :func:`write_monte_carlo_table`: column name -> values (n,).

    ``flight`` and ``saturation_count`` are integers, ``status`` text, the rest floats.
    """
    lines = [ln for ln in read_text(path, "Monte-Carlo table").splitlines() if ln]
    if not lines or lines[0] != _header():
        raise InvalidInputError(
            f"{path}: line 1: expected the Monte-Carlo table header {describe(_header())}"
        )
    cols = monte_carlo_columns()
    cells = [ln.split(",") for ln in lines[1:]]
    for k, row in enumerate(cells, start=2):
        if len(row) != len(cols):
            raise InvalidInputError(
                f"{path}: line {k}: expected {len(cols)} columns; got {len(row)}"
            )
    try:
        out = {
            "flight": np.array([int(r[0]) for r in cells], dtype=int),
            "status": np.array([r[1] for r in cells], dtype=str),
        }
        for j, (name, _) in enumerate(cols[2:], start=2):
            kind = int if name == "saturation_count" else float
            out[name] = np.array([kind(r[j]) for r in cells])
    except ValueError as exc:
        raise InvalidInputError(f"{path}: not a number: {exc}") from None
    return out
