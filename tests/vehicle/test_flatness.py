"""The flatness map against finite differences and an open-loop flight."""

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.polynomial import PiecewisePolynomial
from quadtraj.references import HelixReference, PolynomialReference
from quadtraj.vehicle.dynamics import integrate_open_loop
from quadtraj.vehicle.flatness import FlatOutputs, flat_to_state
from quadtraj.vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE
from quadtraj.vehicle.rotations import euler_zxy_from_rotation


def _yawing_reference() -> PolynomialReference:
    """A smooth 4-axis polynomial with yaw, over [0, 2] s."""
    rng = np.random.default_rng(7)
    coef = rng.normal(0.0, 1.0, (2, 8, 4)) / np.arange(1, 9)[None, :, None] ** 2
    coef[:, 0, 3] = [0.3, -0.2]
    return PolynomialReference(PiecewisePolynomial([0.0, 1.0, 2.0], coef))


REFERENCES = {"helix": HelixReference(), "yawing": _yawing_reference()}


def _vee(S):
    return np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], axis=-1)


@pytest.mark.parametrize("name", list(REFERENCES))
def test_body_rates_and_angular_acceleration_match_finite_differences(name):
    ref = REFERENCES[name]
    lo, hi = ref.start_time, ref.end_time
    t = np.linspace(lo + 0.05, hi - 0.05, 23)
    t = t[np.abs(t - 1.0) > 1e-3]  # stay off the polynomial's break
    h = 1e-5
    mid = flat_to_state(ref.sample(t), CRAZYFLIE_2)
    plus = flat_to_state(ref.sample(t + h), CRAZYFLIE_2)
    minus = flat_to_state(ref.sample(t - h), CRAZYFLIE_2)
    Rdot = (plus.rotation - minus.rotation) / (2 * h)
    w_fd = _vee(np.swapaxes(mid.rotation, 1, 2) @ Rdot)
    assert np.allclose(mid.body_rates, w_fd, atol=1e-6 * (1 + np.abs(w_fd).max()))
    a_fd = (plus.body_rates - minus.body_rates) / (2 * h)
    assert np.allclose(mid.angular_acceleration, a_fd, atol=1e-5 * (1 + np.abs(a_fd).max()))


@pytest.mark.parametrize("name", list(REFERENCES))
def test_attitude_thrust_and_yaw_are_consistent(name):
    ref = REFERENCES[name]
    flat = ref.sample(np.linspace(ref.start_time, ref.end_time, 31))
    fs = flat_to_state(flat, PAPER_VEHICLE)
    R = fs.rotation
    assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-12)
    force = PAPER_VEHICLE.mass * (flat.acceleration + np.array([0.0, 0.0, 9.81]))
    assert np.allclose(fs.thrust[:, None] * R[:, :, 2], force, atol=1e-12)
    wrapped = np.angle(np.exp(1j * flat.yaw))
    assert np.allclose(euler_zxy_from_rotation(R)[:, 2], wrapped, atol=1e-12)
    J = PAPER_VEHICLE.inertia
    w, a = fs.body_rates, fs.angular_acceleration
    assert np.allclose(fs.moments, a @ J.T + np.cross(w, w @ J.T), atol=1e-15)
    assert np.allclose(fs.state[:, 6:10], fs.quat_xyzw)


def test_flat_inputs_applied_open_loop_reproduce_the_trajectory():
    ref = REFERENCES["yawing"]
    period, n = 2e-4, 2500  # 0.5 s
    t_mid = ref.start_time + period * (np.arange(n) + 0.5)
    fs_mid = flat_to_state(ref.sample(t_mid), PAPER_VEHICLE)
    inputs = np.column_stack([fs_mid.thrust, fs_mid.moments])
    t = ref.start_time + period * np.arange(n + 1)
    truth = flat_to_state(ref.sample(t), PAPER_VEHICLE).state
    flown = integrate_open_loop(truth[0], inputs, period, PAPER_VEHICLE)
    assert np.max(np.abs(flown[:, :3] - ref.sample(t).position)) < 1e-5
    assert np.max(np.abs(flown[:, 10:13] - truth[:, 10:13])) < 1e-4


def test_rotor_forces_and_feasibility():
    flat = HelixReference().sample(np.linspace(0, 12, 25))
    fs = flat_to_state(flat, PAPER_VEHICLE)
    wrench = np.column_stack([fs.thrust, fs.moments[:, :2]])
    assert np.allclose(fs.rotor_forces @ PAPER_VEHICLE.allocation.T, wrench)
    assert fs.feasible.all()
    heavy = flat_to_state(flat, PAPER_VEHICLE.replace(rotor_force_max=0.45))
    assert not heavy.feasible.all()


def test_free_fall_has_no_attitude():
    n = 3
    z = np.zeros((n, 3))
    acc = np.tile([0.0, 0.0, -9.81], (n, 1))
    flat = FlatOutputs(np.arange(n) * 0.1, z, z, acc, z, z, np.zeros(n), np.zeros(n), np.zeros(n))
    with pytest.raises(InvalidInputError, match="thrust vanishes"):
        flat_to_state(flat, PAPER_VEHICLE)


@pytest.mark.parametrize(("acc_xy", "yaw"), [((5.0, 0.0), 0.0), ((0.0, -3.0), -np.pi / 2)])
def test_thrust_along_the_heading_has_no_attitude(acc_xy, yaw):
    # the body y axis is z_B x x_C normalised: undefined (was NaN) when they are parallel
    z = np.zeros((2, 3))
    acc = np.array([[0.0, 0.0, 0.0], [*acc_xy, -PAPER_VEHICLE.gravity]])
    flat = FlatOutputs(
        np.array([0.0, 0.1]), z, z, acc, z, z, np.full(2, yaw), np.zeros(2), np.zeros(2)
    )
    with pytest.raises(InvalidInputError, match=r"along the heading at time\[1\]=0\.1"):
        flat_to_state(flat, PAPER_VEHICLE)


def test_flat_outputs_validate_shapes():
    with pytest.raises(InvalidInputError, match="velocity"):
        FlatOutputs(
            np.zeros(2),
            np.zeros((2, 3)),
            np.zeros((3, 3)),
            np.zeros((2, 3)),
            np.zeros((2, 3)),
            np.zeros((2, 3)),
            np.zeros(2),
            np.zeros(2),
            np.zeros(2),
        )
