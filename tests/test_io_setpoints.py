"""Sampled setpoints CSV: sampling, the PX4 NED conversion, the file round trip."""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.io.setpoints import (
    enu_to_ned_yaw,
    format_setpoints_csv,
    parse_setpoints_csv,
    read_setpoints_csv,
    sample_setpoints,
    setpoints_header,
    write_setpoints_csv,
)
from quadtraj.planning import plan
from quadtraj.polynomial import PiecewisePolynomial

NODES = np.array([[0.0, 0.0, 1.0, 0.0], [2.0, 1.0, 1.5, 2.5], [0.0, 2.0, 1.0, 4.0],
                  [-1.0, 0.5, 0.5, -3.5]])


def course() -> PiecewisePolynomial:
    return plan(NODES, [0.0, 1.5, 4.5, 6.0], order="snap").trajectory


def test_samples_follow_the_rate_and_end_on_the_final_state():
    traj = course()
    sp = sample_setpoints(traj, 40.0)
    np.testing.assert_allclose(np.diff(sp.t), 1 / 40, rtol=0, atol=1e-12)
    assert sp.t[0] == 0.0 and sp.t[-1] == 6.0 and sp.t.size == 241
    sp7 = sample_setpoints(traj, 7.3)  # 6 s is not on a 1/7.3 s grid
    assert sp7.t[-1] == 6.0 and np.isclose(sp7.t[-2], 43 / 7.3)
    sp7u = sample_setpoints(traj, 7.3, include_end=False)
    assert sp7u.t[-1] == pytest.approx(43 / 7.3) and np.allclose(np.diff(sp7u.t), 1 / 7.3)


def test_enu_values_and_derivatives_by_finite_differences():
    traj = course()
    sp = sample_setpoints(traj, 1000.0)
    np.testing.assert_array_equal(sp.position, traj(sp.t)[:, :3])
    np.testing.assert_array_equal(sp.yaw, traj(sp.t)[:, 3])
    h = sp.t[1] - sp.t[0]
    fd_v = (sp.position[2:] - sp.position[:-2]) / (2 * h)
    fd_a = (sp.velocity[2:] - sp.velocity[:-2]) / (2 * h)
    np.testing.assert_allclose(sp.velocity[1:-1], fd_v, atol=1e-4)
    np.testing.assert_allclose(sp.acceleration[1:-1], fd_a, atol=1e-3)
    np.testing.assert_allclose(sp.yaw_rate[1:-1], (sp.yaw[2:] - sp.yaw[:-2]) / (2 * h), atol=1e-4)


def test_ned_conversion_swaps_axes_flips_z_and_turns_yaw():
    traj = course()
    enu = sample_setpoints(traj, 200.0)
    ned = sample_setpoints(traj, 200.0, frame="NED")
    for v in ("position", "velocity", "acceleration"):
        a, b = getattr(enu, v), getattr(ned, v)
        np.testing.assert_array_equal(b[:, 0], a[:, 1])
        np.testing.assert_array_equal(b[:, 1], a[:, 0])
        np.testing.assert_array_equal(b[:, 2], -a[:, 2])
    # the ENU heading vector (cos, sin) is (north, east) = (sin, cos) in NED
    expected = np.arctan2(np.cos(enu.yaw), np.sin(enu.yaw))
    diff = (ned.yaw - expected + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(diff, 0.0, atol=1e-12)
    assert ned.yaw.min() >= -np.pi and ned.yaw.max() < np.pi
    np.testing.assert_array_equal(ned.yaw_rate, -enu.yaw_rate)
    h = ned.t[1] - ned.t[0]
    unwrapped = np.unwrap(ned.yaw)
    np.testing.assert_allclose(ned.yaw_rate[1:-1], (unwrapped[2:] - unwrapped[:-2]) / (2 * h),
                               atol=1e-3)


def test_ned_yaw_of_east_is_ninety_degrees():
    assert enu_to_ned_yaw(0.0) == pytest.approx(np.pi / 2)  # facing east
    assert enu_to_ned_yaw(np.pi / 2) == pytest.approx(0.0)  # facing north
    assert enu_to_ned_yaw(np.pi) == pytest.approx(-np.pi / 2)  # facing west


def test_header_names_frames_and_units():
    assert setpoints_header("ENU") == (
        "t[s],x_east[m],y_north[m],z_up[m],vx_east[m/s],vy_north[m/s],vz_up[m/s],"
        "ax_east[m/s^2],ay_north[m/s^2],az_up[m/s^2],yaw_enu[rad],yaw_rate_enu[rad/s]"
    )
    assert setpoints_header("NED").startswith("t[s],x_north[m],y_east[m],z_down[m]")


@pytest.mark.parametrize("frame", ["ENU", "NED"])
def test_file_round_trip_is_exact(tmp_path, frame):
    path = tmp_path / "sp.csv"
    sp = write_setpoints_csv(course(), path, rate_hz=50.0, frame=frame)
    back = read_setpoints_csv(path)
    assert back.frame == frame
    np.testing.assert_array_equal(back.table(), sp.table())
    assert path.read_text().splitlines()[0] == setpoints_header(frame)


def test_three_axes_get_a_constant_yaw_or_an_error():
    traj = course().select(slice(0, 3))
    sp = sample_setpoints(traj, 10.0, yaw_if_missing=0.5)
    np.testing.assert_array_equal(sp.yaw, 0.5)
    np.testing.assert_array_equal(sp.yaw_rate, 0.0)
    with pytest.raises(InvalidInputError, match=r"3 axes.*yaw_if_missing"):
        sample_setpoints(traj, 10.0, yaw_if_missing=None)
    with pytest.raises(InvalidInputError, match="`yaw_if_missing` must be an array of numbers"):
        sample_setpoints(traj, 10.0, yaw_if_missing="east")
    with pytest.raises(InvalidInputError, match="`yaw_if_missing` must be finite"):
        sample_setpoints(traj, 10.0, yaw_if_missing=float("inf"))


def test_bad_input():
    traj = course()
    with pytest.raises(InvalidInputError, match="rate_hz"):
        sample_setpoints(traj, 0.0)
    with pytest.raises(InvalidInputError, match="`frame` must be one of"):
        sample_setpoints(traj, 10.0, frame="NWU")
    with pytest.raises(InvalidInputError, match="3 or 4 axes; got 2"):
        sample_setpoints(traj.select([0, 1]), 10.0)
    text = format_setpoints_csv(sample_setpoints(traj, 2.0))
    lines = text.splitlines()
    lines[2] = lines[2].rsplit(",", 1)[0]
    with pytest.raises(InvalidInputError, match=r"s\.csv: row 3: expected 12 numbers, got 11"):
        parse_setpoints_csv("\n".join(lines), source="s.csv")
    with pytest.raises(InvalidInputError, match="line 1: expected the ENU or NED"):
        parse_setpoints_csv("t,x,y\n1,2,3\n")
