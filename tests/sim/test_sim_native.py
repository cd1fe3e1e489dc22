"""The compiled flight loop against a NumPy model written out here and against the Python loop."""

from dataclasses import dataclass

import numpy as np
import pytest
from reference_flight import model as _model
from reference_flight import rk4 as _rk4

from quadtraj import _core
from quadtraj.control.geometric import GeometricController
from quadtraj.control.pd import PDController, PDGains
from quadtraj.errors import InvalidInputError
from quadtraj.polynomial import PiecewisePolynomial
from quadtraj.references import HelixReference, PolynomialReference
from quadtraj.sim import _native, monte_carlo, perturbed_initial_states, simulate, simulate_batch
from quadtraj.sim._setup import flight_settings
from quadtraj.vehicle.dynamics import hover_state
from quadtraj.vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE

P = PAPER_VEHICLE
HELIX = HelixReference()


def _random_states(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.column_stack(
        [rng.normal(0, 3, (n, 3)), rng.normal(0, 3, (n, 3)), q, rng.normal(0, 5, (n, 3))]
    )


def _random_inputs(rng, n):
    return np.column_stack([rng.uniform(0, 4, n), rng.normal(0, 0.01, (n, 3))])


@pytest.mark.parametrize("params", [P, CRAZYFLIE_2], ids=lambda p: p.name)
def test_native_model_matches_numpy_reference_on_random_states(params):
    rng = np.random.default_rng(8)
    X, U = _random_states(rng, 200), _random_inputs(rng, 200)
    veh = _native.vehicle_array(params)
    for x, u in zip(X, U, strict=True):
        ref = _model(x, u, params)
        got = _core.flight_rhs(x, u, veh)
        assert np.all(np.abs(got - ref) <= 1e-12 * (1.0 + np.abs(ref)))
        step = _core.flight_rk4(x, u, 1e-3, 1, veh)
        assert np.max(np.abs(step - _rk4(x, u, 1e-3, params))) < 1e-12


def test_native_rk4_converges_at_fourth_order():
    rng = np.random.default_rng(3)
    x, u = _random_states(rng, 1)[0], np.array([2.0, 1e-4, -2e-4, 5e-5])
    veh = _native.vehicle_array(P)

    def run(m):
        return _core.flight_rk4(x, u, 0.2 / m, m, veh)

    best = run(512)
    errs = np.array([np.max(np.abs(run(m) - best)) for m in (8, 16, 32)])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


# ---- the compiled loop against the Python loop ----------------------------------------


@dataclass(frozen=True)
class _InPython:
    """A built-in controller seen as a user-defined one: flies in the Python loop."""

    inner: object
    name: str = "pd (Python loop)"

    def command(self, state, reference, vehicle, xp):
        return self.inner.command(state, reference, vehicle, xp)


def _assert_same_flight(ctl, reference, params, **kw):
    native = simulate(ctl, reference, params, **kw)
    python = simulate(_InPython(ctl), reference, params, **kw)
    for name in ("time", "state", "command", "wrench", "rotor_forces", "saturated"):
        assert np.array_equal(getattr(native, name), getattr(python, name)), name
    assert (native.status, native.message) == (python.status, python.message)
    return native


def test_paper_helix_is_reproduced_bit_for_bit():
    res = _assert_same_flight(PDController(), HELIX, P)
    assert res.status == "completed" and res.state.shape == (6001, 13)
    assert np.allclose(res.max_error_m, [0.178, 0.091, 0.271], atol=5e-4)


def test_yaw_error_taken_as_is_inside_pi_flies_as_through_atan2(monkeypatch):
    """The yaw error inside [-pi, pi] is used as is; through atan2(sin, cos) (the earlier
    form, in the Python loop) the paper's helix flight agrees to 1e-12."""
    new = simulate(PDController(), HELIX, P)
    monkeypatch.setattr(
        "quadtraj.control.pd._wrap_angle", lambda a, xp: xp.atan2(xp.sin(a), xp.cos(a))
    )
    old = simulate(_InPython(PDController()), HELIX, P)
    assert new.status == old.status == "completed"
    for name in ("state", "command", "wrench", "rotor_forces"):
        a, b = getattr(new, name), getattr(old, name)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), name
    for name in ("rms_error_m", "max_error_m"):
        assert np.allclose(getattr(new, name), getattr(old, name), rtol=1e-12, atol=0), name
    assert not np.array_equal(new.state, old.state)  # the two forms do differ in the last bits


def _yawing_polynomial():
    """Four axes (x, y, z, yaw), two cubic pieces."""
    rng = np.random.default_rng(5)
    return PiecewisePolynomial([0.0, 1.0, 2.0], 0.3 * rng.normal(size=(2, 4, 4)))


@pytest.mark.parametrize(
    "ctl, reference, params, kw",
    [
        (PDController(tilt_compensation=True), HELIX, P, {"control_rate": 200.0}),
        (PDController(), _yawing_polynomial(), CRAZYFLIE_2, {"integration_step": 0.0005}),
        (
            PDController(PDGains(kp_position=2.0)),
            HELIX,
            P,
            {"duration": 14.0, "outside": "hold", "control_rate": 100.0},
        ),
        (GeometricController(), HELIX, CRAZYFLIE_2, {}),
        (GeometricController(), _yawing_polynomial(), P, {"integration_step": 0.001}),
        (
            GeometricController(feedforward=False, kp_position=(9.0, 9.0, 16.0)),
            HELIX,
            P,
            {"control_rate": 200.0},
        ),
    ],
    ids=[
        "tilt",
        "crazyflie-yaw-substeps",
        "hold-after-end",
        "geometric",
        "geometric-yaw-substeps",
        "geometric-no-feedforward",
    ],
)
def test_native_flights_equal_the_python_loop(ctl, reference, params, kw):
    assert _assert_same_flight(ctl, reference, params, **kw).status == "completed"


def test_failed_flights_have_the_same_status_and_message():
    wild = PDController(PDGains(kp_attitude=(3e4, 3e4, 3e4), kd_attitude=(300.0, 300.0, 300.0)))
    res = _assert_same_flight(wild, HELIX, P, control_rate=50.0)
    assert res.status == "diverged" and res.saturation_count > 0
    low = PiecewisePolynomial([0.0, 3.0], np.array([[[0.0, 0.0, -1.0]]]))
    res = _assert_same_flight(
        PDController(), low, P, initial_state=hover_state((0, 0, 0.5)), ground_height=0.0
    )
    assert res.status == "crashed" and "ground_height=0.0" in res.message
    x0 = hover_state((5.5, 0.0, 0.0))
    res = _assert_same_flight(PDController(), HELIX, P, initial_state=x0, max_position_error=0.45)
    assert res.status == "diverged" and "max_position_error" in res.message
    assert res.command.shape == (0, 4)


# ---- references evaluated in the core -------------------------------------------------


def test_native_helix_and_polynomial_rows_match_python_sampling():
    t = np.linspace(0.0, 12.0, 1201)
    args = (np.zeros(2), np.zeros((1, 1, 3)), 0.0)
    rows = _core.flight_reference_rows(t, 1, np.array([5.0, 2.5, 12.0, 1.0]), *args)
    want = HELIX.sample(t).stacked()
    assert np.max(np.abs(rows - want)) <= 1e-12 * max(1.0, np.abs(want).max())
    for poly, yaw in ((_yawing_polynomial(), None), (_yawing_polynomial().select([0, 1, 2]), 0.7)):
        ref = PolynomialReference(poly, yaw)
        tt = np.linspace(0.0, 2.0, 301)
        got = _core.flight_reference_rows(
            tt,
            2,
            np.zeros(4),
            np.ascontiguousarray(poly.breaks),
            np.ascontiguousarray(poly.coefficients),
            yaw or 0.0,
        )
        assert np.max(np.abs(got - ref.sample(tt).stacked())) < 1e-12


def test_flight_on_the_native_helix_matches_the_sampled_rows():
    plan = flight_settings(HELIX, control_rate=500.0)
    x0 = simulate(PDController(), HELIX, P, duration=0.002).state[0]
    gains = _native.native_gains(PDController())
    spec = _native.reference_spec(HELIX, plan)
    assert spec[0] == 1
    got = _native.fly(gains, P, plan, x0, spec)
    want = simulate(PDController(), HELIX, P)
    assert got[0] == 0 and got[1] == 6000
    assert np.max(np.abs(got[2] - want.state)) < 1e-12


# ---- batches --------------------------------------------------------------------------


def test_native_batch_equals_single_flights_and_metrics_only_agrees():
    X = perturbed_initial_states(
        HELIX, P, 5, position_std=0.05, velocity_std=0.1, attitude_std=0.05, seed=2
    )
    X[3, 0] += 1.0
    kw = {"control_rate": 100.0, "duration": 3.0, "max_position_error": 0.55}
    full = simulate_batch(PDController(), HELIX, P, X, threads=2, **kw)
    lean = simulate_batch(PDController(), HELIX, P, X, histories=False, threads=1, **kw)
    assert lean.state is None
    for i in range(5):
        one = simulate(PDController(), HELIX, P, initial_state=X[i], **kw)
        k = one.state.shape[0]
        assert np.array_equal(full.state[i, :k], one.state)
        assert np.all(full.state[i, k:] == one.state[-1])
        assert full.status[i] == one.status and full.saturation_count[i] == one.saturation_count
        assert full.end_time[i] == one.time[-1]
        for res in (full, lean):
            assert np.array_equal(res.final_state[i], one.state[-1])
            assert np.allclose(res.rms_error_m[i], one.rms_error_m, rtol=1e-12, atol=0)
            assert np.array_equal(res.max_error_m[i], one.max_error_m)
            assert np.array_equal(res.max_error_time_s[i], one.metrics.max_error_time_s)
    assert list(full.status) == ["completed"] * 3 + ["diverged", "completed"]


def test_lockstep_lanes_that_end_at_different_periods_equal_single_flights():
    # flights 0 and 1 fly in lockstep, then 2 and 3: the first lane of a pair ends (0), the
    # second (3), both (4, 5 at different periods); the other lane goes on alone each time
    X = perturbed_initial_states(HELIX, P, 6, position_std=0.02, seed=8)
    for i, axis, offset, speed in (
        (0, 0, 0.4, 1.0),
        (3, 1, -0.4, 2.0),
        (4, 2, 0.4, 1.0),
        (5, 0, 0.4, 2.0),
    ):
        X[i, axis] += offset  # m, then m/s: off and moving away, out of the 0.55 m bound
        X[i, 3 + axis] += speed
    kw = {"control_rate": 100.0, "duration": 2.0, "max_position_error": 0.55}
    for threads in (1, 2):
        lean = simulate_batch(PDController(), HELIX, P, X, histories=False, threads=threads, **kw)
        ends = []
        for i in range(6):
            one = simulate(PDController(), HELIX, P, initial_state=X[i], **kw)
            ends.append(one.time[-1])
            assert lean.status[i] == one.status and lean.end_time[i] == one.time[-1]
            assert np.array_equal(lean.final_state[i], one.state[-1])
            assert np.array_equal(lean.max_error_m[i], one.max_error_m)
            assert lean.saturation_count[i] == one.saturation_count
    assert list(lean.status) == ["diverged", "completed", "completed"] + ["diverged"] * 3
    assert 0.0 < min(ends) and ends[4] != ends[5] and ends[0] < ends[1] == 2.0


@pytest.mark.parametrize("ctl", [PDController(), GeometricController()], ids=["pd", "geometric"])
def test_lockstep_grouping_changes_no_result(ctl):
    # 7 flights: groups of 4 (AVX) leave 3 (a pair and one alone), pairs leave one alone
    X = perturbed_initial_states(HELIX, P, 7, position_std=0.05, velocity_std=0.1, seed=11)
    X[2, 0] += 0.5
    X[2, 3] += 3.0  # ends early, inside a group
    kw = {"control_rate": 100.0, "duration": 1.5, "max_position_error": 0.55}
    plan = flight_settings(HELIX, duration=1.5, control_rate=100.0, max_position_error=0.55)
    gains = _native.native_gains(ctl)
    spec = _native.reference_spec(HELIX, plan)
    runs = {}
    for lanes in (1, 2, 4):
        try:
            runs[lanes] = _native.fly_batch(
                gains, P, plan, X, spec, histories=True, threads=2, lanes=lanes
            )
        except ValueError as exc:  # four lanes need AVX
            assert lanes == 4 and "lanes" in str(exc)
    for out in runs.values():
        for a, b in zip(out, runs[1], strict=True):
            assert np.array_equal(a, b)
    one = simulate(ctl, HELIX, P, initial_state=X[2], **kw)
    assert runs[1][0][2] != 0 and np.array_equal(runs[1][5][2, : one.state.shape[0]], one.state)


def test_ten_thousand_flights_metrics_only():
    n = 10_000
    X = perturbed_initial_states(HELIX, P, n, position_std=0.05, velocity_std=0.05, seed=4)
    kw = {"control_rate": 100.0, "duration": 0.5}
    res = simulate_batch(PDController(), HELIX, P, X, histories=False, **kw)
    assert res.state is None and res.final_state.shape == (n, 13)
    assert np.all(res.status == "completed") and np.all(np.isfinite(res.rms_error_m))
    for i in (0, 4321, n - 1):
        one = simulate(PDController(), HELIX, P, initial_state=X[i], **kw)
        assert np.array_equal(res.final_state[i], one.state[-1])
        assert np.array_equal(res.max_error_m[i], one.max_error_m)


def test_bad_batch_options_raise():
    X = perturbed_initial_states(HELIX, P, 2, seed=1)
    with pytest.raises(InvalidInputError, match="histories"):
        simulate_batch(_InPython(PDController()), HELIX, P, X, histories=False, duration=0.1)
    with pytest.raises(InvalidInputError, match="histories"):
        simulate_batch(PDController(), HELIX, P, X, histories="no", duration=0.1)
    for bad in (0, 2000, 1.5):
        with pytest.raises(InvalidInputError, match="threads"):
            simulate_batch(PDController(), HELIX, P, X, threads=bad, duration=0.1)


# ---- Monte Carlo ----------------------------------------------------------------------


def test_monte_carlo_is_seeded_and_equals_single_flights():
    perturb = {"position_std": 0.05, "velocity_std": 0.05, "attitude_std": 0.02}
    kw = {"control_rate": 100.0, "duration": 2.0}
    a = monte_carlo(HELIX, PDController(), P, 50, perturb=perturb, seed=7, **kw)
    b = monte_carlo(HELIX, PDController(), P, 50, perturb=perturb, seed=7, threads=1, **kw)
    c = monte_carlo(HELIX, PDController(), P, 50, perturb=perturb, seed=8, **kw)
    for name in ("initial_states", "status", "rms_error_m", "max_error_m", "final_state"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.max_error_m, c.max_error_m)
    assert np.array_equal(
        a.initial_states, perturbed_initial_states(HELIX, P, 50, seed=7, **perturb)
    )
    one = simulate(PDController(), HELIX, P, initial_state=a.initial_states[17], **kw)
    assert np.array_equal(a.max_error_m[17], one.max_error_m)
    q = a.quantiles((0.1, 0.5, 0.9))
    assert q["max_error_m"].shape == (3, 3) and a.completed_fraction == 1.0
    assert np.array_equal(q["max_error_m"], np.quantile(a.max_error_m, [0.1, 0.5, 0.9], axis=0))
    py = monte_carlo(HELIX, _InPython(PDController()), P, 50, perturb=perturb, seed=7, **kw)
    assert np.allclose(py.rms_error_m, a.rms_error_m, rtol=1e-12, atol=0)
    assert np.allclose(py.max_error_m, a.max_error_m, rtol=1e-12, atol=0)


def test_bad_monte_carlo_arguments_raise():
    with pytest.raises(InvalidInputError, match="mass_scale"):
        monte_carlo(HELIX, PDController(), P, 2, perturb={"mass_scale": 0.1})
    with pytest.raises(InvalidInputError, match="mass_scale_std"):
        monte_carlo(HELIX, PDController(), P, 2, perturb={"mass_scale_std": -0.1})
    for n in (0, 10**7):
        with pytest.raises(InvalidInputError, match="`n`"):
            monte_carlo(HELIX, PDController(), P, n)
    res = monte_carlo(HELIX, PDController(), P, 2, duration=0.1)
    with pytest.raises(InvalidInputError, match="`q`"):
        res.quantiles([1.5])


# ---- one error policy -----------------------------------------------------------------


@dataclass(frozen=True)
class _Faulty:
    """A user controller with a bug that shows at its fourth call."""

    name: str = "faulty"
    calls: list = None

    def command(self, state, reference, vehicle, xp):
        self.calls.append(1)
        if len(self.calls) == 4:
            raise ValueError("a typo in the user's controller")
        return PDController().command(state, reference, vehicle, xp)


@pytest.mark.parametrize("batch", [False, True], ids=["simulate", "simulate_batch"])
def test_user_controller_errors_propagate_with_step_and_time(batch):
    ctl = _Faulty(calls=[])
    with pytest.raises(ValueError, match="typo") as info:
        if batch:
            simulate_batch(
                ctl,
                HELIX,
                P,
                perturbed_initial_states(HELIX, P, 2, seed=1),
                control_rate=100.0,
                duration=1.0,
            )
        else:
            simulate(ctl, HELIX, P, control_rate=100.0, duration=1.0)
    assert any("control step 3, t=0.03 s" in note for note in info.value.__notes__)


def test_native_batch_with_one_vehicle_per_flight_equals_single_flights():
    X = perturbed_initial_states(HELIX, P, 3, position_std=0.05, seed=11)
    params = [P, P.replace(mass=0.2), P.replace(inertia=P.inertia * 1.2)]
    kw = {"control_rate": 100.0, "duration": 3.0}
    for ctl in (PDController(), GeometricController()):
        res = simulate_batch(ctl, HELIX, params, X, **kw)
        lean = simulate_batch(ctl, HELIX, params, X, histories=False, **kw)
        for i in range(3):
            one = simulate(ctl, HELIX, params[i], initial_state=X[i], **kw)
            assert np.array_equal(res.state[i], one.state)
            assert np.array_equal(lean.max_error_m[i], one.max_error_m)


def test_monte_carlo_perturbs_mass_and_inertia():
    perturb = {"position_std": 0.02, "mass_scale_std": 0.1, "inertia_scale_std": 0.2}
    kw = {"control_rate": 100.0, "duration": 1.0}
    res = monte_carlo(HELIX, PDController(), P, 20, perturb=perturb, seed=3, **kw)
    assert np.all(res.mass_scale > 0) and np.std(np.log(res.mass_scale)) > 0.03
    assert not np.allclose(res.mass_scale, res.inertia_scale)
    i = 9
    v = P.replace(mass=P.mass * res.mass_scale[i], inertia=P.inertia * res.inertia_scale[i])
    x0 = res.initial_states[i]
    one = simulate(PDController(), HELIX, v, initial_state=x0, controller_params=P, **kw)
    assert np.array_equal(res.final_state[i], one.state[-1])
    # the controller keeps the nominal model: told the perturbed one, it flies otherwise
    told = simulate(PDController(), HELIX, v, initial_state=x0, **kw)
    assert not np.array_equal(told.state[-1], one.state[-1])
    again = monte_carlo(HELIX, PDController(), P, 20, perturb=perturb, seed=3, **kw)
    assert np.array_equal(again.final_state, res.final_state)


@pytest.mark.parametrize(
    "ctl",
    [PDController(), GeometricController(), _InPython(PDController())],
    ids=["pd", "geometric", "python"],
)
def test_controller_params_is_the_model_the_controller_is_given(ctl):
    heavy = P.replace(mass=1.3 * P.mass, inertia=1.2 * P.inertia)
    kw = {"control_rate": 100.0, "duration": 0.2}
    x0 = simulate(ctl, HELIX, P, **kw).state[0]
    nominal = simulate(ctl, HELIX, P, initial_state=x0, **kw)
    blind = simulate(ctl, HELIX, heavy, initial_state=x0, controller_params=P, **kw)
    told = simulate(ctl, HELIX, heavy, initial_state=x0, **kw)
    # the first command depends only on the state and the model the controller is given
    assert np.array_equal(blind.command[0], nominal.command[0])
    assert told.command[0, 0] == pytest.approx(1.3 * nominal.command[0, 0], rel=1e-12)
    assert not np.array_equal(blind.state[-1], nominal.state[-1])  # it flies the heavy one
    batch = simulate_batch(ctl, HELIX, [heavy, P], np.stack([x0, x0]), controller_params=P, **kw)
    assert np.array_equal(batch.state[0], blind.state)
    assert np.array_equal(batch.state[1], nominal.state)
    with pytest.raises(InvalidInputError, match="controller_params"):
        simulate(ctl, HELIX, P, controller_params="heavy", **kw)
    with pytest.raises(InvalidInputError, match="controller_params"):
        simulate_batch(ctl, HELIX, P, x0[None, :], controller_params=1.0, **kw)


@pytest.mark.parametrize(
    "ctl", [PDController(), _InPython(PDController())], ids=["native", "python"]
)
def test_batch_stride_keeps_every_kth_state(ctl):
    X = perturbed_initial_states(HELIX, P, 3, position_std=0.05, seed=5)
    X[1, 0] += 1.0
    kw = {"control_rate": 100.0, "duration": 1.0, "max_position_error": 0.5}
    full = simulate_batch(ctl, HELIX, P, X, **kw)
    some = simulate_batch(ctl, HELIX, P, X, stride=7, **kw)
    assert some.state.shape == (3, 15, 13) and np.array_equal(some.time, full.time[::7])
    assert np.array_equal(some.state, full.state[:, ::7])
    assert np.array_equal(some.desired.position, full.desired.position[::7])
    assert np.array_equal(some.final_state, full.final_state)
    assert np.array_equal(some.max_error_m, full.max_error_m) and some.status[1] == "diverged"
    with pytest.raises(InvalidInputError, match="stride"):
        simulate_batch(ctl, HELIX, P, X, stride=101, **kw)
