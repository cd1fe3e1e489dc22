"""Vehicle parameters, rigid-body dynamics, actuators, rotations and the integrator."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from quadtraj.errors import InvalidInputError
from quadtraj.vehicle.dynamics import (
    actuate,
    hover_state,
    integrate_open_loop,
    make_state,
    state_derivative,
)
from quadtraj.vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE
from quadtraj.vehicle.rotations import (
    euler_zxy_from_rotation,
    quat_to_rotation,
    rotation_from_euler_zxy,
    rotation_to_quat,
)

VEHICLES = [PAPER_VEHICLE, CRAZYFLIE_2]


@pytest.mark.parametrize("params", VEHICLES, ids=lambda p: p.name)
def test_hover_is_an_equilibrium(params):
    x = hover_state((1.0, -2.0, 3.0), yaw=0.7)
    xdot = state_derivative(0.0, x, [params.weight, 0.0, 0.0, 0.0], params)
    assert np.max(np.abs(xdot)) < 1e-15
    traj = integrate_open_loop(x, np.tile([params.weight, 0, 0, 0], (200, 1)), 0.01, params)
    assert np.max(np.abs(traj - x)) < 1e-12


def test_paper_vehicle_matches_the_issue():
    p = PAPER_VEHICLE
    assert p.mass == 0.18 and p.gravity == 9.81
    assert np.array_equal(
        p.inertia, [[2.5e-4, 0, 2.55e-6], [0, 2.32e-4, 0], [2.55e-6, 0, 3.738e-4]]
    )
    assert p.rotor_force_max == pytest.approx(2 * 0.18 * 9.81 / 4)
    assert np.allclose(np.linalg.norm(p.rotor_positions, axis=1), 0.086)


def test_free_fall_matches_g_t_squared_over_two():
    x0 = make_state((0.5, 0.0, 10.0), velocity=(1.0, 0.0, 0.0))
    out = integrate_open_loop(x0, np.zeros((100, 4)), 0.01, PAPER_VEHICLE)
    t = np.arange(101) * 0.01
    assert np.allclose(out[:, 2], 10.0 - 9.81 * t**2 / 2, atol=1e-12)
    assert np.allclose(out[:, 5], -9.81 * t, atol=1e-12)
    assert np.allclose(out[:, 0], 0.5 + t, atol=1e-12)


def test_pure_yaw_moment_turns_the_vehicle_about_z():
    J = np.diag([2.5e-4, 2.32e-4, 3.738e-4])
    params = PAPER_VEHICLE.replace(inertia=J)
    Mz, T = 1e-4, 1.0
    u = np.tile([params.weight, 0.0, 0.0, Mz], (100, 1))
    out = integrate_open_loop(hover_state(), u, T / 100, params)
    t = np.arange(101) * T / 100
    yaw = euler_zxy_from_rotation(quat_to_rotation(out[:, 6:10]))
    expected = Mz / J[2, 2] * t**2 / 2
    assert np.allclose(yaw[:, 2], expected, atol=1e-12)
    assert np.allclose(yaw[:, :2], 0.0, atol=1e-14)
    assert np.allclose(out[:, 12], Mz / J[2, 2] * t, atol=1e-12)
    assert np.allclose(out[:, :3], 0.0, atol=1e-12)


def test_yaw_moment_with_cross_inertia_couples_into_roll():
    # the paper's inertia has I_xz != 0: a pure M_z also accelerates roll, as J^-1 M says
    xdot = state_derivative(0.0, hover_state(), [PAPER_VEHICLE.weight, 0, 0, 1e-4], PAPER_VEHICLE)
    assert np.allclose(xdot[10:13], np.linalg.solve(PAPER_VEHICLE.inertia, [0, 0, 1e-4]))
    assert xdot[10] != 0.0


def _tumbling_case():
    x0 = make_state(
        (0, 0, 0),
        (1.0, -0.5, 0.2),
        Rotation.from_rotvec([0.3, -0.2, 0.5]).as_quat(),
        (2.0, -1.0, 3.0),
    )
    u = np.array([2.0, 1e-4, -2e-4, 5e-5])
    return x0, u


def test_integrator_agrees_with_solve_ivp():
    x0, u = _tumbling_case()
    ours = integrate_open_loop(x0, np.tile(u, (200, 1)), 0.005, PAPER_VEHICLE)
    sol = solve_ivp(
        lambda t, x: state_derivative(t, x, u, PAPER_VEHICLE),
        (0, 1.0),
        x0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=np.arange(201) * 0.005,
    )
    assert np.max(np.abs(ours - sol.y.T)) < 1e-9


def test_integrator_converges_at_fourth_order():
    x0, u = _tumbling_case()
    params = PAPER_VEHICLE
    ref = integrate_open_loop(x0, u[None, :], 1.0, params, substeps=1024)[-1]
    errs = [
        np.max(np.abs(integrate_open_loop(x0, u[None, :], 1.0, params, substeps=n)[-1] - ref))
        for n in (16, 32, 64)
    ]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.7) & (orders < 4.4)), orders


def test_actuate_clamps_rotor_forces_and_reports_it():
    p = PAPER_VEHICLE
    ok = actuate(p.weight, [1e-3, -2e-3, 5e-4], p)
    assert not ok.saturated
    assert np.allclose(ok.wrench, [p.weight, 1e-3, -2e-3, 5e-4])
    big = actuate(10.0, [0.0, 0.0, 0.0], p)
    assert big.saturated and np.allclose(big.rotor_forces, p.rotor_force_max)
    assert big.wrench[0] == pytest.approx(4 * p.rotor_force_max)
    neg = actuate(0.0, [0.05, 0.0, 0.0], p)
    assert neg.saturated and neg.rotor_forces.min() == 0.0
    # the course mixer passes the yaw moment through
    assert actuate(p.weight, [0, 0, 5.0], p).wrench[3] == 5.0


def test_crazyflie_mixer_inverts_its_allocation():
    p = CRAZYFLIE_2
    assert np.allclose(p.allocation @ p.mixer, np.eye(4))
    a = actuate(p.weight, [1e-5, -1e-5, 2e-6], p)
    assert np.allclose(p.allocation @ a.rotor_forces, a.wrench)
    assert np.allclose(a.wrench, [p.weight, 1e-5, -1e-5, 2e-6])
    assert actuate(p.weight, [0, 0, 1.0], p).saturated


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"mass": 0.0}, "mass"),
        ({"mass": -1.0}, "mass"),
        ({"inertia": [[1e-4, 1e-6, 0], [0, 1e-4, 0], [0, 0, 2e-4]]}, "symmetric"),
        ({"inertia": np.diag([1e-4, -1e-4, 2e-4])}, "positive definite"),
        ({"inertia": np.eye(2)}, "inertia"),
        ({"rotor_force_max": 0.0}, "rotor_force_max"),
        ({"rotor_force_min": 1.0}, "rotor_force_min"),
        ({"rotor_force_min": "none"}, "`rotor_force_min` must be an array of numbers"),
        ({"rotor_positions": np.zeros((4, 2))}, "rotor_positions"),
        ({"rotor_yaw_signs": [1, 1, 2, 1]}, "rotor_yaw_signs"),
        ({"yaw_torque_coefficient": -0.01}, "yaw_torque_coefficient"),
    ],
)
def test_bad_params_raise(changes, match):
    with pytest.raises(InvalidInputError, match=match):
        PAPER_VEHICLE.replace(**changes)


def test_bad_shapes_raise():
    with pytest.raises(InvalidInputError, match="13"):
        state_derivative(0.0, np.zeros(12), np.zeros(4), PAPER_VEHICLE)
    with pytest.raises(InvalidInputError, match=r"\(\.\.\., 4\)"):
        state_derivative(0.0, hover_state(), np.zeros(3), PAPER_VEHICLE)
    with pytest.raises(InvalidInputError, match="substeps"):
        integrate_open_loop(hover_state(), np.zeros((1, 4)), 0.1, PAPER_VEHICLE, substeps=0)
    with pytest.raises(InvalidInputError, match="quat_xyzw"):
        make_state((0, 0, 0), quat_xyzw=(0, 0, 0, 0))


def test_rotations_agree_with_scipy():
    rng = np.random.default_rng(3)
    q = Rotation.random(50, random_state=rng).as_quat()
    R = quat_to_rotation(q)
    assert np.allclose(R, Rotation.from_quat(q).as_matrix(), atol=1e-14)
    back = rotation_to_quat(R)
    assert np.allclose(np.abs(np.sum(back * q, axis=1)), 1.0, atol=1e-12)


def test_rotation_conversions_reject_degenerate_input():
    q = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
    with pytest.raises(InvalidInputError, match=r"zero quaternion at index \(1,\)"):
        quat_to_rotation(q)
    with pytest.raises(InvalidInputError, match=r"`R` must have shape \(\.\.\., 3, 3\)"):
        rotation_to_quat(np.eye(4))


def test_zxy_euler_round_trip_and_convention():
    rng = np.random.default_rng(4)
    ang = rng.uniform([-1.2, -3.0, -3.0], [1.2, 3.0, 3.0], (40, 3))
    R = rotation_from_euler_zxy(*ang.T)
    assert np.allclose(euler_zxy_from_rotation(R), ang, atol=1e-12)
    expected = Rotation.from_euler("ZXY", ang[:, [2, 0, 1]]).as_matrix()  # intrinsic z, x, y
    assert np.allclose(R, expected, atol=1e-12)


@pytest.mark.parametrize("big", [1.8e308, 1e7, np.inf])
def test_inertia_entries_beyond_the_bound_are_refused_without_a_numpy_warning(big):
    import warnings

    J = np.diag([1e-5, 1e-5, 2e-5])
    J[0, 2] = J[2, 0] = big
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidInputError, match="`inertia`"):
            CRAZYFLIE_2.replace(inertia=J)
