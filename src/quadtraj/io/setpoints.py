"""Sampled setpoints: position, velocity, acceleration, yaw and yaw rate at a fixed rate.

For flight stacks that take a stream of setpoints rather than polynomials (PX4's
``TrajectorySetpoint`` over ROS 2 or MAVLink offboard, a Crazyflie's full-state
setpoints). One header line names each column with its frame and unit, then one row
per sample, numbers repr-exact.

Frames
------
quadtraj works in ENU (x east, y north, z up; yaw counter-clockwise from east).
``frame="NED"`` converts at this export boundary to PX4's local NED (x north,
y east, z down; yaw clockwise from north):

* every vector ``(x, y, z)`` becomes ``(y, x, -z)``;
* the yaw is PX4's heading (:func:`px4_heading`), wrapped to ``[-pi, pi)``, and the
  yaw rate its time derivative.

quadtraj's yaw is the ZXY Euler angle of the attitude (Mellinger and Kumar's
convention: the body y axis is perpendicular to the heading ``(cos yaw, sin yaw, 0)``),
while PX4 builds the attitude from the thrust direction and its yaw setpoint with
``ControlMath::bodyzToAttitude``, whose body *x* axis is perpendicular to
``(-sin yaw, cos yaw, 0)`` (NED): the ZYX Euler yaw. The two agree in level flight
and differ with tilt (0.3-0.5 degrees at 7 degrees of tilt, about 25 at 51). The NED
yaw written is the one for which PX4's construction, given the thrust direction of
the trajectory's acceleration (``a - g``, NED), reproduces quadtraj's attitude:
the heading of the body x axis, ``atan2(x_B,east, x_B,north)``. (PX4 configured to
decouple horizontal and vertical acceleration builds the thrust direction with ``g``
alone; its attitude then differs from quadtraj's by the vertical acceleration, not by
the heading.) In level flight this is ``pi/2 - yaw_enu``.

ENU yaw is written as the trajectory holds it (not wrapped).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._checks import describe, require_count, require_positive
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from ..vehicle.flatness import flat_core
from ._common import check_trajectory, constant_yaw, exact_number
from .files import atomic_write, read_text

__all__ = ["Setpoints", "read_setpoints_csv", "sample_setpoints", "write_setpoints_csv"]

#: The world frames setpoints can be written in: east-north-up (quadtraj's own) or
#: north-east-down.
#: The type of a ``frame`` argument: one of :data:`FRAMES`.
Frame = Literal["ENU", "NED"]
FRAMES: tuple[Frame, ...] = ("ENU", "NED")
GRAVITY = 9.81
"""m/s^2, for the thrust direction of the NED heading (as :class:`quadtraj.VehicleParams`)."""
_AXIS_NAMES = {"ENU": ("x_east", "y_north", "z_up"), "NED": ("x_north", "y_east", "z_down")}


@dataclass(frozen=True, eq=False)
class Setpoints:
    """Setpoints sampled from a trajectory.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, seconds (the trajectory's own clock).
    position, velocity, acceleration : ndarray, shape (N, 3)
        m, m/s, m/s^2 in ``frame``.
    yaw, yaw_rate : ndarray, shape (N,)
        rad and rad/s in ``frame`` (see the module notes).
    frame : {"ENU", "NED"}
        The frame of every column.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    frame: Frame

    def table(self) -> np.ndarray:
        """All columns side by side, shape (N, 12), in the CSV's order."""
        return np.column_stack(
            [self.t, self.position, self.velocity, self.acceleration, self.yaw, self.yaw_rate]
        )


def enu_to_ned_vectors(vectors) -> np.ndarray:
    """ENU vectors ``(..., 3)`` as NED: ``(x, y, z) -> (y, x, -z)``."""
    v = np.asarray(vectors, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def enu_to_ned_yaw(yaw) -> np.ndarray:
    """ENU yaw (rad, counter-clockwise from east) as NED yaw, wrapped to ``[-pi, pi)``."""
    y = np.pi / 2 - np.asarray(yaw, dtype=float)
    return (y + np.pi) % (2 * np.pi) - np.pi


def px4_heading(acceleration, jerk, yaw, yaw_rate, *, gravity: float = GRAVITY, time=None):
    """PX4's NED heading and its rate for quadtraj's (ENU, ZXY) yaw; see the module notes.

    Parameters
    ----------
    acceleration, jerk : array_like, shape (N, 3)
        ENU, m/s^2 and m/s^3.
    yaw, yaw_rate : array_like, shape (N,)
        quadtraj's yaw (rad, ENU, ZXY Euler) and its rate (rad/s).
    gravity : float, optional
        m/s^2 (default 9.81, as :class:`quadtraj.VehicleParams`).
    time : array_like, shape (N,), optional
        Sample times, s, only to name a failing sample.

    Returns
    -------
    heading, heading_rate : ndarray, shape (N,)
        The yaw setpoint PX4's ``bodyzToAttitude`` needs (rad, NED, clockwise from
        north, in ``[-pi, pi)``) and its time derivative (rad/s).

    Raises
    ------
    InvalidInputError
        Where the thrust vanishes (free fall) or the body x axis is vertical, which
        leaves the heading undefined.
    """
    a, j = np.asarray(acceleration, float), np.asarray(jerk, float)
    t_vec = (a[:, 0], a[:, 1], a[:, 2] + gravity)
    norm = np.sqrt(t_vec[0] ** 2 + t_vec[1] ** 2 + t_vec[2] ** 2)
    bad = norm < 1e-9 * gravity
    if not np.any(bad):
        zero = np.zeros(norm.shape)
        (xb, yb, zb), _, (_, q, r), _ = flat_core(
            t_vec,
            (j[:, 0], j[:, 1], j[:, 2]),
            (zero, zero, zero),
            np.asarray(yaw, float),
            np.asarray(yaw_rate, float),
            zero,
            np,
        )
        east, north = xb[0], xb[1]
        level = east**2 + north**2
        bad = level < 1e-18
    if np.any(bad):
        i = int(np.argmax(bad))
        when = f"time {describe(float(time[i]))} s" if time is not None else f"sample {i}"
        raise InvalidInputError(
            f"PX4 heading undefined at {when}: the thrust vanishes or the body x axis is "
            f"vertical (acceleration {a[i].tolist()} m/s^2)"
        )
    # d x_B / dt = omega x x_B = r y_B - q z_B (world frame)
    d_east, d_north = r * yb[0] - q * zb[0], r * yb[1] - q * zb[1]
    heading = np.arctan2(east, north)
    rate = (north * d_east - east * d_north) / level
    return (heading + np.pi) % (2 * np.pi) - np.pi, rate


def _check_frame(frame: str) -> Frame:
    if frame not in FRAMES:
        raise InvalidInputError(f"`frame` must be one of {FRAMES}; got {describe(frame)}")
    return frame


#: Most setpoints one call samples (at 100 Hz, 2.8 hours).
MAX_SETPOINTS = 1_000_000


def sample_times(t0: float, t1: float, rate_hz: float, include_end: bool) -> np.ndarray:
    """Sample times from ``t0`` to ``t1`` (s) at ``rate_hz``, shape (n,), bounded in number.

    Parameters
    ----------
    t0, t1 : float
        First and last time, seconds.
    rate_hz : float
        Samples per second.
    include_end : bool
        Whether ``t1`` is appended when the rate does not land on it.
    """
    with np.errstate(over="ignore"):
        count = (t1 - t0) * rate_hz * (1 + 1e-12) + 1e-9
    n = require_count("rate_hz", float(count), MAX_SETPOINTS - 1, "setpoints")
    t = t0 + np.arange(n + 1) / rate_hz
    t = t[t <= t1]
    if include_end and t1 - t[-1] > 1e-9 * max(1.0, abs(t1)):
        t = np.append(t, t1)
    return t


def sample_setpoints(
    trajectory: PiecewisePolynomial,
    rate_hz: float,
    *,
    frame: Frame = "ENU",
    yaw_if_missing: float | None = 0.0,
    include_end: bool = True,
) -> Setpoints:
    """Sample a trajectory at ``rate_hz``.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        3 axes (x, y, z in m, ENU) or 4 (and yaw in rad).
    rate_hz : float
        Samples per second; times are ``t_0 + k / rate_hz`` up to the end time.
    frame : {"ENU", "NED"}, optional
        Frame of the output; see the module notes for the NED conversion.
    yaw_if_missing : float or None, optional
        Constant ENU yaw (rad) for a 3-axis trajectory (yaw rate 0); ``None`` makes
        a 3-axis trajectory an error.
    include_end : bool, optional
        Append the end time when it is not on the grid (default), so the last
        setpoint is the final state; ``False`` keeps a strictly uniform grid.

    Returns
    -------
    Setpoints
    """
    traj = check_trajectory(trajectory)
    rate = require_positive("rate_hz", rate_hz)
    frame = _check_frame(frame)
    if traj.dimension not in (3, 4):
        raise InvalidInputError(
            f"setpoints need x, y, z[, yaw]: `trajectory` must have 3 or 4 axes; "
            f"got {traj.dimension}"
        )
    t = sample_times(traj.start_time, traj.end_time, rate, include_end)
    pos, vel, acc, jerk = (traj(t, k) for k in range(4))
    if traj.dimension == 4:
        yaw, yaw_rate = pos[:, 3], vel[:, 3]
    else:
        yaw0 = constant_yaw(yaw_if_missing, "setpoints")
        yaw, yaw_rate = np.full(t.shape, yaw0), np.zeros(t.shape)
    pos, vel, acc = pos[:, :3], vel[:, :3], acc[:, :3]
    if frame == "NED":
        yaw, yaw_rate = px4_heading(acc, jerk[:, :3], yaw, yaw_rate, time=t)
        pos, vel, acc = (enu_to_ned_vectors(v) for v in (pos, vel, acc))
    return Setpoints(t, pos, vel, acc, np.asarray(yaw), np.asarray(yaw_rate), frame)


def setpoints_header(frame: Frame = "ENU") -> str:
    """The CSV header line for ``frame``: names with frame and unit, e.g. ``x_east[m]``."""
    ax = _AXIS_NAMES[_check_frame(frame)]
    f = frame.lower()
    cols = ["t[s]"]
    cols += [f"{a}[m]" for a in ax]
    cols += [f"v{a}[m/s]" for a in ax]
    cols += [f"a{a}[m/s^2]" for a in ax]
    cols += [f"yaw_{f}[rad]", f"yaw_rate_{f}[rad/s]"]
    return ",".join(cols)


def format_setpoints_csv(setpoints: Setpoints) -> str:
    """CSV text of sampled setpoints (header, then one repr-exact row per sample)."""
    lines = [setpoints_header(setpoints.frame)]
    lines += [",".join(exact_number(v) for v in row) for row in setpoints.table()]
    return "\n".join(lines) + "\n"


def write_setpoints_csv(
    trajectory: PiecewisePolynomial,
    path,
    *,
    rate_hz: float = 100.0,
    frame: Frame = "ENU",
    yaw_if_missing: float | None = 0.0,
    include_end: bool = True,
) -> Setpoints:
    """Sample ``trajectory`` (see :func:`sample_setpoints`) and write the CSV to ``path``.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        3 axes (x, y, z in m, ENU) or 4 (and yaw in rad).
    path : path
        The file, written atomically.
    rate_hz, frame, yaw_if_missing, include_end
        As in :func:`sample_setpoints`.

    Returns
    -------
    Setpoints
        The written samples.
    """
    sp = sample_setpoints(
        trajectory, rate_hz, frame=frame, yaw_if_missing=yaw_if_missing, include_end=include_end
    )
    atomic_write(path, format_setpoints_csv(sp))
    return sp


def parse_setpoints_csv(text: str, *, source: str = "<text>") -> Setpoints:
    """Read setpoints CSV text written by :func:`format_setpoints_csv`."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise InvalidInputError(f"{source}: empty setpoints file")
    frame = next((f for f in FRAMES if lines[0] == setpoints_header(f)), None)
    if frame is None:
        raise InvalidInputError(
            f"{source}: line 1: expected the ENU or NED setpoints header, e.g. "
            f"{describe(setpoints_header('ENU'))}; got {describe(lines[0])}"
        )
    rows = []
    for i, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != 12:
            raise InvalidInputError(f"{source}: row {i}: expected 12 numbers, got {len(cells)}")
        try:
            rows.append([float(c) for c in cells])
        except ValueError as exc:
            raise InvalidInputError(f"{source}: row {i}: not a number: {exc}") from exc
    if not rows:
        raise InvalidInputError(f"{source}: no samples")
    a = np.array(rows)
    if not np.isfinite(a).all():
        i, j = (int(v) for v in np.argwhere(~np.isfinite(a))[0])
        raise InvalidInputError(f"{source}: row {i + 2}: column {j + 1} is not finite")
    steps = np.diff(a[:, 0])
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise InvalidInputError(
            f"{source}: row {i + 3}: times must be strictly increasing; "
            f"{describe(float(a[i + 1, 0]))} <= {describe(float(a[i, 0]))}"
        )
    return Setpoints(a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10], a[:, 10], a[:, 11], frame)


def read_setpoints_csv(path) -> Setpoints:
    """Read a setpoints CSV file; see :func:`parse_setpoints_csv`.

    Parameters
    ----------
    path : path
        The file, as :func:`write_setpoints_csv` writes it.

    Returns
    -------
    Setpoints
    """
    return parse_setpoints_csv(read_text(path, "setpoints CSV"), source=str(path))
