"""ROS 2 bags: a trajectory sampled as ``nav_msgs/Path`` and
``trajectory_msgs/MultiDOFJointTrajectory``, written with ``rosbags`` (pure Python, no
ROS installation; the optional extra ``quadtraj[ros]``).

:func:`write_rosbag` samples the trajectory at ``rate_hz`` (the times of
:func:`quadtraj.io.setpoints.sample_setpoints`, ENU, yaw as the trajectory holds it) and
writes one rosbag2 folder (sqlite3 storage, CDR) with two messages, both stamped
``stamp`` (s):

* ``<prefix>/path``, ``nav_msgs/msg/Path``: one ``PoseStamped`` per sample, stamped
  ``stamp + t``, position in ``frame_id`` and the yaw as a quaternion about z;
* ``<prefix>/trajectory``, ``trajectory_msgs/msg/MultiDOFJointTrajectory`` with the one
  joint ``joint_name``: per sample a ``Transform`` (position, yaw quaternion), a
  ``Twist`` of velocities (linear m/s; angular z the yaw rate) and one of accelerations
  (m/s^2; angular z the yaw acceleration), ``time_from_start = t - t_0``.

* ``<prefix>/polynomial``, ``mav_planning_msgs/msg/PolynomialTrajectory4D``: the
  polynomial itself, one ``PolynomialSegment4D`` per segment (coefficients ascending,
  ``segment_time`` in whole nanoseconds; the layout of :mod:`quadtraj.io.mav`'s
  ``ros-json``). ``rosbags`` does not ship this type; it is registered from its
  definition (:data:`MAV_PLANNING_MSGS`), which a reader needs too.

:func:`read_rosbag` reads all three back. Positions, velocities, accelerations and
the polynomial's coefficients come back bit for bit (CDR float64); times and segment
durations to the nanosecond (``builtin_interfaces`` stores whole nanoseconds); yaw
from its quaternion to rounding (about 1e-16 rad), in ``(-pi, pi]``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._checks import describe, require_nonnegative, require_positive
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from ._common import check_trajectory, constant_yaw
from .files import check_output_path

__all__: list[str] = []

_PATH, _TRAJ = "nav_msgs/msg/Path", "trajectory_msgs/msg/MultiDOFJointTrajectory"
_POLY, _SEG = (
    "mav_planning_msgs/msg/PolynomialTrajectory4D",
    "mav_planning_msgs/msg/PolynomialSegment4D",
)

MAV_PLANNING_MSGS = {
    _SEG: "std_msgs/Header header\nint32 num_coeffs\nbuiltin_interfaces/Duration segment_time\n"
    "float64[] x\nfloat64[] y\nfloat64[] z\nfloat64[] yaw\n",
    _POLY: "std_msgs/Header header\nmav_planning_msgs/PolynomialSegment4D[] segments\n",
}
"""The two mav_planning_msgs definitions (ROS 2 field types) the bag's polynomial uses."""


def _rosbags():
    try:
        from rosbags.rosbag2 import Reader, Writer
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError as exc:
        raise ImportError("ROS 2 bags need rosbags: pip install 'quadtraj[ros]'") from exc
    ts = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in MAV_PLANNING_MSGS.items():
        ts.register(get_types_from_msg(text, name))
    return Reader, Writer, ts


@dataclass(frozen=True, eq=False)
class RosbagTrajectory:
    """What :func:`read_rosbag` returns.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, s (``stamp`` plus ``time_from_start``).
    position, velocity, acceleration : ndarray, shape (N, 3)
        From the MultiDOFJointTrajectory, ENU, m, m/s, m/s^2.
    yaw, yaw_rate, yaw_acceleration : ndarray, shape (N,)
        rad, rad/s, rad/s^2.
    path_t, path_position, path_yaw : ndarray
        The nav_msgs/Path poses: stamps (s), positions (N, 3) and yaws.
    polynomial : PiecewisePolynomial
        The PolynomialTrajectory4D, its first break at the header stamp (s).
    frame_id, joint_name : str
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    yaw_acceleration: np.ndarray
    path_t: np.ndarray
    path_position: np.ndarray
    path_yaw: np.ndarray
    polynomial: PiecewisePolynomial
    frame_id: str
    joint_name: str


def _ns(seconds: float) -> tuple[int, int]:
    total = round(seconds * 1e9)
    return total // 1_000_000_000, total % 1_000_000_000


def _samples(traj: PiecewisePolynomial, rate_hz: float, yaw_if_missing):
    from .setpoints import sample_times

    t = sample_times(traj.start_time, traj.end_time, require_positive("rate_hz", rate_hz), True)
    d = [traj(t, k) for k in range(3)]
    if traj.dimension == 4:
        yaw = [dk[:, 3] for dk in d]
    elif traj.dimension == 3:
        y0 = constant_yaw(yaw_if_missing, "rosbag2")
        yaw = [np.full(t.shape, y0), np.zeros(t.shape), np.zeros(t.shape)]
    else:
        raise InvalidInputError(
            f"a ROS 2 bag needs x, y, z[, yaw]: `trajectory` must have 3 or 4 axes; "
            f"got {traj.dimension}"
        )
    return t, [dk[:, :3] for dk in d], yaw


def write_rosbag(
    trajectory: PiecewisePolynomial,
    path,
    *,
    rate_hz: float = 50.0,
    frame_id: str = "map",
    stamp: float = 0.0,
    joint_name: str = "base_link",
    topic_prefix: str = "/quadtraj",
    yaw_if_missing: float | None = 0.0,
) -> Path:
    """Write ``trajectory`` sampled at ``rate_hz`` into a new rosbag2 folder ``path``.

    See the module notes for the topics and messages. ``path`` must not exist yet
    (rosbag2 writes a folder); the bag is written into a temporary folder beside it
    and renamed onto ``path`` when complete, so a failed write leaves nothing. Returns
    the folder.
    """
    _, Writer, ts = _rosbags()
    traj = check_trajectory(trajectory)
    out = _new_bag_path(path)
    stamp = require_nonnegative("stamp", stamp)
    if stamp + traj.duration >= _MAX_STAMP_S:
        raise InvalidInputError(
            f"`stamp` + the trajectory's duration must be below {_MAX_STAMP_S} s (ROS 2's "
            f"int32 seconds); got {describe(stamp)} + {describe(traj.duration)}"
        )
    t, derivatives, yaws = _samples(traj, rate_hz, yaw_if_missing)
    msg = _Messages(ts.types, frame_id)
    messages = (
        (f"{topic_prefix}/path", _PATH, msg.path(stamp, t, derivatives[0], yaws[0])),
        (
            f"{topic_prefix}/trajectory",
            _TRAJ,
            msg.joint_trajectory(stamp, joint_name, t, derivatives, yaws),
        ),
        (
            f"{topic_prefix}/polynomial",
            _POLY,
            _polynomial_message(traj, ts.types, msg.header(stamp)),
        ),
    )
    _write_bag(out, messages, round(stamp * 1e9), Writer, ts)
    return out


def _new_bag_path(path) -> Path:
    """``path`` as a Path, checked: it must not exist (rosbag2 writes a new folder)."""
    out = Path(path)
    if out.exists():
        raise InvalidInputError(f"rosbag2 output {str(out)!r} exists; rosbag2 writes a new folder")
    return check_output_path(out, "rosbag2 output")


class _Messages:
    """Builds the ROS 2 messages of the bag from rosbags' type store ``types``."""

    def __init__(self, types, frame_id: str) -> None:
        self.types, self.frame_id = types, frame_id

    def header(self, s: float):
        """A header stamped ``s`` seconds, in the bag's frame."""
        M = self.types
        return M["std_msgs/msg/Header"](
            stamp=M["builtin_interfaces/msg/Time"](*_ns(s)), frame_id=self.frame_id
        )

    def vector(self, v):
        """A ``Vector3`` of the first three entries of ``v``."""
        return self.types["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def yaw_quaternion(self, a: float):
        """The rotation by the yaw ``a`` (rad) about z, as a ``Quaternion``."""
        return self.types["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=float(np.sin(a / 2)), w=float(np.cos(a / 2))
        )

    def path(self, stamp: float, t, pos, yaw):
        """The ``nav_msgs/Path`` of the sampled poses, stamped from ``stamp`` on."""
        M = self.types
        poses = [
            M["geometry_msgs/msg/PoseStamped"](
                header=self.header(stamp + tk - t[0]),
                pose=M["geometry_msgs/msg/Pose"](
                    position=M["geometry_msgs/msg/Point"](
                        x=float(p[0]), y=float(p[1]), z=float(p[2])
                    ),
                    orientation=self.yaw_quaternion(a),
                ),
            )
            for tk, p, a in zip(t, pos, yaw, strict=True)
        ]
        return M[_PATH](header=self.header(stamp), poses=poses)

    def joint_trajectory(self, stamp: float, joint_name: str, t, derivatives, yaws):
        """The ``MultiDOFJointTrajectory`` of positions, velocities and accelerations."""
        M = self.types
        vec, quat = self.vector, self.yaw_quaternion
        points = [
            M["trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"](
                transforms=[M["geometry_msgs/msg/Transform"](translation=vec(p), rotation=quat(a))],
                velocities=[M["geometry_msgs/msg/Twist"](linear=vec(v), angular=vec([0, 0, w]))],
                accelerations=[M["geometry_msgs/msg/Twist"](linear=vec(c), angular=vec([0, 0, e]))],
                time_from_start=M["builtin_interfaces/msg/Duration"](*_ns(tk - t[0])),
            )
            for tk, p, v, c, a, w, e in zip(t, *derivatives, *yaws, strict=True)
        ]
        return M[_TRAJ](header=self.header(stamp), joint_names=[joint_name], points=points)


_MAX_STAMP_S = 2**31 - 1
"""ROS 2 time stamps hold their seconds in an int32."""


def _write_bag(out: Path, messages, stamp_ns: int, Writer, ts) -> None:
    """Write the bag into a temporary folder beside ``out``, then rename it onto ``out``."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        bag = tmp / out.name
        with Writer(bag, version=8) as writer:
            for topic, msgtype, msg in messages:
                conn = writer.add_connection(topic, msgtype, typestore=ts)
                writer.write(conn, stamp_ns, ts.serialize_cdr(msg, msgtype))
        os.rename(bag, out)  # refused if something appeared at ``out`` meanwhile
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _polynomial_message(traj: PiecewisePolynomial, M, header):
    """The PolynomialTrajectory4D of ``traj`` (via quadtraj.io.mav's ROS dictionary)."""
    from .mav import trajectory_to_ros_dict

    data = trajectory_to_ros_dict(traj, frame_id=header.frame_id)
    segments = [
        M[_SEG](
            header=header,
            num_coeffs=seg["num_coeffs"],
            segment_time=M["builtin_interfaces/msg/Duration"](
                seg["segment_time"]["secs"], seg["segment_time"]["nsecs"]
            ),
            **{a: np.array(seg[a], dtype=np.float64) for a in ("x", "y", "z", "yaw")},
        )
        for seg in data["segments"]
    ]
    return M[_POLY](header=header, segments=segments)


def _polynomial_from(msg, start_time: float) -> PiecewisePolynomial:
    from .mav import ros_dict_to_trajectory

    segments = [
        {
            "num_coeffs": int(seg.num_coeffs),
            "segment_time": {
                "sec": int(seg.segment_time.sec),
                "nanosec": int(seg.segment_time.nanosec),
            },
            **{a: np.asarray(getattr(seg, a)).tolist() for a in ("x", "y", "z", "yaw")},
        }
        for seg in msg.segments
    ]
    return ros_dict_to_trajectory(
        {"segments": segments}, start_time=start_time, source="PolynomialTrajectory4D"
    )


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _yaw(q) -> float:
    return float(2.0 * np.arctan2(q.z, q.w) + 0.0)


def read_rosbag(path, *, topic_prefix: str = "/quadtraj") -> RosbagTrajectory:
    """Read a bag written by :func:`write_rosbag` (see the module notes for the precision)."""
    Reader, _, ts = _rosbags()
    if not Path(path).is_dir():
        raise InvalidInputError(f"rosbag2 folder not found: {str(path)!r}")
    found = {}
    with Reader(path) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic.rsplit("/", 1)[0] == topic_prefix:
                found[conn.topic.rsplit("/", 1)[1]] = ts.deserialize_cdr(raw, conn.msgtype)
    missing = [k for k in ("path", "trajectory", "polynomial") if k not in found]
    if missing:
        raise InvalidInputError(f"{path}: no {topic_prefix}/{missing[0]} message in the bag")
    tr, pa = found["trajectory"], found["path"]
    t0 = _seconds(tr.header.stamp)
    pts = tr.points
    xyz = lambda v: [v.x, v.y, v.z]  # noqa: E731
    return RosbagTrajectory(
        t=np.array([t0 + _seconds(p.time_from_start) for p in pts]),
        position=np.array([xyz(p.transforms[0].translation) for p in pts]),
        velocity=np.array([xyz(p.velocities[0].linear) for p in pts]),
        acceleration=np.array([xyz(p.accelerations[0].linear) for p in pts]),
        yaw=np.array([_yaw(p.transforms[0].rotation) for p in pts]),
        yaw_rate=np.array([p.velocities[0].angular.z for p in pts]),
        yaw_acceleration=np.array([p.accelerations[0].angular.z for p in pts]),
        path_t=np.array([_seconds(p.header.stamp) for p in pa.poses]),
        path_position=np.array([xyz(p.pose.position) for p in pa.poses]),
        path_yaw=np.array([_yaw(p.pose.orientation) for p in pa.poses]),
        polynomial=_polynomial_from(
            found["polynomial"], _seconds(found["polynomial"].header.stamp)
        ),
        frame_id=tr.header.frame_id,
        joint_name=tr.joint_names[0],
    )


def read_rosbag_polynomial(path, *, topic_prefix: str = "/quadtraj") -> PiecewisePolynomial:
    """The PolynomialTrajectory4D of a bag written by :func:`write_rosbag`."""
    return read_rosbag(path, topic_prefix=topic_prefix).polynomial
