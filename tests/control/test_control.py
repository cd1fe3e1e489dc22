"""The paper's PD controller (equations 5-8) and the geometric SE(3) controller."""

import numpy as np
import pytest

from quadtraj.control.base import Controller, evaluate_controller
from quadtraj.control.geometric import GeometricController
from quadtraj.control.pd import PDController, PDGains
from quadtraj.errors import InvalidInputError
from quadtraj.references import HelixReference
from quadtraj.sim import simulate
from quadtraj.vehicle.dynamics import hover_state, make_state
from quadtraj.vehicle.flatness import flat_to_state
from quadtraj.vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE
from quadtraj.vehicle.rotations import rotation_from_euler_zxy, rotation_to_quat

P = PAPER_VEHICLE


def _ref(pos=(0, 0, 0), vel=(0, 0, 0), acc=(0, 0, 0), yaw=0.0, yaw_rate=0.0):
    return np.concatenate([pos, vel, acc, np.zeros(6), [yaw, yaw_rate, 0.0]])


def test_gains_default_to_equation_13():
    g = PDGains()
    assert g.kp_position == (4.5, 4.5, 4.5) and g.kd_position == (0.5, 0.5, 0.5)
    assert g.kp_attitude == (75.0, 100.0, 20.0) and g.kd_attitude == (0.5, 0.5, 0.5)
    assert PDController().tilt_compensation is False


@pytest.mark.parametrize("controller", [PDController(), GeometricController()], ids=str)
def test_hover_on_reference_commands_weight_and_no_moment(controller):
    assert isinstance(controller, Controller)
    u = evaluate_controller(controller, hover_state((1, 2, 3)), _ref((1, 2, 3)), P)
    assert np.allclose(u, [P.weight, 0, 0, 0], atol=1e-15)


def test_pd_implements_equations_6_to_8():
    rng = np.random.default_rng(0)
    phi, theta, psi = 0.05, -0.08, 0.4
    quat = rotation_to_quat(rotation_from_euler_zxy(phi, theta, psi))
    rates = np.array([0.3, -0.2, 0.1])
    x = make_state(rng.normal(size=3), rng.normal(size=3), quat, rates)
    pos_t, vel_t, acc_t = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    psi_t, r_t = 0.55, 0.25
    ctl = PDController()
    u = evaluate_controller(ctl, x, _ref(pos_t, vel_t, acc_t, psi_t, r_t), P)
    a = acc_t + 0.5 * (vel_t - x[3:6]) + 4.5 * (pos_t - x[0:3])  # equation (6)
    phi_d = (a[0] * np.sin(psi_t) - a[1] * np.cos(psi_t)) / 9.81  # equation (7)
    theta_d = (a[0] * np.cos(psi_t) + a[1] * np.sin(psi_t)) / 9.81
    u2 = [
        75 * (phi_d - phi) + 0.5 * (0 - rates[0]),
        100 * (theta_d - theta) + 0.5 * (0 - rates[1]),
        20 * (psi_t - psi) + 0.5 * (r_t - rates[2]),
    ]  # equation (8), p_d = q_d = 0
    assert u[0] == pytest.approx(P.mass * (9.81 + a[2]), rel=1e-14)
    assert np.allclose(u[1:], P.inertia @ u2, rtol=1e-12, atol=1e-18)
    tilt = PDController(tilt_compensation=True)
    ut = evaluate_controller(tilt, x, _ref(pos_t, vel_t, acc_t, psi_t, r_t), P)
    assert ut[0] == pytest.approx(u[0] / (np.cos(phi) * np.cos(theta)), rel=1e-12)
    assert np.allclose(ut[1:], u[1:])


def test_pd_wraps_the_yaw_error():
    x = hover_state(yaw=np.pi - 0.1)
    u = evaluate_controller(PDController(), x, _ref(yaw=-np.pi + 0.1), P)
    assert np.allclose(u[1:], P.inertia @ [0, 0, 20 * 0.2], atol=1e-15)


@pytest.mark.parametrize("params", [PAPER_VEHICLE, CRAZYFLIE_2], ids=lambda p: p.name)
def test_geometric_on_the_reference_commands_the_flat_inputs(params):
    ref = HelixReference(radius=2.0, height=1.0, duration=6.0)
    flat = ref.sample(np.linspace(0.0, 6.0, 13))
    fs = flat_to_state(flat, params)
    u = evaluate_controller(GeometricController(), fs.state, flat.stacked(), params)
    assert np.allclose(u[:, 0], fs.thrust, rtol=1e-12)
    assert np.allclose(u[:, 1:], fs.moments, atol=1e-12 * np.abs(fs.moments).max())
    nff = evaluate_controller(
        GeometricController(feedforward=False), fs.state, flat.stacked(), params
    )
    assert not np.allclose(nff[:, 1:], fs.moments, atol=1e-3 * np.abs(fs.moments).max())


SLOW = HelixReference(radius=1.0, height=0.5, duration=20.0)


@pytest.mark.parametrize(
    ("controller", "bound_m"),
    [
        (PDController(), 5e-3),
        (PDController(tilt_compensation=True), 5e-3),
        (GeometricController(), 2e-6),
    ],
    ids=lambda c: getattr(c, "name", str(c)),
)
def test_controllers_track_a_slow_helix_within_bounds(controller, bound_m):
    res = simulate(controller, SLOW, P, control_rate=200.0)
    assert res.status == "completed"
    assert np.all(res.max_error_m < bound_m), res.max_error_m
    assert res.saturation_count == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp_position": [1.0, 2.0]}, "kp_position"),
        ({"kd_attitude": np.ones((3, 1))}, "kd_attitude"),
        ({"kp_attitude": [1.0, -1.0, 1.0]}, "non-negative"),
        ({"kd_position": [np.nan] * 3}, "finite"),
        ({"kp_attitude": (1.0, -1.0, 1.0)}, "non-negative"),  # tuples of floats too
        ({"kd_position": (np.inf, 1.0, 1.0)}, "finite"),
        ({"kd_position": (1.0, True, 1.0)}, "kd_position"),
        ({"kp_position": -2.0}, "non-negative"),
    ],
)
def test_bad_pd_gains_raise(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        PDGains(**kwargs)


def test_gains_are_the_same_whatever_their_spelling():
    want = PDGains(kp_position=np.array([1.0, 2.0, 3.0]), kd_position=np.float64(0.5))
    got = PDGains(kp_position=(1.0, 2.0, 3.0), kd_position=0.5)
    assert got == want and all(type(v) is float for v in got.kp_position + got.kd_position)
    assert GeometricController(k_rate=3.0).k_rate == GeometricController(k_rate=[3, 3, 3]).k_rate


def test_bad_geometric_gains_and_arguments_raise():
    with pytest.raises(InvalidInputError, match="k_attitude"):
        GeometricController(k_attitude=[1.0, 2.0])
    with pytest.raises(InvalidInputError, match="gains"):
        PDController(gains={"kp_position": 1.0})
    with pytest.raises(InvalidInputError, match="13"):
        evaluate_controller(PDController(), np.zeros(12), _ref(), P)
