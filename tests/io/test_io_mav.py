"""mav_trajectory_generation YAML and the PolynomialTrajectory4D JSON: golden, round trips."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from quadtraj.errors import InvalidInputError
from quadtraj.io.mav import (
    format_mav_yaml,
    parse_mav_yaml,
    read_mav_yaml,
    read_ros_json,
    ros_dict_to_trajectory,
    trajectory_to_ros_dict,
    write_mav_yaml,
    write_ros_json,
)
from quadtraj.planning import plan
from quadtraj.polynomial import PiecewisePolynomial

DATA = Path(__file__).parent / "data"


def course(dim: int = 4) -> PiecewisePolynomial:
    nodes = np.array(
        [
            [0.0426, -0.0743, -0.5, 0.0],
            [1.3905, 1.2813, 0.25, 0.4],
            [1.7822, 2.3309, 0.75, -0.2],
            [3.4758, 3.4679, 0.0, 1.0],
        ]
    )
    return plan(nodes[:, :dim], [0.0, 1.9557, 3.0, 5.9999], order="snap").trajectory


def wild(seed: int = 3) -> PiecewisePolynomial:
    """Coefficients spanning 40 decades, to test that no digit is lost."""
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(3, 6, 5)) * 10.0 ** rng.integers(-20, 20, size=(3, 6, 5))
    return PiecewisePolynomial([0.0, 0.123456789, 2.5, 7.75], c)


def test_golden_mav_yaml_reads_as_written_by_hand():
    traj = read_mav_yaml(DATA / "mav_tiny.yaml")
    np.testing.assert_array_equal(traj.breaks, [0.0, 1.5, 1.75])
    np.testing.assert_array_equal(traj.coefficients[0], [[1, -2], [0.5, 0], [1e-5, 0.25]])
    np.testing.assert_array_equal(traj.coefficients[1], [[2.25, -1.4375], [-1, 0.75], [0, 0]])
    assert traj(1.5)[0] == 2.25 and traj(1.0)[1] == -2.0 + 0.25


def test_mav_yaml_layout_is_what_yaml_io_reads():
    text = format_mav_yaml(course())
    data = yaml.safe_load(text)
    seg = data["segments"][1]
    assert set(seg) == {"N", "D", "time", "coefficients"}
    assert (seg["N"], seg["D"], seg["time"]) == (8, 4, 1_044_300_000)
    assert len(seg["coefficients"]) == 4 and all(len(r) == 8 for r in seg["coefficients"])
    assert "# [ns]" in text


def test_mav_yaml_round_trip_is_exact(tmp_path):
    traj = wild()
    path = tmp_path / "t.yaml"
    write_mav_yaml(traj, path)
    back = read_mav_yaml(path, start_time=2.0)
    np.testing.assert_array_equal(back.coefficients, traj.coefficients)
    # breaks are rounded to whole nanoseconds, from the breaks (no accumulation)
    np.testing.assert_allclose(back.breaks - 2.0, traj.breaks, rtol=0, atol=0.5e-9)
    assert back.breaks[-1] == 2.0 + 7.75


def test_mav_yaml_numbers_never_read_as_text():
    c = np.zeros((1, 2, 1))
    c[0, :, 0] = [1e-5, 1e16]
    data = yaml.safe_load(format_mav_yaml(PiecewisePolynomial([0.0, 1.0], c)))
    assert data["segments"][0]["coefficients"] == [[1e-5, 1e16]]


def test_mav_yaml_errors_name_the_key_path():
    good = format_mav_yaml(course())
    with pytest.raises(InvalidInputError, match=r"m\.yaml: segments\[0\]: missing time"):
        parse_mav_yaml(good.replace("time:", "tim:", 1), source="m.yaml")
    bad = good.replace("N: 8", "N: 7", 1)
    with pytest.raises(
        InvalidInputError, match=r"segments\[0\]\.coefficients\[0\]: expected 7 numbers, got 8"
    ):
        parse_mav_yaml(bad)
    with pytest.raises(InvalidInputError, match=r"segments\[2\]\.time: expected a positive"):
        parse_mav_yaml(good.replace("time: 2999900000", "time: 0"))
    with pytest.raises(InvalidInputError, match="`segments` list"):
        parse_mav_yaml("foo: 1\n")
    with pytest.raises(InvalidInputError, match="`start_time` must be finite"):
        parse_mav_yaml(good, start_time=float("nan"))
    with pytest.raises(InvalidInputError, match="1 ns"):
        format_mav_yaml(PiecewisePolynomial([0.0, 1e-10], np.ones((1, 1, 1))))


def test_ros_dict_matches_the_message_definition():
    msg = trajectory_to_ros_dict(course(), frame_id="map", stamp=12.25)
    assert msg["header"] == {
        "seq": 0,
        "stamp": {"secs": 12, "nsecs": 250_000_000},
        "frame_id": "map",
    }
    seg = msg["segments"][0]
    assert set(seg) == {"header", "num_coeffs", "segment_time", "x", "y", "z", "yaw"}
    assert seg["num_coeffs"] == 8
    assert seg["segment_time"] == {"secs": 1, "nsecs": 955_700_000}
    np.testing.assert_array_equal(seg["yaw"], course().coefficients[0, :, 3])


def test_ros_json_round_trip(tmp_path):
    for dim in (3, 4):
        traj = course(dim)
        path = tmp_path / f"t{dim}.json"
        write_ros_json(traj, path)
        msg = json.loads(path.read_text())
        assert (msg["segments"][0]["yaw"] == []) == (dim == 3)
        back = read_ros_json(path)
        assert back.dimension == dim
        np.testing.assert_array_equal(back.coefficients, traj.coefficients)
        np.testing.assert_allclose(back.breaks, traj.breaks, atol=0.5e-9, rtol=0)


def test_ros_dict_accepts_ros2_names_and_rejects_bad_segments():
    msg = trajectory_to_ros_dict(course())
    for seg in msg["segments"]:
        st = seg.pop("segment_time")
        seg["segment_time"] = {"sec": st["secs"], "nanosec": st["nsecs"]}
    back = ros_dict_to_trajectory(msg)
    np.testing.assert_allclose(back.breaks, [0.0, 1.9557, 3.0, 5.9999], atol=1e-12)
    msg["segments"][1]["yaw"] = []
    with pytest.raises(InvalidInputError, match="some segments have a yaw"):
        ros_dict_to_trajectory(msg)
    msg["segments"][1]["x"] = msg["segments"][1]["x"][:5]
    with pytest.raises(InvalidInputError, match=r"segments\[1\]\.x: expected 8 numbers, got 5"):
        ros_dict_to_trajectory(msg, source="r.json")
    with pytest.raises(InvalidInputError, match="3 or 4 axes; got 5"):
        trajectory_to_ros_dict(wild())


@pytest.mark.parametrize("stamp", [2.0**32, 1e300, 10**400, -1.0, float("inf")])
def test_ros_stamp_outside_ros_time_is_refused_by_name(stamp):
    with pytest.raises(InvalidInputError, match="`stamp`"):
        trajectory_to_ros_dict(course(), stamp=stamp)


def test_ros_stamp_just_below_the_uint32_seconds_is_written():
    stamp = 2.0**32 - 1.0
    msg = trajectory_to_ros_dict(course(), stamp=stamp)
    assert msg["segments"][0]["header"]["stamp"] == {"secs": 2**32 - 1, "nsecs": 0}
