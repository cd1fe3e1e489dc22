"""ROS 2 bags through rosbags; skipped with the reason when rosbags is not installed."""

from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.planning import plan

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("rosbags") is None,
    reason="rosbags is not installed (pip install 'quadtraj[ros]')",
)

NODES = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 0.5, 1.5, 2.0], [2.0, 1.0, 1.0, 3.5]])


def course():
    return plan(NODES, [0.25, 1.5, 3.0]).trajectory


def test_round_trip_is_exact(tmp_path):
    from quadtraj.io.rosbag import read_rosbag, write_rosbag

    traj = course()
    bag = write_rosbag(traj, tmp_path / "bag", rate_hz=20.0, frame_id="world", stamp=100.0)
    back = read_rosbag(bag)
    assert back.frame_id == "world" and back.joint_name == "base_link"
    t = traj.start_time + np.arange(back.t.size) / 20.0
    t[-1] = min(t[-1], traj.end_time)
    assert back.t.size == 56 and t[-1] == traj.end_time
    np.testing.assert_allclose(back.t, 100.0 + t - t[0], rtol=0, atol=1e-9)  # whole ns
    for k, got in enumerate((back.position, back.velocity, back.acceleration)):
        np.testing.assert_array_equal(got, traj(t, k)[:, :3])  # float64, bit for bit
    np.testing.assert_array_equal(back.yaw_rate, traj(t, 1)[:, 3])
    np.testing.assert_array_equal(back.yaw_acceleration, traj(t, 2)[:, 3])
    wrapped = (traj(t)[:, 3] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(np.cos(back.yaw - wrapped), 1.0, atol=1e-15)
    np.testing.assert_array_equal(back.path_position, back.position)
    np.testing.assert_allclose(back.path_t, back.t, atol=1e-9)
    np.testing.assert_allclose(back.path_yaw, back.yaw, atol=1e-15)
    # the polynomial itself: coefficients bit for bit, breaks to the nanosecond
    np.testing.assert_array_equal(back.polynomial.coefficients, traj.coefficients)
    np.testing.assert_allclose(
        back.polynomial.breaks, traj.breaks - traj.start_time + 100.0, rtol=0, atol=1e-9
    )


def test_bag_is_read_by_rosbags_own_reader(tmp_path):
    from rosbags.rosbag2 import Reader

    from quadtraj.io.rosbag import write_rosbag

    write_rosbag(course(), tmp_path / "bag")
    with Reader(tmp_path / "bag") as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert reader.message_count == 3
    assert topics == {
        "/quadtraj/path": "nav_msgs/msg/Path",
        "/quadtraj/trajectory": "trajectory_msgs/msg/MultiDOFJointTrajectory",
        "/quadtraj/polynomial": "mav_planning_msgs/msg/PolynomialTrajectory4D",
    }


def test_errors(tmp_path):
    from quadtraj.io.rosbag import read_rosbag, write_rosbag

    (tmp_path / "there").mkdir()
    with pytest.raises(InvalidInputError, match="exists; rosbag2 writes a new folder"):
        write_rosbag(course(), tmp_path / "there")
    with pytest.raises(InvalidInputError, match="rosbag2 folder not found"):
        read_rosbag(tmp_path / "none")
    with pytest.raises(InvalidInputError, match="`rate_hz`"):
        write_rosbag(course(), tmp_path / "b", rate_hz=0.0)


def test_a_failed_write_leaves_no_bag_and_no_temporary(tmp_path, monkeypatch):
    from rosbags.rosbag2 import Writer

    from quadtraj.io.rosbag import read_rosbag, write_rosbag

    real, calls = Writer.write, []

    def fails_on_the_second_message(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Writer, "write", fails_on_the_second_message)
    with pytest.raises(OSError, match="No space left"):
        write_rosbag(course(), tmp_path / "bag")
    assert len(calls) == 2 and os.listdir(tmp_path) == []
    monkeypatch.setattr(Writer, "write", real)
    assert read_rosbag(write_rosbag(course(), tmp_path / "bag")).t.size > 0
    assert os.listdir(tmp_path) == ["bag"]
    with pytest.raises(InvalidInputError, match=r"`stamp` \+ the trajectory's duration"):
        write_rosbag(course(), tmp_path / "late", stamp=2.0**31)
    with pytest.raises(InvalidInputError, match="No such file or directory"):
        write_rosbag(course(), tmp_path / "no" / "bag")


def test_cli_exports_a_bag_by_its_suffixless_name(tmp_path, capsys):
    import json

    from quadtraj.cli import main
    from quadtraj.io.rosbag import read_rosbag
    from quadtraj.io.trajectory_json import read_trajectory

    src = tmp_path / "t.json"
    assert main(["plan", "examples/missions/paper_sine_cosine.yaml", "-o", str(src), "-q"]) == 0
    capsys.readouterr()
    assert main(["export", str(src), "-o", str(tmp_path / "bag"), "--rate", "10", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["format"] == "rosbag2" and s["bytes"] > 0
    back, traj = read_rosbag(tmp_path / "bag"), read_trajectory(src)
    t = traj.start_time + np.arange(back.t.size) / 10.0  # the sample times, not the ns stamps
    np.testing.assert_array_equal(back.position, traj(np.minimum(t, traj.end_time))[:, :3])


def test_three_axes_get_a_constant_yaw_and_keep_three_in_the_polynomial(tmp_path):
    from quadtraj.io.rosbag import read_rosbag, write_rosbag

    traj = plan(NODES[:, :3], [0.0, 1.0, 2.0]).trajectory
    back = read_rosbag(write_rosbag(traj, tmp_path / "bag", yaw_if_missing=0.5))
    np.testing.assert_allclose(back.yaw, 0.5, atol=1e-15)
    assert np.all(back.yaw_rate == 0.0)
    assert back.polynomial.dimension == 3
    np.testing.assert_array_equal(back.polynomial.coefficients, traj.coefficients)


def test_a_bag_is_a_trajectory_input_of_the_cli(tmp_path, capsys):
    import json

    from quadtraj.cli import main
    from quadtraj.io.rosbag import write_rosbag

    traj = course()
    write_rosbag(traj, tmp_path / "bag")
    code = main(
        [
            "export",
            str(tmp_path / "bag"),
            "--format",
            "json",
            "-o",
            str(tmp_path / "back.json"),
            "--json",
            "-q",
        ]
    )
    assert code == 0 and json.loads(capsys.readouterr().out)["input_kind"] == "rosbag2"
    from quadtraj.io.trajectory_json import read_trajectory

    np.testing.assert_array_equal(
        read_trajectory(tmp_path / "back.json").coefficients, traj.coefficients
    )
