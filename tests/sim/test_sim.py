"""The closed-loop simulator: equilibrium, accuracy, exit statuses, batch mode, errors."""

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quadtraj.control.base import evaluate_controller
from quadtraj.control.geometric import GeometricController
from quadtraj.control.pd import PDController, PDGains
from quadtraj.errors import InvalidInputError
from quadtraj.polynomial import PiecewisePolynomial
from quadtraj.references import HelixReference
from quadtraj.sim import TrackingMetrics, perturbed_initial_states, simulate, simulate_batch
from quadtraj.sim._setup import clear_reused_settings, flight_settings
from quadtraj.vehicle.dynamics import actuate, hover_state, state_derivative
from quadtraj.vehicle.params import PAPER_VEHICLE

P = PAPER_VEHICLE
HELIX = HelixReference()


def _constant(point, duration=2.0):
    coef = np.zeros((1, 1, 3))
    coef[0, 0] = point
    return PiecewisePolynomial([0.0, duration], coef)


@dataclass(frozen=True)
class _Constant:
    """A test controller that always commands the same wrench."""

    wrench: tuple
    name: str = "constant"

    def command(self, state, reference, vehicle, xp):
        return self.wrench


@pytest.mark.parametrize("controller", [PDController(), GeometricController()], ids=str)
def test_hover_is_held_exactly(controller):
    res = simulate(controller, _constant((1.0, 2.0, 3.0)), P)
    assert res.status == "completed"
    assert np.max(np.abs(res.state - hover_state((1.0, 2.0, 3.0)))) < 1e-12
    assert np.allclose(res.command, [P.weight, 0, 0, 0], atol=1e-15)


def test_result_histories_and_metrics_are_consistent():
    res = simulate(PDController(), HELIX, P, control_rate=100.0)
    n = res.command.shape[0]
    assert n == 1200 and res.state.shape == (1201, 13) and res.time[-1] == pytest.approx(12.0)
    err = res.desired.position - res.state[:, :3]
    assert np.allclose(res.rms_error_m, np.sqrt(np.mean(err**2, axis=0)))
    assert np.allclose(res.max_error_m, np.abs(err).max(axis=0))
    i = np.argmax(np.abs(err), axis=0)
    assert np.allclose(res.metrics.max_error_time_s, res.time[i])
    again = actuate(res.command[:, 0], res.command[:, 1:], P)
    assert np.allclose(again.wrench, res.wrench) and np.allclose(
        again.rotor_forces, res.rotor_forces
    )
    assert np.allclose(np.linalg.norm(res.quat_xyzw, axis=1), 1.0, atol=1e-14)


def test_closed_loop_agrees_with_solve_ivp():
    """An independent loop: scipy integrates each zero-order-hold period at rtol 1e-12."""
    ctl, rate, n = GeometricController(), 100.0, 100
    res = simulate(ctl, HELIX, P, control_rate=rate, duration=n / rate)
    x = res.state[0].copy()
    rows = res.desired.stacked()
    for k in range(n):
        u = evaluate_controller(ctl, x, rows[k], P)
        w = actuate(u[0], u[1:], P).wrench
        sol = solve_ivp(
            lambda t, y, w=w: state_derivative(t, y, w, P),
            (0, 1 / rate),
            x,
            method="DOP853",
            rtol=1e-12,
            atol=1e-13,
        )
        x = sol.y[:, -1]
        x[6:10] /= np.linalg.norm(x[6:10])
    assert np.max(np.abs(x - res.state[-1])) < 1e-9


def test_closed_loop_integration_converges_at_fourth_order():
    ctl, ref = PDController(), HelixReference(duration=4.0)

    def run(m):
        return simulate(ctl, ref, P, control_rate=25.0, integration_step=0.04 / m).state[-1]

    best = run(64)
    errs = np.array([np.max(np.abs(run(m) - best)) for m in (1, 2, 4)])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all((orders > 3.5) & (orders < 4.5)), orders


def test_outside_hold_holds_the_final_position():
    res = simulate(GeometricController(), HELIX, P, duration=14.0, outside="hold")
    late = res.time > 12.0
    assert np.allclose(res.desired.position[late], [5.0, 0.0, 2.5], atol=1e-12)
    assert np.all(res.desired.velocity[late] == 0.0)
    assert np.max(np.abs(res.position[-1] - [5.0, 0.0, 2.5])) < 1e-3


def test_diverging_controller_ends_with_a_status_not_nans():
    wild = PDController(PDGains(kp_attitude=(3e4, 3e4, 3e4), kd_attitude=(300.0, 300.0, 300.0)))
    res = simulate(wild, HELIX, P, control_rate=50.0)
    assert res.status == "diverged" and "t=" in res.message
    assert np.all(np.isfinite(res.state)) and res.time[-1] < 12.0


def test_falling_vehicle_crashes_at_the_ground():
    res = simulate(
        _Constant((0.0, 0.0, 0.0, 0.0)),
        _constant((0.0, 0.0, 1.0)),
        P,
        initial_state=hover_state((0, 0, 1.0)),
        ground_height=0.0,
    )
    assert res.status == "crashed"
    assert res.time[-1] == pytest.approx(np.sqrt(2 / 9.81), abs=0.002)
    assert res.position[-1, 2] >= 0.0


def test_saturation_is_counted():
    res = simulate(
        _Constant((10.0, 0.0, 0.0, 0.0)), _constant((0.0, 0.0, 0.0), 0.5), P, max_position_error=1e3
    )
    assert res.saturation_count == res.command.shape[0] == 250
    assert np.allclose(res.wrench[:, 0], 4 * P.rotor_force_max)
    assert np.allclose(res.rotor_forces, P.rotor_force_max)


def test_batch_matches_single_flights_with_different_vehicles():
    X = perturbed_initial_states(
        HELIX, P, 3, position_std=0.05, velocity_std=0.05, attitude_std=0.02, seed=11
    )
    params = [P, P.replace(mass=0.2), P.replace(inertia=P.inertia * 1.2)]
    ctl = PDController()
    batch = simulate_batch(ctl, HELIX, params, X, control_rate=100.0, duration=3.0)
    for i in range(3):
        one = simulate(ctl, HELIX, params[i], control_rate=100.0, duration=3.0, initial_state=X[i])
        assert np.max(np.abs(batch.state[i] - one.state)) < 1e-12
        assert np.allclose(batch.rms_error_m[i], one.rms_error_m)
    assert list(batch.status) == ["completed"] * 3


def test_batch_freezes_failed_vehicles_and_reports_them():
    X = perturbed_initial_states(HELIX, P, 4, seed=1)
    X[2, 0] += 0.5
    res = simulate_batch(
        PDController(), HELIX, P, X, control_rate=100.0, duration=2.0, max_position_error=0.45
    )
    assert list(res.status) == ["completed", "completed", "diverged", "completed"]
    assert res.end_time[2] == 0.0 and np.all(np.isfinite(res.state))
    assert np.all(res.state[2] == res.state[2, 0])


def test_perturbed_states_are_seeded():
    a = perturbed_initial_states(HELIX, P, 5, position_std=0.1, attitude_std=0.1, seed=3)
    b = perturbed_initial_states(
        HELIX, P, 5, position_std=0.1, attitude_std=0.1, seed=np.random.default_rng(3)
    )
    c = perturbed_initial_states(HELIX, P, 5, position_std=0.1, attitude_std=0.1, seed=4)
    assert np.array_equal(a, b) and not np.allclose(a, c)
    assert np.allclose(np.linalg.norm(a[:, 6:10], axis=1), 1.0)
    assert np.allclose(np.std(a[:, :3] - [5, 0, 0]), 0.1, rtol=0.8)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration": 13.0}, "outside='hold'"),
        ({"integration_step": 0.003}, "larger than the control period"),
        ({"integration_step": 0.0015}, "divide evenly"),
        ({"duration": 1.0001}, "divide evenly"),
        ({"control_rate": 0.0}, "control_rate"),
        ({"outside": "clip"}, "outside"),
        ({"initial_state": np.zeros(12)}, "initial_state"),
        ({"initial_state": np.zeros(13)}, "zero quaternion"),
        ({"max_body_rate": -1.0}, "max_body_rate"),
    ],
)
def test_bad_simulation_arguments_raise(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        simulate(PDController(), HELIX, P, **kwargs)


def test_bad_controller_params_and_batch_arguments_raise():
    with pytest.raises(InvalidInputError, match="controller"):
        simulate(object(), HELIX, P)
    with pytest.raises(InvalidInputError, match="params"):
        simulate(PDController(), HELIX, {"mass": 1.0})
    with pytest.raises(InvalidInputError, match="reference"):
        simulate(PDController(), [1, 2, 3], P)
    X = perturbed_initial_states(HELIX, P, 2, seed=0)
    with pytest.raises(InvalidInputError, match="sequence of 2"):
        simulate_batch(PDController(), HELIX, [P], X)
    with pytest.raises(InvalidInputError, match="one class"):
        simulate_batch([PDController(), GeometricController()], HELIX, P, X)
    with pytest.raises(InvalidInputError, match="2 built-in controllers"):
        simulate_batch([PDController()], HELIX, P, X)
    with pytest.raises(InvalidInputError, match="initial_states"):
        simulate_batch(PDController(), HELIX, P, X[:, :12])
    with pytest.raises(InvalidInputError, match="sequence of 2"):
        simulate_batch(PDController(), HELIX, 5, X)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n": True}, "`n` must be a positive integer"),
        ({"n": 0}, "`n` must be a positive integer"),
        ({"params": None}, "`params` must be a VehicleParams"),
        ({"position_std": -0.1}, r"`position_std` must be >= 0; got -0\.1"),
        ({"attitude_std": "big"}, "`attitude_std` must be an array of numbers"),
        ({"velocity_std": float("nan")}, "`velocity_std` must be finite"),
    ],
)
def test_bad_perturbation_arguments_raise(kwargs, match):
    args = {"params": P, "n": 3, **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        perturbed_initial_states(HELIX, args.pop("params"), args.pop("n"), **args)


# ---- settings kept for flights flown again ---------------------------------------------


def test_settings_are_reused_by_value_and_sampled_again_for_another_reference():
    clear_reused_settings()
    a = flight_settings(HelixReference(), control_rate=500.0)
    assert flight_settings(HelixReference(), control_rate=500.0) is a  # same values
    assert flight_settings(HELIX, control_rate=250.0) is not a
    changed = HelixReference()
    changed.radius = 4.0  # a mutated reference is a different key
    b = flight_settings(changed, control_rate=500.0)
    assert b is not a and np.allclose(b.desired.position[0], [4.0, 0.0, 0.0])
    fresh = HelixReference().sample(a.time)
    for name in ("position", "velocity", "acceleration", "jerk", "snap", "yaw"):
        assert np.array_equal(getattr(a.desired, name), getattr(fresh, name)), name
        assert not getattr(a.desired, name).flags.writeable
    assert np.array_equal(a.ref_rows, fresh.stacked()) and not a.ref_rows.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        simulate(PDController(), HELIX, P).desired.position[0, 0] = 1.0


def test_a_reused_flight_equals_a_first_flight():
    runs = []
    for _ in range(2):
        clear_reused_settings()
        first = simulate(PDController(), HELIX, P)
        runs.append((first, simulate(PDController(), HELIX, P)))
    for first, again in runs:
        for name in ("time", "state", "command", "wrench", "rotor_forces", "saturated"):
            assert np.array_equal(getattr(first, name), getattr(again, name)), name
    assert np.array_equal(runs[0][0].state, runs[1][1].state)


def test_a_user_defined_reference_is_sampled_on_every_flight():
    calls = []

    @dataclass
    class Counted:
        start_time: float = 0.0
        end_time: float = 1.0

        def sample(self, t):
            calls.append(len(t))
            return HELIX.sample(t)

    ref = Counted()
    simulate(PDController(), ref, P, control_rate=100.0)
    simulate(PDController(), ref, P, control_rate=100.0)
    assert calls == [101, 101]


@pytest.mark.parametrize("controller", [PDController(), GeometricController()], ids=str)
def test_native_metrics_equal_the_metrics_of_the_errors(controller):
    res = simulate(controller, HELIX, P, duration=6.0)
    want = TrackingMetrics.from_errors(res.time, res.position_error)
    for name in ("rms_error_m", "max_error_m", "max_error_time_s"):
        assert np.array_equal(getattr(res.metrics, name), getattr(want, name)), name
    # an early end: the metrics cover the valid part of the flight only
    x0 = res.state[0].copy()
    x0[5] = -1.0  # falling at 1 m/s
    short = simulate(controller, HELIX, P, initial_state=x0, ground_height=-0.01)
    assert short.status == "crashed" and 0 < short.command.shape[0] < 100
    want = TrackingMetrics.from_errors(short.time, short.position_error)
    assert np.array_equal(short.metrics.rms_error_m, want.rms_error_m)
    assert np.array_equal(short.metrics.max_error_time_s, want.max_error_time_s)


def test_initial_perturbations_take_a_negative_zero_and_refuse_huge_spreads():
    X = perturbed_initial_states(HELIX, P, 2, position_std=-0.0, seed=0)
    assert np.array_equal(X, perturbed_initial_states(HELIX, P, 2, seed=0))  # -0.0 is 0.0
    with pytest.raises(
        InvalidInputError, match=r"`attitude_std` must be at most 1e\+06; got 1e\+300"
    ):
        perturbed_initial_states(HELIX, P, 2, attitude_std=1e300, seed=0)
