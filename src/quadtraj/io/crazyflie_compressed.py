"""The Crazyflie firmware's compressed trajectory format (``piecewise_compressed``).

Described in the firmware's ``docs/functional-areas/trajectory_formats.md`` (Bezier
control points instead of coefficients, after CollMot Robotics); what cflib uploads from ``CompressedStart`` and ``CompressedSegment`` objects
(``cflib/crazyflie/mem/trajectory_memory.py``), little-endian:

* a start: ``int16 x, y, z`` in millimetres and ``int16 yaw`` in tenths of a degree
  (8 bytes);
* per segment: ``uint8`` element types (2 bits per axis, x in the lowest bits),
  ``uint16`` duration in milliseconds, then per axis x, y, z, yaw its control points
  as ``int16`` (mm or 0.1 degree). An axis's type is 0 (constant: no points), 1
  (linear: the end point), 2 (cubic Bezier: 3 points) or 3 (7th-degree Bezier: 7
  points); each segment starts at the previous segment's end point.

Each segment of a trajectory becomes Bezier control points of its own degree (0, 1,
at most 3, else 7) in normalised time ``s = (t - t_i) / T_i``. Quantisation: control
points are rounded to the nearest millimetre and tenth of a degree (errors up to
0.5 mm and 0.05 degree; a Bezier curve lies within its control points' error), and
the breaks to the nearest millisecond (durations from the rounded breaks, so the error
does not accumulate). The stock 4096-byte memory holds about 69 segments of type 3.
Values beyond the int16 range (+-32.767 m, +-3276.7 degrees) or segments that round to
0 ms or beyond 32.767 s are errors (the firmware's notes call the duration signed,
cflib packs it unsigned: 32767 ms suits both). The trajectory must be continuous in position and
yaw (the format cannot jump).

The firmware calls a segment a *piece*; the names taken from it keep its word
(:class:`CompressedPiece`, :func:`compressed_pieces`, :data:`MAX_COMPRESSED_PIECES`).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ..polynomial import Outside, PiecewisePolynomial
from ._common import CAPACITY_POLICIES, check_trajectory, flight_axes, over_capacity
from .crazyflie import MAX_DEGREE, TRAJECTORY_MEMORY_BYTES
from .files import atomic_write, read_bytes

__all__: list[str] = []

_POINTS = {0: 0, 1: 1, 2: 3, 3: 7}  # element type -> control points after the start
_SCALE = (1000.0, 1000.0, 1000.0, 10.0)  # mm per m (x, y, z); 0.1 deg per deg (yaw)
_INT16 = 32767
MAX_COMPRESSED_PIECES = (TRAJECTORY_MEMORY_BYTES - 8) // (3 + 2 * 7 * 4)
"""Segments of 7th degree on every axis (59 bytes) that fit the stock memory after the start (69)."""


@dataclass(frozen=True)
class CompressedPiece:
    """One segment as stored: element types, duration (ms) and integer control points.

    ``points[a]`` holds axis ``a``'s control points after the start (mm for x, y, z;
    0.1 degree for yaw), ``len(points[a])`` 0, 1, 3 or 7.
    """

    types: tuple[int, int, int, int]
    duration_ms: int
    points: tuple[tuple[int, ...], ...]


def _bezier_points(c: np.ndarray, T: float, degree: int) -> np.ndarray:
    """Bezier control points 0..degree of ``sum c_k t^k`` on ``[0, T]``.

    ``c`` may hold fewer than ``degree + 1`` coefficients (a low-degree trajectory stored
    in a higher-degree element type): the missing ones are zero.
    """
    c = np.pad(c[: degree + 1], (0, max(0, degree + 1 - len(c))))
    a = c * T ** np.arange(degree + 1)  # coefficients in s = t / T
    return np.array(
        [
            sum(math.comb(i, k) / math.comb(degree, k) * a[k] for k in range(i + 1))
            for i in range(degree + 1)
        ]
    )


def _axis_type(c: np.ndarray) -> int:
    nonzero = np.flatnonzero(c != 0.0)
    used = int(nonzero[-1]) if nonzero.size else 0
    return 0 if used == 0 else 1 if used == 1 else 2 if used <= 3 else 3


def _quantised(values, axis: int, where: str) -> tuple[int, ...]:
    scale = _SCALE[axis] * (180.0 / math.pi if axis == 3 else 1.0)
    scaled = [float(v) * scale for v in values]
    if not all(math.isfinite(v) for v in scaled):
        raise InvalidInputError(
            f"compressed trajectory: {where} {'xyz'[axis] if axis < 3 else 'yaw'} value is "
            "not finite in float64 (the segment's polynomial overflows on its duration)"
        )
    out = tuple(round(v) for v in scaled)
    if any(abs(k) > _INT16 for k in out):
        unit = "0.1 degree" if axis == 3 else "mm"
        raise InvalidInputError(
            f"compressed trajectory: {where} {'xyz'[axis] if axis < 3 else 'yaw'} value "
            f"{max(out, key=abs)} {unit} is beyond the int16 range of the format"
        )
    return out


def _durations_ms(traj: PiecewisePolynomial) -> list[int]:
    with np.errstate(over="ignore", invalid="ignore"):  # inf and nan fail the range below
        steps = np.diff(np.round((traj.breaks - traj.breaks[0]) * 1000.0))  # whole ms, floats
    bad = np.flatnonzero(~((steps >= 1) & (steps <= _INT16)))
    if bad.size:
        i = int(bad[0])
        raise InvalidInputError(
            f"compressed trajectory: segment {i} lasts {describe(float(traj.durations[i]))} s; the format "
            "stores whole milliseconds from 1 to 32767"
        )
    return steps.astype(np.int64).tolist()


def compressed_pieces(
    trajectory: PiecewisePolynomial, *, yaw_if_missing: float | None = 0.0
) -> tuple[tuple[int, int, int, int], list[CompressedPiece]]:
    """The start (mm, mm, mm, 0.1 degree) and the segments as the format stores them.

    See the module notes for the quantisation; 3 axes get the constant yaw
    ``yaw_if_missing`` (rad).
    """
    traj = check_trajectory(trajectory)
    coef = flight_axes(traj, yaw_if_missing, "compressed trajectory")
    if np.any(coef[:, MAX_DEGREE + 1 :] != 0.0):
        raise InvalidInputError(
            f"compressed trajectory holds polynomials of degree at most {MAX_DEGREE}; "
            f"`trajectory` has degree {traj.degree}"
        )
    coef = coef[:, : MAX_DEGREE + 1]
    T = traj.durations
    durations_ms = _durations_ms(traj)  # before the values: a long segment overflows them
    with np.errstate(over="ignore", invalid="ignore"):  # checked below
        ends = np.array(
            [
                [np.polynomial.polynomial.polyval(T[i], coef[i, :, a]) for a in range(4)]
                for i in range(traj.num_segments)
            ]
        )
    if not np.all(np.isfinite(ends)):
        i = int(np.flatnonzero(~np.all(np.isfinite(ends), axis=1))[0])
        raise InvalidInputError(
            f"compressed trajectory: segment {i}'s end value is not finite in float64 "
            "(its polynomial overflows on its duration)"
        )
    jumps = np.abs(coef[1:, 0, :] - ends[:-1])
    scale = np.maximum(1.0, np.abs(ends).max())
    if jumps.size and jumps.max() > 1e-6 * scale:
        i, a = (int(v) for v in np.argwhere(jumps == jumps.max())[0])
        raise InvalidInputError(
            f"compressed trajectory: `trajectory` jumps by {describe(float(jumps[i, a]))} at break "
            f"{i + 1} (axis {a}); the format's segments start where the previous one ends"
        )
    start = tuple(_quantised([coef[0, 0, a]], a, "start")[0] for a in range(4))
    segments = []
    for i, ms in enumerate(durations_ms):
        types, points = [], []
        for a in range(4):
            kind = _axis_type(coef[i, :, a])
            degree = {0: 0, 1: 1, 2: 3, 3: 7}[kind]
            with np.errstate(over="ignore", invalid="ignore"):  # _quantised names a non-finite
                b = _bezier_points(coef[i, :, a], float(T[i]), degree)[1:]
            types.append(kind)
            points.append(_quantised(b, a, f"segment {i}"))
        segments.append(CompressedPiece(tuple(types), int(ms), tuple(points)))  # type: ignore[arg-type]  # 4 axes
    return start, segments  # type: ignore[return-value]  # 4 axes


def encode_compressed(
    trajectory: PiecewisePolynomial,
    *,
    yaw_if_missing: float | None = 0.0,
    capacity: str = "raise",
) -> bytes:
    """The compressed bytes of ``trajectory`` (see the module notes).

    ``capacity`` ({"raise", "warn", "ignore"}) acts when the bytes exceed the stock
    4096-byte trajectory memory.
    """
    start, segments = compressed_pieces(trajectory, yaw_if_missing=yaw_if_missing)
    data = bytearray(struct.pack("<hhhh", *start))
    for p in segments:
        bits = sum(t << (2 * a) for a, t in enumerate(p.types))
        data += struct.pack("<BH", bits, p.duration_ms)
        for pts in p.points:
            data += struct.pack(f"<{len(pts)}h", *pts)
    if capacity not in CAPACITY_POLICIES:
        raise InvalidInputError(
            f"`capacity` must be one of {CAPACITY_POLICIES}; got {describe(capacity)}"
        )
    if len(data) > TRAJECTORY_MEMORY_BYTES:
        over_capacity(
            f"compressed trajectory: {len(segments)} segments take {len(data)} bytes; a stock "
            f"Crazyflie holds {TRAJECTORY_MEMORY_BYTES}",
            capacity,
        )
    return bytes(data)


def _power_from_bezier(points: np.ndarray, T: float) -> np.ndarray:
    """Coefficients ``c_k`` (ascending powers of local time) of a Bezier curve on [0, T]."""
    n = points.size - 1
    a = np.array(
        [
            math.comb(n, k)
            * sum((-1) ** (k - i) * math.comb(k, i) * points[i] for i in range(k + 1))
            for k in range(n + 1)
        ]
    )
    return a / T ** np.arange(n + 1)


def decode_compressed(
    data: bytes, *, start_time: float = 0.0, outside: Outside = "raise"
) -> PiecewisePolynomial:
    """Read compressed bytes into a 4-axis, degree-7 trajectory (m, m, m, rad)."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise InvalidInputError(f"compressed `data` must be bytes; got {type(data).__name__}")
    buf = bytes(data)
    if len(buf) < 8 + 3:
        raise InvalidInputError(
            f"compressed data needs a start and a segment; got {len(buf)} bytes"
        )
    unit = np.array([1e-3, 1e-3, 1e-3, math.pi / 1800.0])
    prev = np.array(struct.unpack_from("<hhhh", buf, 0), dtype=float) * unit
    pos = 8
    durations: list[float] = []
    coefs: list[np.ndarray] = []
    while pos < len(buf):
        if len(buf) - pos < 3:
            raise InvalidInputError(f"compressed data: truncated segment header at byte {pos}")
        bits, ms = struct.unpack_from("<BH", buf, pos)
        pos += 3
        if ms == 0:
            raise InvalidInputError(f"compressed data: segment {len(durations)} lasts 0 ms")
        T = ms / 1000.0
        c = np.zeros((MAX_DEGREE + 1, 4))
        for a in range(4):
            k = _POINTS[(bits >> (2 * a)) & 3]
            if len(buf) - pos < 2 * k:
                raise InvalidInputError(f"compressed data: truncated control points at byte {pos}")
            pts = np.array(struct.unpack_from(f"<{k}h", buf, pos), dtype=float) * unit[a]
            pos += 2 * k
            poly = _power_from_bezier(np.r_[prev[a], pts], T)
            c[: poly.size, a] = poly
            prev[a] = pts[-1] if k else prev[a]
        durations.append(T)
        coefs.append(c)
    breaks = float(start_time) + np.r_[0.0, np.cumsum(durations)]
    return PiecewisePolynomial(breaks, np.array(coefs), outside=outside)


def write_compressed(
    trajectory, path, *, yaw_if_missing: float | None = 0.0, capacity: str = "raise"
) -> None:
    """Write :func:`encode_compressed` bytes to ``path``."""
    data = encode_compressed(trajectory, yaw_if_missing=yaw_if_missing, capacity=capacity)
    atomic_write(path, data)


def read_compressed(path, *, start_time: float = 0.0, outside: Outside = "raise"):
    """Read a compressed trajectory file; see :func:`decode_compressed`."""
    return decode_compressed(
        read_bytes(path, "compressed trajectory"), start_time=start_time, outside=outside
    )
