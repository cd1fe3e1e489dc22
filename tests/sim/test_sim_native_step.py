"""Rotor gains, per-flight gains, the native step under Python controllers, and the
controller records, against the NumPy reference model of tests/sim/reference_flight.py."""

import warnings
from dataclasses import dataclass

import numpy as np
import pytest
from reference_flight import control_period

from quadtraj import _core
from quadtraj.control.base import ControlReference, ControlState, evaluate_controller
from quadtraj.control.geometric import GeometricController
from quadtraj.control.pd import PDController, PDGains
from quadtraj.errors import InvalidInputError
from quadtraj.references import HelixReference
from quadtraj.sim import _native, monte_carlo, perturbed_initial_states, simulate, simulate_batch
from quadtraj.vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE

P = PAPER_VEHICLE
HELIX = HelixReference()
KW = {"control_rate": 100.0, "duration": 2.0}


def _random_state(rng):
    q = rng.normal(size=4)
    return np.concatenate(
        [rng.normal(0, 2, 3), rng.normal(0, 2, 3), q / np.linalg.norm(q), rng.normal(0, 3, 3)]
    )


@pytest.mark.parametrize("params", [P, CRAZYFLIE_2], ids=lambda p: p.name)
def test_native_step_with_rotor_gains_matches_numpy_reference(params):
    rng = np.random.default_rng(11)
    checked_sat = 0
    for _ in range(100):
        gains = rng.uniform(0.7, 1.2, 4)
        v = params.replace(rotor_gains=gains)
        model = _core.FlightModel(_native.vehicle_array(v)[None, :], 1e-3, 2)
        x = _random_state(rng)
        cmd = [rng.uniform(0.2, 1.6) * v.weight, *rng.normal(0, 2e-3 * v.weight, 3)]
        got, forces, wrench, sat, code = model.step(x.tolist(), cmd)
        ref, f_ref, w_ref, sat_ref = control_period(x, cmd, 1e-3, 2, v, gains)
        assert code == 0
        assert np.allclose(forces, f_ref, rtol=1e-12, atol=1e-14)
        assert np.allclose(wrench, w_ref, rtol=1e-12, atol=1e-14)
        assert np.max(np.abs(np.array(got) - ref)) < 1e-12
        raw = np.linalg.pinv(v.allocation) @ np.asarray(cmd)[: v.allocation.shape[0]]
        margin = np.min(np.abs(np.concatenate([raw - v.rotor_force_min, raw - v.rotor_force_max])))
        if margin > 1e-9:  # away from a bound, the clamp decisions agree
            assert sat == sat_ref
            checked_sat += 1
    assert checked_sat > 50


def test_rotor_gains_of_exactly_one_are_the_nominal_vehicle():
    ones = P.replace(rotor_gains=[1.0, 1.0, 1.0, 1.0])
    for ctl in (PDController(), GeometricController()):
        a, b = simulate(ctl, HELIX, P, **KW), simulate(ctl, HELIX, ones, **KW)
        for name in ("state", "command", "wrench", "rotor_forces", "saturated"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(P.rotor_gains, np.ones(4))


def test_flight_with_rotor_gains_matches_the_numpy_reference_loop():
    gains = np.array([0.9, 1.05, 1.0, 0.97])
    v = P.replace(rotor_gains=gains)
    res = simulate(PDController(), HELIX, v, **KW)
    nominal = simulate(PDController(), HELIX, P, **KW)
    x = res.state[0]
    rows = res.desired.stacked()
    for k in range(res.command.shape[0]):
        cmd = evaluate_controller(PDController(), x, rows[k], v)
        x, forces, _, _ = control_period(x, cmd, 0.01, 1, v, gains)
        assert np.allclose(forces, res.rotor_forces[k], rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(x - res.state[-1])) < 1e-9
    # the weaker rotors move the flight measurably
    assert np.max(np.abs(res.state[-1, :3] - nominal.state[-1, :3])) > 1e-3


def test_bad_rotor_gains_raise():
    for bad in ([1.0, 1.0, 1.0], [1.0, -0.1, 1.0, 1.0], [1.0, np.nan, 1.0, 1.0]):
        with pytest.raises(InvalidInputError, match="rotor_gains"):
            P.replace(rotor_gains=bad)


@pytest.mark.parametrize(
    "make",
    [
        lambda k: PDController(PDGains(kp_position=4.5 * k, kd_position=0.5 + k)),
        lambda k: GeometricController(kp_position=16 * k, k_rate=40 * k),
    ],
    ids=["pd", "geometric"],
)
def test_batch_with_per_flight_gains_equals_single_flights(make):
    ctls = [make(k) for k in (0.6, 1.0, 1.7)]
    X = perturbed_initial_states(HELIX, P, 3, position_std=0.05, seed=4)
    batch = simulate_batch(ctls, HELIX, P, X, **KW)
    lean = simulate_batch(ctls, HELIX, P, X, histories=False, **KW)
    for i, ctl in enumerate(ctls):
        one = simulate(ctl, HELIX, P, initial_state=X[i], **KW)
        assert np.array_equal(batch.state[i], one.state)
        assert np.array_equal(lean.final_state[i], one.state[-1])
        assert np.array_equal(lean.max_error_m[i], one.max_error_m)
    assert not np.array_equal(batch.final_state[0], batch.final_state[2])


def test_monte_carlo_rotor_gain_spread_equals_single_flights():
    perturb = {"position_std": 0.02, "rotor_gain_std": 0.05}
    res = monte_carlo(HELIX, PDController(), P, 12, perturb=perturb, seed=6, **KW)
    assert res.rotor_gains.shape == (12, 4) and np.std(np.log(res.rotor_gains)) > 0.02
    for i in (0, 7):
        v = P.replace(rotor_gains=res.rotor_gains[i])
        one = simulate(PDController(), HELIX, v, initial_state=res.initial_states[i], **KW)
        assert np.array_equal(res.final_state[i], one.state[-1])
    again = monte_carlo(HELIX, PDController(), P, 12, perturb=perturb, seed=6, **KW)
    assert np.array_equal(again.rotor_gains, res.rotor_gains)
    plain = monte_carlo(HELIX, PDController(), P, 12, perturb={"position_std": 0.02}, seed=6, **KW)
    assert np.array_equal(plain.rotor_gains, np.ones((12, 4)))


# ---- Python controllers on the native dynamics, and the records they see -------------


@dataclass(frozen=True)
class _Named:
    """A user controller reading the named fields (the paper's PD, written out again)."""

    name: str = "named"

    def command(self, state, reference, vehicle, xp):
        assert isinstance(state, ControlState) and isinstance(reference, ControlReference)
        return PDController().command(state, reference, vehicle, xp)


@dataclass(frozen=True)
class _OldStyle:
    """A controller of earlier versions: indexes the state and reference by position."""

    name: str = "old"

    def command(self, state, reference, vehicle, xp):
        s, r = state, reference
        thrust = vehicle.mass * (vehicle.gravity + r[8] + 2.0 * (r[5] - s[5]) + 4.0 * (r[2] - s[2]))
        return thrust, -0.01 * s[10], -0.01 * s[11], -0.01 * s[12]


def test_python_controller_flies_the_native_dynamics_like_the_native_loop():
    native = simulate(PDController(), HELIX, CRAZYFLIE_2, **KW)
    python = simulate(_Named(), HELIX, CRAZYFLIE_2, **KW)
    for name in ("state", "command", "wrench", "rotor_forces", "saturated"):
        assert np.array_equal(getattr(native, name), getattr(python, name)), name
    X = perturbed_initial_states(HELIX, P, 3, position_std=0.05, seed=2)
    a = simulate_batch(PDController(), HELIX, P, X, **KW)
    b = simulate_batch(_Named(), HELIX, P, X, **KW)
    assert np.allclose(a.state, b.state, rtol=0, atol=1e-10)


def test_old_style_controllers_still_fly_with_a_deprecation_warning():
    with pytest.warns(DeprecationWarning, match="named fields"):
        old = simulate(_OldStyle(), HELIX, P, **KW)
    assert old.status == "completed" and old.command.shape == (200, 4)
    s, r = old.state[3], old.desired.stacked()[3]
    m = P.mass * (P.gravity + r[8] + 2.0 * (r[5] - s[5]) + 4.0 * (r[2] - s[2]))
    assert old.command[3, 0] == m


def test_records_round_trip_and_name_their_fields():
    x = np.arange(13.0)
    s = ControlState.from_flat(x)
    assert s.position == (0.0, 1.0, 2.0) and s.quaternion_xyzw == (6.0, 7.0, 8.0, 9.0)
    assert s.angular_velocity == (10.0, 11.0, 12.0) and s.flat() == tuple(x)
    r = ControlReference.from_flat(np.arange(18.0))
    assert r.snap == (12.0, 13.0, 14.0) and (r.yaw, r.yaw_rate, r.yaw_acceleration) == (15, 16, 17)
    assert r.flat() == tuple(np.arange(18.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DeprecationWarning):
            s[6]


def test_malformed_commands_name_the_controller():
    @dataclass(frozen=True)
    class _Three:
        name: str = "three"

        def command(self, state, reference, vehicle, xp):
            return 1.0, 0.0, 0.0

    with pytest.raises(InvalidInputError, match="controller 'three' must return 4"):
        simulate(_Three(), HELIX, P, **KW)
    with pytest.raises(InvalidInputError, match="controller 'three' must return 4"):
        simulate_batch(_Three(), HELIX, P, perturbed_initial_states(HELIX, P, 2, seed=1), **KW)


def test_lockstep_pairs_equal_single_flights_when_one_of_a_pair_ends_early():
    # flights fly two at a time in the core; here 0 and 1, 2 and 3 share a pass, 4 flies
    # alone, 1 and 2 (rate gains too low, position gains too high) diverge at different
    # times while their partners go on
    X = perturbed_initial_states(HELIX, CRAZYFLIE_2, 5, position_std=0.05, seed=9)
    vehicles = [
        CRAZYFLIE_2.replace(rotor_gains=[1.0, g, 1.0, 1.0]) for g in (1.0, 0.9, 1.0, 0.95, 1.0)
    ]
    ctls = [
        GeometricController(kp_position=kp, k_rate=kr)
        for kp, kr in ((16.0, 40.0), (16.0, 0.5), (200.0, 40.0), (12.0, 30.0), (9.0, 40.0))
    ]
    kw = {
        "control_rate": 200.0,
        "duration": 2.0,
        "max_position_error": 0.6,
        "integration_step": 0.0025,
    }
    batch = simulate_batch(ctls, HELIX, vehicles, X, threads=2, **kw)
    assert list(batch.status) == ["completed", "diverged", "diverged", "completed", "completed"]
    assert batch.end_time[1] != batch.end_time[2]
    for i in range(5):
        one = simulate(ctls[i], HELIX, vehicles[i], initial_state=X[i], **kw)
        n = one.state.shape[0]
        assert np.array_equal(batch.state[i, :n], one.state), i
        assert np.all(batch.state[i, n:] == one.state[-1])
        assert np.array_equal(batch.max_error_m[i], one.max_error_m)
        assert batch.saturation_count[i] == one.saturation_count
