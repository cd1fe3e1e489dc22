"""ETH's mav_trajectory_generation formats: its YAML segment file and the ROS message.

mav YAML
--------
What ``segmentsToFile`` / ``segmentsFromFile`` read and write
(``mav_trajectory_generation/src/yaml_io.cpp``, github.com/ethz-asl/mav_trajectory_generation)::

    segments:
      - N: 8                  # coefficients per axis (degree + 1)
        D: 4                  # axes
        time: 1000000000      # [ns], the segment's duration, an integer
        coefficients:
          - [c0, c1, ..., c7]  # axis 0, ascending powers of local time
          - ...                # D lists in all

Any number of axes. Durations are integers in nanoseconds, so break times are rounded
to the nearest nanosecond (computed from the breaks, so rounding does not accumulate);
coefficients are written repr-exact.

ROS message as JSON
-------------------
``mav_planning_msgs/PolynomialTrajectory4D`` as rosbridge or ``rostopic echo`` would
show it in JSON::

    {"header": {"seq": 0, "stamp": {"secs": 0, "nsecs": 0}, "frame_id": "world"},
     "segments": [{"header": {...}, "num_coeffs": 8,
                   "segment_time": {"secs": 1, "nsecs": 0},
                   "x": [...], "y": [...], "z": [...], "yaw": [...]}, ...]}

Coefficients ascending ("INCREASING order" in the message definition), x, y, z in m,
yaw in rad. A 3-axis trajectory is written with an empty ``yaw`` list, as
mav_trajectory_generation's ``trajectoryToPolynomialTrajectoryMsg`` does, and reads
back with 3 axes. ROS 2 field names (``sec``, ``nanosec``) are accepted on reading.
"""

from __future__ import annotations

import json

import numpy as np

from .._checks import as_float_array, describe
from ..errors import InvalidInputError
from ..polynomial import Outside, PiecewisePolynomial
from ._common import as_number, check_trajectory, number_list, yaml_number
from .files import atomic_write, load_json, load_yaml, read_text

__all__: list[str] = []

_NS = 1_000_000_000
#: Longest duration the integer nanosecond fields hold (int64, as ROS stores them).
_MAX_NS = 2**63 - 1


def _duration_ns(trajectory: PiecewisePolynomial) -> list[int]:
    """Segment durations in integer nanoseconds, rounded from the breaks."""
    b = trajectory.breaks
    span = float(b[-1] - b[0])
    if not span * _NS < _MAX_NS:
        raise InvalidInputError(
            f"`trajectory` lasts {span:.6g} s; the format's integer nanoseconds hold at most "
            f"{_MAX_NS / _NS:.6g} s"
        )
    ticks = [round((float(t) - float(b[0])) * _NS) for t in b]
    durations = [ticks[i + 1] - ticks[i] for i in range(len(ticks) - 1)]
    if min(durations) < 1:
        i = int(np.argmin(durations))
        raise InvalidInputError(
            f"segment {i} of `trajectory` lasts {describe(float(trajectory.durations[i]))} s, under the 1 ns "
            "resolution of the format"
        )
    return durations


def _from_ns(
    durations_ns: list[int], coefficients: list[np.ndarray], start_time: float, outside: Outside
) -> PiecewisePolynomial:
    """Trajectory from per-segment ns durations and (N_i, D) coefficient arrays (padded)."""
    width = max(c.shape[0] for c in coefficients)
    coef = np.zeros((len(coefficients), width, coefficients[0].shape[1]))
    for i, c in enumerate(coefficients):
        coef[i, : c.shape[0]] = c
    ticks = np.concatenate([[0], np.cumsum(durations_ns)])
    breaks = float(as_float_array("start_time", start_time, ndim=0)) + ticks / _NS
    return PiecewisePolynomial(breaks, coef, outside=outside)


def _parse_segments(data: object, parse_one, source: str) -> list[tuple[int, np.ndarray]]:
    """``parse_one`` applied to every entry of ``data["segments"]``, a non-empty list."""
    if not isinstance(data, dict) or "segments" not in data:
        raise InvalidInputError(f"{source}: expected a mapping with a `segments` list")
    segs = data["segments"]
    if not isinstance(segs, list) or not segs:
        raise InvalidInputError(f"{source}: segments: expected a non-empty list")
    return [parse_one(s, f"{source}: segments[{i}]") for i, s in enumerate(segs)]


# ---------------------------------------------------------------------- mav YAML
def format_mav_yaml(trajectory: PiecewisePolynomial) -> str:
    """The mav_trajectory_generation YAML text of ``trajectory`` (see the module notes)."""
    traj = check_trajectory(trajectory)
    lines = ["segments:"]
    n, d = traj.degree + 1, traj.dimension
    for i, ns in enumerate(_duration_ns(traj)):
        lines += [f"  - N: {n}", f"    D: {d}", f"    time: {ns}  # [ns]", "    coefficients:"]
        for axis in range(d):
            row = ", ".join(yaml_number(v) for v in traj.coefficients[i, :, axis])
            lines.append(f"      - [{row}]")
    return "\n".join(lines) + "\n"


def write_mav_yaml(trajectory: PiecewisePolynomial, path) -> None:
    """Write :func:`format_mav_yaml` text to ``path``. The start time is not stored."""
    atomic_write(path, format_mav_yaml(trajectory))


def _mav_segment(seg: object, where: str) -> tuple[int, np.ndarray]:
    if not isinstance(seg, dict):
        raise InvalidInputError(f"{where}: expected a mapping with N, D, time, coefficients")
    missing = [k for k in ("N", "D", "time", "coefficients") if k not in seg]
    if missing:
        raise InvalidInputError(f"{where}: missing {', '.join(missing)}")
    n, d, ns = seg["N"], seg["D"], seg["time"]
    for key, val in (("N", n), ("D", d), ("time", ns)):
        if isinstance(val, bool) or not isinstance(val, int) or not 1 <= val <= _MAX_NS:
            raise InvalidInputError(
                f"{where}.{key}: expected a positive integer up to {_MAX_NS}, got {describe(val)}"
            )
    rows = seg["coefficients"]
    if not isinstance(rows, list) or len(rows) != d:
        got = len(rows) if isinstance(rows, list) else repr(rows)
        raise InvalidInputError(f"{where}.coefficients: expected D={d} lists, got {got}")
    coef = [number_list(r, f"{where}.coefficients[{a}]", n) for a, r in enumerate(rows)]
    return ns, np.array(coef).T


def parse_mav_yaml(
    text: str, *, start_time: float = 0.0, outside: Outside = "raise", source: str = "<text>"
) -> PiecewisePolynomial:
    """Read mav_trajectory_generation YAML text into a PiecewisePolynomial.

    Segments may differ in N (lower ones are zero-padded) but must share D.
    ``start_time`` (s) is the first break; errors name ``source`` and the key path.
    """
    data = load_yaml(text, source)
    parsed = _parse_segments(data, _mav_segment, source)
    dims = {c.shape[1] for _, c in parsed}
    if len(dims) > 1:
        raise InvalidInputError(
            f"{source}: segments differ in D: {[c.shape[1] for _, c in parsed]}"
        )
    return _from_ns([ns for ns, _ in parsed], [c for _, c in parsed], start_time, outside)


def read_mav_yaml(
    path, *, start_time: float = 0.0, outside: Outside = "raise"
) -> PiecewisePolynomial:
    """Read a mav_trajectory_generation YAML file; see :func:`parse_mav_yaml`."""
    text = read_text(path, "mav YAML")
    return parse_mav_yaml(text, start_time=start_time, outside=outside, source=str(path))


# ---------------------------------------------------------------------- ROS JSON
_MAX_STAMP = 2.0**32  # ROS 1 time: the seconds are a uint32


def _ros_time(seconds_ns: int) -> dict:
    return {"secs": seconds_ns // _NS, "nsecs": seconds_ns % _NS}


def trajectory_to_ros_dict(
    trajectory: PiecewisePolynomial, *, frame_id: str = "world", stamp: float = 0.0, seq: int = 0
) -> dict:
    """``mav_planning_msgs/PolynomialTrajectory4D`` as a plain dictionary.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        3 axes (x, y, z; m) or 4 (and yaw; rad).
    frame_id : str, optional
        The header's frame (the trajectory is expressed in it; ENU for quadtraj).
    stamp : float, optional
        The header's stamp, seconds (ROS time at which the trajectory starts).
    seq : int, optional
        The header's sequence number.
    """
    traj = check_trajectory(trajectory)
    if traj.dimension not in (3, 4):
        raise InvalidInputError(
            f"PolynomialTrajectory4D holds x, y, z[, yaw]: `trajectory` must have 3 or 4 "
            f"axes; got {traj.dimension}"
        )
    st = as_number(stamp, "`stamp`")
    if not 0 <= st < _MAX_STAMP:
        raise InvalidInputError(
            f"`stamp` must be in [0, 2**32) s (ROS time, whole seconds in uint32); got {st:g}"
        )
    header = {"seq": int(seq), "stamp": _ros_time(round(st * _NS)), "frame_id": str(frame_id)}
    segments = []
    for i, ns in enumerate(_duration_ns(traj)):
        c = traj.coefficients[i]
        seg = {"header": dict(header), "num_coeffs": traj.degree + 1, "segment_time": _ros_time(ns)}
        for a, name in enumerate(("x", "y", "z", "yaw")):
            seg[name] = [float(v) for v in c[:, a]] if a < traj.dimension else []
        segments.append(seg)
    return {"header": header, "segments": segments}


def _ros_duration_ns(value: object, where: str) -> int:
    if not isinstance(value, dict):
        raise InvalidInputError(f"{where}: expected {{secs, nsecs}}, got {describe(value)}")
    secs = value.get("secs", value.get("sec"))
    nsecs = value.get("nsecs", value.get("nanosec"))
    for key, v in (("secs", secs), ("nsecs", nsecs)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise InvalidInputError(f"{where}.{key}: expected an integer >= 0, got {describe(v)}")
    total = secs * _NS + nsecs  # type: ignore[operator]  # both checked to be ints above
    if total > _MAX_NS:
        raise InvalidInputError(f"{where}: the segment time exceeds {_MAX_NS} ns")
    if total < 1:
        raise InvalidInputError(f"{where}: the segment time must be positive; got 0")
    return total


def _ros_segment(seg: object, where: str) -> tuple[int, np.ndarray]:
    if not isinstance(seg, dict):
        raise InvalidInputError(f"{where}: expected a PolynomialSegment4D mapping")
    missing = [k for k in ("num_coeffs", "segment_time", "x", "y", "z") if k not in seg]
    if missing:
        raise InvalidInputError(f"{where}: missing {', '.join(missing)}")
    n = seg["num_coeffs"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidInputError(
            f"{where}.num_coeffs: expected a positive integer, got {describe(n)}"
        )
    ns = _ros_duration_ns(seg["segment_time"], f"{where}.segment_time")
    axes = [number_list(seg[k], f"{where}.{k}", n) for k in ("x", "y", "z")]
    yaw = seg.get("yaw", [])
    if yaw:
        axes.append(number_list(yaw, f"{where}.yaw", n))
    return ns, np.array(axes).T


def ros_dict_to_trajectory(
    data: object, *, start_time: float = 0.0, outside: Outside = "raise", source: str = "<dict>"
) -> PiecewisePolynomial:
    """PiecewisePolynomial from a ``PolynomialTrajectory4D`` dictionary.

    Three axes when every ``yaw`` list is empty, four when none is; ``start_time`` (s)
    is the first break (the header stamp is not used).
    """
    parsed = _parse_segments(data, _ros_segment, source)
    dims = [c.shape[1] for _, c in parsed]
    if len(set(dims)) > 1:
        raise InvalidInputError(f"{source}: some segments have a yaw polynomial and some not")
    return _from_ns([ns for ns, _ in parsed], [c for _, c in parsed], start_time, outside)


def write_ros_json(
    trajectory: PiecewisePolynomial, path, *, frame_id: str = "world", stamp: float = 0.0
) -> None:
    """Write :func:`trajectory_to_ros_dict` as JSON (floats repr-exact) to ``path``."""
    data = trajectory_to_ros_dict(trajectory, frame_id=frame_id, stamp=stamp)
    atomic_write(path, json.dumps(data, indent=1) + "\n")


def read_ros_json(
    path, *, start_time: float = 0.0, outside: Outside = "raise"
) -> PiecewisePolynomial:
    """Read a ``PolynomialTrajectory4D`` JSON file; see :func:`ros_dict_to_trajectory`."""
    data = load_json(read_text(path, "ROS JSON"), str(path))
    return ros_dict_to_trajectory(data, start_time=start_time, outside=outside, source=str(path))
