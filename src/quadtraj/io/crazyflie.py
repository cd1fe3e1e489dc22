"""The two trajectory formats a Crazyflie flies: the polynomial CSV and raw poly4d bytes.

Crazyflie CSV
-------------
The layout of the uav_trajectories tools (W. Hönig, github.com/whoenig/uav_trajectories,
``genTrajectory`` and ``scripts/uav_trajectory.py``), which cflib's examples and
Crazyswarm load. One header line, then one row per segment with 33 columns::

    Duration,x^0,...,x^7,y^0,...,y^7,z^0,...,z^7,yaw^0,...,yaw^7

``Duration`` is the segment's length in seconds; each axis has 8 coefficients in
**ascending** powers of the segment's local time (the order of
:class:`~quadtraj.PiecewisePolynomial`), x, y, z in metres and yaw in radians.
Polynomials of degree below 7 are zero-padded; degree above 7 is an error (stored
coefficients above degree 7 that are exactly zero are dropped, which loses nothing). Numbers are
written with Python's ``repr``, the shortest text that reads back to the same float64:
the ``%.6f`` of the uav_trajectories Python script rounds ``x^7`` to 1e-6, which on a
7 s segment moves the end point by up to ``0.5e-6 * 7**7`` = 0.4 m (0.35 m measured on a
10 m rest-to-rest segment); its C++ genTrajectory prints 6 significant digits.

poly4d bytes
------------
What cflib's ``TrajectoryMemory.write_data`` uploads (``Poly4D.pack`` in
``cflib/crazyflie/mem/trajectory_memory.py``; ``struct poly4d`` in the firmware's
``pptraj.h``): per segment the little-endian float32 values ``x[8], y[8], z[8], yaw[8]``
and then ``duration``, 33 * 4 = 132 bytes. The stock firmware reserves 4096 bytes of
trajectory memory (``TRAJECTORY_MEMORY_SIZE`` in ``crtp_commander_high_level.c``),
room for 31 segments.

Both formats hold exactly four axes. A trajectory with 3 axes (x, y, z) is written
with the constant yaw ``yaw_if_missing`` (0 rad by default; ``None`` makes it an
error); other dimensions are errors.

Only the upload is bounded: poly4d bytes longer than a stock Crazyflie's memory (31
segments) raise, warn or are only logged according to ``capacity``, and
:func:`split_uploads` cuts a long trajectory into uploads of at most 31 segments. A CSV
is a file on the ground station and holds any number of segments (crazyswarm2's own
``traj0.csv`` has 32).

A one-segment trajectory is written to CSV as two segments, its halves, that describe the
same polynomial (the second re-expanded about the midpoint; the values agree to
rounding, below 1e-13 relative). The crazyswarm and crazyswarm2 loaders read the file
with ``numpy.loadtxt`` without ``ndmin=2``, which turns a single row into a 1-D array
and makes them fail; every two-waypoint mission would produce such a file.

The firmware calls a segment a *piece* (``struct poly4d`` is one piece of a
``piecewise_traj``); the names taken from it keep its word: :data:`MAX_PIECES`,
:data:`POLY4D_PIECE_BYTES` and the ``max_pieces`` of :func:`split_uploads`.
"""

from __future__ import annotations

import numpy as np

from .._checks import as_float_array, describe, require_positive_int
from ..errors import InvalidInputError, NumericalError
from ..polynomial import Outside, PiecewisePolynomial
from ._common import check_trajectory, exact_number, flight_axes, over_capacity
from .files import atomic_write, read_bytes, read_text

__all__ = [
    "decode_poly4d",
    "encode_poly4d",
    "read_crazyflie_csv",
    "split_uploads",
    "write_crazyflie_csv",
]

MAX_DEGREE = 7
"""Highest polynomial degree a Crazyflie segment holds (8 coefficients per axis)."""
TRAJECTORY_MEMORY_BYTES = 4096
"""Trajectory memory of the stock Crazyflie firmware, bytes."""
POLY4D_PIECE_BYTES = 4 * (4 * (MAX_DEGREE + 1) + 1)
"""Bytes of one poly4d segment: 32 float32 coefficients and a float32 duration (132)."""
MAX_PIECES = TRAJECTORY_MEMORY_BYTES // POLY4D_PIECE_BYTES
"""Segments that fit the stock trajectory memory (31)."""

_AXES = ("x", "y", "z", "yaw")
_COLUMNS = ["Duration"] + [f"{a}^{j}" for a in _AXES for j in range(MAX_DEGREE + 1)]
CSV_HEADER = ",".join(_COLUMNS)
"""The header line, as uav_trajectories' genTrajectory writes it."""
_NCOL = len(_COLUMNS)
_FLOAT32_MAX = float(np.finfo(np.float32).max)


def _padded_axes(
    trajectory: PiecewisePolynomial, yaw_if_missing: float | None, capacity: str | None, fmt: str
) -> np.ndarray:
    """Coefficients (M, 8, 4) after the degree, dimension and capacity checks.

    ``capacity=None`` skips the capacity check (files that are not uploads).
    """
    traj = check_trajectory(trajectory)
    coef = flight_axes(traj, yaw_if_missing, fmt)
    nonzero = np.nonzero(np.any(coef != 0.0, axis=(0, 2)))[0]
    used = int(nonzero[-1]) if nonzero.size else 0
    if used > MAX_DEGREE:
        raise InvalidInputError(
            f"{fmt} holds polynomials of degree at most {MAX_DEGREE}; `trajectory` has "
            f"degree {used} (plan with order='snap' or lower)"
        )
    width = min(coef.shape[1], MAX_DEGREE + 1)
    out = np.zeros((coef.shape[0], MAX_DEGREE + 1, 4))
    out[:, :width, :] = coef[:, :width, :]
    if capacity is not None and traj.num_segments > MAX_PIECES:
        over_capacity(
            f"{fmt}: `trajectory` has {traj.num_segments} segments; a stock Crazyflie holds "
            f"{MAX_PIECES} ({TRAJECTORY_MEMORY_BYTES} bytes / {POLY4D_PIECE_BYTES} per segment)",
            capacity,
        )
    return out


def _two_halves(traj: PiecewisePolynomial) -> PiecewisePolynomial:
    """A one-segment trajectory as its two halves (same polynomial); others unchanged."""
    if traj.num_segments != 1:
        return traj
    mid = 0.5 * (traj.start_time + traj.end_time)
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # slice checks its coefficients
            halves = [traj.slice(traj.start_time, mid), traj.slice(mid, traj.end_time)]
    except NumericalError as exc:
        raise InvalidInputError(
            f"Crazyflie CSV: the one segment ({describe(float(traj.durations[0]))} s) is written as "
            f"two halves, and its second half cannot be: {exc}"
        ) from exc
    return PiecewisePolynomial.concatenate(halves)


def crazyflie_rows(
    trajectory: PiecewisePolynomial,
    *,
    yaw_if_missing: float | None = 0.0,
) -> np.ndarray:
    """The rows of the Crazyflie CSV as numbers.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        3 axes (x, y, z; m) or 4 (x, y, z, yaw; m and rad), degree at most 7; any
        number of segments. One segment is written as its two halves (see the module notes).
    yaw_if_missing : float or None, optional
        Constant yaw (rad) written for a 3-axis trajectory; ``None`` makes that an error.

    Returns
    -------
    ndarray, shape (max(M, 2), 33)
        ``[duration, x^0..x^7, y^0..y^7, z^0..z^7, yaw^0..yaw^7]`` per segment.
    """
    check_trajectory(trajectory)
    traj = _two_halves(trajectory)
    coef = _padded_axes(traj, yaw_if_missing, None, "Crazyflie CSV")
    per_axis = coef.transpose(0, 2, 1).reshape(coef.shape[0], -1)
    return np.column_stack([traj.durations, per_axis])


def format_crazyflie_csv(
    trajectory: PiecewisePolynomial,
    *,
    yaw_if_missing: float | None = 0.0,
) -> str:
    """The Crazyflie CSV text (header and rows, numbers repr-exact); see :func:`crazyflie_rows`."""
    rows = crazyflie_rows(trajectory, yaw_if_missing=yaw_if_missing)
    lines = [CSV_HEADER] + [",".join(exact_number(v) for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def write_crazyflie_csv(
    trajectory: PiecewisePolynomial,
    path,
    *,
    yaw_if_missing: float | None = 0.0,
) -> None:
    """Write the Crazyflie CSV of ``trajectory`` to ``path``; see :func:`crazyflie_rows`.

    The trajectory's start time is not stored (the format holds durations only).

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        3 axes (x, y, z in m) or 4 (and yaw in rad), degree at most 7.
    path : path
        The file, written atomically.
    yaw_if_missing : float or None, optional
        Constant yaw (rad) written for a 3-axis trajectory; ``None`` makes that an error.
    """
    text = format_crazyflie_csv(trajectory, yaw_if_missing=yaw_if_missing)
    atomic_write(path, text)


def split_uploads(
    trajectory: PiecewisePolynomial, max_pieces: int = MAX_PIECES
) -> list[PiecewisePolynomial]:
    """Consecutive parts of at most ``max_pieces`` segments each, to upload one at a time.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
    max_pieces : int, optional
        Segments per part (default 31, a stock Crazyflie's memory), 1 .. 10**6.

    Returns
    -------
    list of PiecewisePolynomial
        ``ceil(M / max_pieces)`` parts; part ``k`` holds segments ``k * max_pieces ..``
        with their own breaks, so each starts where the previous one ends.
    """
    traj = check_trajectory(trajectory)
    n = require_positive_int("max_pieces", max_pieces)
    if n > 10**6:
        raise InvalidInputError(f"`max_pieces` must be at most 10**6; got {n}")
    b = traj.breaks
    return [
        traj.slice(b[i], b[min(i + n, traj.num_segments)]) for i in range(0, traj.num_segments, n)
    ]


def _is_header(line: str) -> bool:
    return any(ch.isalpha() for ch in line)


def _check_header(line: str, source: str) -> None:
    names = [c.strip() for c in line.lstrip("#").strip().rstrip(",").split(",")]
    if [n.lower() for n in names] != [c.lower() for c in _COLUMNS]:
        raise InvalidInputError(
            f"{source}: line 1: expected the header {describe(CSV_HEADER)}; got {describe(line.strip())}"
        )


def _parse_row(line: str, lineno: int, source: str) -> list[float]:
    cells = [c.strip() for c in line.split(",")]
    if cells and cells[-1] == "":  # some writers end each row with a comma
        cells = cells[:-1]
    if len(cells) != _NCOL:
        raise InvalidInputError(
            f"{source}: line {lineno}: expected {_NCOL} numbers, got {len(cells)}"
        )
    try:
        values = [float(c) for c in cells]
    except ValueError as exc:
        raise InvalidInputError(f"{source}: line {lineno}: not a number: {exc}") from exc
    if not all(np.isfinite(values)):
        raise InvalidInputError(f"{source}: line {lineno}: numbers must be finite")
    if values[0] <= 0.0:
        raise InvalidInputError(
            f"{source}: line {lineno}: Duration must be positive; got {cells[0]}"
        )
    return values


def _from_rows(rows: np.ndarray, start_time: float, outside: Outside) -> PiecewisePolynomial:
    """PiecewisePolynomial (4 axes, degree 7) from rows ``[duration, 32 coefficients]``."""
    t0 = float(as_float_array("start_time", start_time, ndim=0))
    breaks = t0 + np.concatenate([[0.0], np.cumsum(rows[:, 0])])
    coef = rows[:, 1:].reshape(rows.shape[0], 4, MAX_DEGREE + 1).transpose(0, 2, 1)
    return PiecewisePolynomial(breaks, coef, outside=outside)


def parse_crazyflie_csv(
    text: str, *, start_time: float = 0.0, outside: Outside = "raise", source: str = "<text>"
) -> PiecewisePolynomial:
    """Read Crazyflie CSV text into a 4-axis, degree-7 PiecewisePolynomial.

    Accepts the header as genTrajectory writes it and as numpy's ``savetxt`` writes it
    (``# duration,...``), or no header; rows may end with a comma. Errors name
    ``source`` and the line.

    Parameters
    ----------
    text : str
        The file's content.
    start_time : float, optional
        Time of the first break, seconds (the format stores durations only).
    outside : {"raise", "hold", "extrapolate"}, optional
        Policy of the returned trajectory outside its range ("hold" is the firmware's).
    source : str, optional
        Name used in error messages.
    """
    rows = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if lineno == 1 and _is_header(line):
            _check_header(line, source)
            continue
        rows.append(_parse_row(line, lineno, source))
    if not rows:
        raise InvalidInputError(f"{source}: no segments (the file has no data rows)")
    return _from_rows(np.array(rows), start_time, outside)


def read_crazyflie_csv(
    path, *, start_time: float = 0.0, outside: Outside = "raise"
) -> PiecewisePolynomial:
    """Read a Crazyflie CSV file; see :func:`parse_crazyflie_csv`.

    Parameters
    ----------
    path : path
        The file.
    start_time : float, optional
        Time of the first break, seconds (the format stores durations only).
    outside : {"raise", "hold", "extrapolate"}, optional
        Policy of the returned trajectory outside its range ("hold" is the firmware's).

    Returns
    -------
    PiecewisePolynomial
        4 axes (x, y, z in m, yaw in rad), degree 7.
    """
    text = read_text(path, "Crazyflie CSV")
    return parse_crazyflie_csv(text, start_time=start_time, outside=outside, source=str(path))


# ---------------------------------------------------------------------- poly4d
def encode_poly4d(
    trajectory: PiecewisePolynomial,
    *,
    yaw_if_missing: float | None = 0.0,
    capacity: str = "raise",
) -> bytes:
    """The poly4d bytes cflib writes to a Crazyflie's trajectory memory.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        3 or 4 axes (m, m, m[, rad]), degree at most 7.
    yaw_if_missing : float or None, optional
        Constant yaw (rad) for a 3-axis trajectory; ``None`` makes that an error.
    capacity : {"raise", "warn", "ignore"}, optional
        What happens when the bytes exceed the stock 4096-byte memory (31 segments).

    Returns
    -------
    bytes
        ``132 * M`` bytes: per segment little-endian float32 ``x[8], y[8], z[8], yaw[8],
        duration``. Values are rounded to float32 (relative error <= 6e-8); a value
        beyond the float32 range is an error.
    """
    coef = _padded_axes(trajectory, yaw_if_missing, capacity, "poly4d")
    per_axis = coef.transpose(0, 2, 1).reshape(coef.shape[0], -1)
    table = np.column_stack([per_axis, trajectory.durations])
    too_big = np.abs(table) > _FLOAT32_MAX
    if np.any(too_big):
        i, j = (int(v) for v in np.argwhere(too_big)[0])
        raise InvalidInputError(
            f"poly4d stores float32: segment {i} value {describe(float(table[i, j]))} exceeds {_FLOAT32_MAX:.3e}"
        )
    return table.astype("<f4").tobytes()


def decode_poly4d(
    data: bytes, *, start_time: float = 0.0, outside: Outside = "raise"
) -> PiecewisePolynomial:
    """Read poly4d bytes (see :func:`encode_poly4d`) into a 4-axis, degree-7 trajectory.

    The float32 values become float64 exactly; breaks are ``start_time`` plus the
    cumulative sums of the durations (in float64).

    Parameters
    ----------
    data : bytes
        Whole 132-byte records, one per segment.
    start_time : float, optional
        Time of the first break, seconds (the format stores durations only).
    outside : {"raise", "hold", "extrapolate"}, optional
        Policy of the returned trajectory outside its range ("hold" is the firmware's).

    Returns
    -------
    PiecewisePolynomial
    """
    if not isinstance(data, bytes | bytearray | memoryview):
        raise InvalidInputError(f"poly4d `data` must be bytes; got {type(data).__name__}")
    buf = bytes(data)
    if len(buf) == 0 or len(buf) % POLY4D_PIECE_BYTES:
        raise InvalidInputError(
            f"poly4d data must be a positive multiple of {POLY4D_PIECE_BYTES} bytes; got {len(buf)}"
        )
    with np.errstate(invalid="ignore"):  # signalling NaNs: refused just below
        table = np.frombuffer(buf, dtype="<f4").astype(float).reshape(-1, _NCOL)
    if not np.all(np.isfinite(table)):
        i = int(np.argwhere(~np.isfinite(table))[0, 0])
        raise InvalidInputError(f"poly4d segment {i} holds a non-finite value")
    if np.any(table[:, -1] <= 0.0):
        i = int(np.argmax(table[:, -1] <= 0.0))
        raise InvalidInputError(
            f"poly4d segment {i} has a non-positive duration {describe(float(table[i, -1]))}"
        )
    rows = np.column_stack([table[:, -1], table[:, :-1]])
    return _from_rows(rows, start_time, outside)


def write_poly4d(
    trajectory: PiecewisePolynomial,
    path,
    *,
    yaw_if_missing: float | None = 0.0,
    capacity: str = "raise",
) -> None:
    """Write :func:`encode_poly4d` bytes to ``path``."""
    data = encode_poly4d(trajectory, yaw_if_missing=yaw_if_missing, capacity=capacity)
    atomic_write(path, data)


def read_poly4d(
    path, *, start_time: float = 0.0, outside: Outside = "raise"
) -> PiecewisePolynomial:
    """Read a poly4d file; see :func:`decode_poly4d`."""
    data = read_bytes(path, "poly4d")
    return decode_poly4d(data, start_time=start_time, outside=outside)
