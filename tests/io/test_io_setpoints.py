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

NODES = np.array(
    [[0.0, 0.0, 1.0, 0.0], [2.0, 1.0, 1.5, 2.5], [0.0, 2.0, 1.0, 4.0], [-1.0, 0.5, 0.5, -3.5]]
)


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
    # the yaw is PX4's heading (tested against PX4's formula below), wrapped
    assert ned.yaw.min() >= -np.pi and ned.yaw.max() < np.pi
    h = ned.t[1] - ned.t[0]
    unwrapped = np.unwrap(ned.yaw)
    np.testing.assert_allclose(
        ned.yaw_rate[1:-1], (unwrapped[2:] - unwrapped[:-2]) / (2 * h), rtol=1e-3, atol=1e-3
    )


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


# ---------------------------------------------------------------------- PX4's heading
def px4_body_z_to_attitude(body_z, yaw_sp):
    """PX4's ControlMath::bodyzToAttitude, written out (NED world, FRD body).

    y_C = (-sin yaw, cos yaw, 0); body_x = y_C x body_z, negated when body_z(2) < 0;
    body_y = body_z x body_x; the columns of R are body_x, body_y, body_z.
    """
    z = body_z / np.linalg.norm(body_z)
    y_c = np.array([-np.sin(yaw_sp), np.cos(yaw_sp), 0.0])
    x = np.cross(y_c, z)
    if z[2] < 0:
        x = -x
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])


def _tilted_course(scale: float) -> PiecewisePolynomial:
    nodes = NODES.copy()
    nodes[:, :2] *= scale
    return plan(nodes, [0.0, 1.5, 4.5, 6.0], order="snap").trajectory


@pytest.mark.parametrize("scale", [0.3, 1.0, 2.0])
def test_ned_yaw_makes_px4_build_quadtrajs_attitude(scale):
    from quadtraj.io.setpoints import GRAVITY
    from quadtraj.references import PolynomialReference
    from quadtraj.vehicle.flatness import flat_to_state
    from quadtraj.vehicle.params import PAPER_VEHICLE

    assert PAPER_VEHICLE.gravity == GRAVITY
    traj = _tilted_course(scale)
    ned = sample_setpoints(traj, 50.0, frame="NED")
    ours = flat_to_state(PolynomialReference(traj).sample(ned.t), PAPER_VEHICLE).rotation
    tilt, worst_old = [], 0.0
    for i in range(ned.t.size):
        thrust_ned = ned.acceleration[i] - np.array([0.0, 0.0, GRAVITY])  # a - g, NED
        expected = ENU_TO_NED @ ours[i] @ FRD_TO_FLU  # quadtraj's attitude, NED/FRD
        R = px4_body_z_to_attitude(-thrust_ned, ned.yaw[i])
        np.testing.assert_allclose(R, expected, atol=1e-9)
        # the level-flight formula pi/2 - yaw is what PX4 would get wrong
        enu_yaw = traj(ned.t[i])[3]
        R_old = px4_body_z_to_attitude(-thrust_ned, np.pi / 2 - enu_yaw)
        angle = np.arccos(np.clip((np.trace(R_old.T @ expected) - 1) / 2, -1, 1))
        worst_old = max(worst_old, angle)
        tilt.append(np.arccos(-thrust_ned[2] / np.linalg.norm(thrust_ned)))
    if max(tilt) > np.radians(20):  # quadtraj's ZXY yaw is not PX4's heading under tilt
        assert np.degrees(worst_old) > 1.0


def test_ned_yaw_is_the_level_formula_in_level_flight_and_its_rate_is_the_derivative():
    slow = plan(NODES * [0.01, 0.01, 0.0, 1.0], [0.0, 15.0, 45.0, 60.0]).trajectory
    ned = sample_setpoints(slow, 20.0, frame="NED")
    enu = sample_setpoints(slow, 20.0)
    diff = (ned.yaw - enu_to_ned_yaw(enu.yaw) + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(diff).max() < 1e-4  # tilt below 1e-4 rad
    fast = sample_setpoints(_tilted_course(2.0), 2000.0, frame="NED")
    h = 1 / 2000.0
    y = np.unwrap(fast.yaw)
    np.testing.assert_allclose(fast.yaw_rate[1:-1], (y[2:] - y[:-2]) / (2 * h), atol=2e-3)


def test_ned_heading_is_undefined_in_free_fall():
    from quadtraj.io.setpoints import GRAVITY

    fall = PiecewisePolynomial([0.0, 1.0], [[[0, 0, 10, 0], [0, 0, 0, 0], [0, 0, -GRAVITY / 2, 0]]])
    with pytest.raises(InvalidInputError, match=r"PX4 heading undefined at time 0\.0 s"):
        sample_setpoints(fall, 10.0, frame="NED")
