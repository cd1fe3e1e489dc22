"""Per-rotor thrust limits: the certified check against 10^5-point sampling of the flatness map."""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj import CRAZYFLIE_2, PAPER_VEHICLE, Limits, check_limits, plan, scale_to_limits
from quadtraj.errors import InvalidInputError
from quadtraj.planning import limit_rotors as lr
from quadtraj.planning.limit_intervals import INTERVAL, Interval
from quadtraj.vehicle.flatness import FlatOutputs, flat_to_state

VEHICLES = {"paper": PAPER_VEHICLE, "crazyflie": CRAZYFLIE_2}


def _walk(seed: int, m: int = 6, step: float = 1.1):
    rng = np.random.default_rng(seed)
    w = np.cumsum(rng.normal(size=(m + 1, 4)), axis=0)
    w[:, 3] *= 0.7
    return plan(w, np.arange(m + 1) * step).trajectory


def _flat(traj, t):
    return FlatOutputs(
        t,
        traj(t)[:, :3],
        traj(t, 1)[:, :3],
        traj(t, 2)[:, :3],
        traj(t, 3)[:, :3],
        traj(t, 4)[:, :3],
        traj(t)[:, 3],
        traj(t, 1)[:, 3],
        traj(t, 2)[:, 3],
    )


def _sampled(traj, vehicle, n: int = 100_000):
    """Times and rotor forces (n, 4) from the flatness map (the oracle)."""
    t = np.linspace(traj.start_time, traj.end_time, n)
    return t, flat_to_state(_flat(traj, t), vehicle).rotor_forces


def _refined(traj, vehicle, t, f, sign: float) -> float:
    """The sampled largest (sign 1) or smallest (sign -1) force, refined by two zooms."""
    k = int(np.argmax(sign * f.max(axis=1) if sign > 0 else -f.min(axis=1)))
    best, h = t[k], t[1] - t[0]
    for _ in range(3):
        tt = np.clip(np.linspace(best - 2 * h, best + 2 * h, 4001), traj.start_time, traj.end_time)
        ff = flat_to_state(_flat(traj, tt), vehicle).rotor_forces
        v = ff.max(axis=1) if sign > 0 else ff.min(axis=1)
        best, h = tt[int(np.argmax(sign * v))], h / 1000
    return float(v.max() if sign > 0 else v.min())


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_point_forces_are_the_flatness_maps(name):
    traj = _walk(3)
    t = np.linspace(0.0, traj.end_time, 777)
    f = flat_to_state(_flat(traj, t), VEHICLES[name]).rotor_forces
    x = np.column_stack(
        [
            traj(t, 2)[:, :3] + [0, 0, VEHICLES[name].gravity],
            traj(t, 3)[:, :3],
            traj(t, 4)[:, :3],
            traj(t)[:, 3],
            traj(t, 1)[:, 3],
            traj(t, 2)[:, 3],
        ]
    )
    np.testing.assert_allclose(lr.rotor_force_values(x, VEHICLES[name]), f, rtol=1e-12, atol=1e-14)


def test_interval_arithmetic_encloses_every_point():
    rng = np.random.default_rng(7)
    lo = rng.normal(size=(500, 12)) + np.r_[0, 0, 9.81, np.zeros(9)]
    width = rng.uniform(0, 0.3, size=(500, 12)) * rng.uniform(0, 1, size=(500, 1)) ** 3
    width[:, 9] *= 30.0  # yaw boxes up to several radians wide, across cos/sin extremes
    box = [Interval.of(lo[:, i], lo[:, i] + width[:, i]) for i in range(12)]
    with np.errstate(all="ignore"):
        enc = lr._forces(box, INTERVAL, CRAZYFLIE_2)
    for _ in range(20):
        x = lo + rng.uniform(size=lo.shape) * width
        f = lr.rotor_force_values(x, CRAZYFLIE_2)
        for r in range(4):
            assert np.all((enc[r].lo <= f[:, r]) & (f[:, r] <= enc[r].hi))
    # the enclosures shrink with the boxes (first order): tight on small boxes
    small = [Interval.of(lo[:, i], lo[:, i] + 1e-9) for i in range(12)]
    with np.errstate(all="ignore"):
        tight = lr._forces(small, INTERVAL, CRAZYFLIE_2)
    assert np.median(tight[0].hi - tight[0].lo) < 1e-6


@pytest.mark.parametrize(("seed", "name"), [(1, "paper"), (2, "crazyflie"), (5, "crazyflie")])
def test_met_limits_agree_with_dense_sampling(seed, name):
    vehicle, traj = VEHICLES[name], _walk(seed)
    check = lr.check_rotor_thrust(traj, vehicle)
    t, f = _sampled(traj, vehicle)
    assert check.ok == bool(
        np.all(
            (f >= vehicle.rotor_force_min - 1e-9 * vehicle.rotor_force_max)
            & (f <= vehicle.rotor_force_max * (1 + 1e-9))
        )
    )
    assert check.peak >= f.max() - 1e-13 and check.trough <= f.min() + 1e-13
    assert check.peak == pytest.approx(_refined(traj, vehicle, t, f, 1.0), rel=1e-9)
    assert check.trough == pytest.approx(_refined(traj, vehicle, t, f, -1.0), rel=1e-9, abs=1e-12)
    assert check.peak <= check.peak_bound <= check.peak + lr.PEAK_GAP * vehicle.rotor_force_max
    at = flat_to_state(_flat(traj, np.array([check.peak_time])), vehicle).rotor_forces.max()
    assert at == pytest.approx(check.peak, rel=1e-12)


@pytest.mark.parametrize(
    ("seed", "name", "high", "low"),
    [(1, "paper", 0.9, None), (2, "crazyflie", 0.8, 1.3), (4, "paper", None, 2.0)],
)
def test_violations_contain_every_sampled_one_and_end_at_crossings(seed, name, high, low):
    traj = _walk(seed)
    base = lr.check_rotor_thrust(traj, VEHICLES[name])
    change = {}
    if high is not None:
        change["rotor_force_max"] = high * base.peak
    if low is not None:
        change["rotor_force_min"] = low * base.trough
    vehicle = VEHICLES[name].replace(**change)
    check = lr.check_rotor_thrust(traj, vehicle)
    fmin, fmax = vehicle.rotor_force_min, vehicle.rotor_force_max
    t, f = _sampled(traj, vehicle)
    tol = lr.ROTOR_TOLERANCE * fmax
    bad = t[(f.max(axis=1) > fmax + tol) | (f.min(axis=1) < fmin - tol)]
    assert bad.size > 100 and not check.ok
    iv = check.violations
    inside = ((iv[:, 0][None, :] <= bad[:, None]) & (bad[:, None] <= iv[:, 1][None, :])).any(axis=1)
    assert inside.all()
    # every end inside the time range is a crossing: a force at its bound (to the width
    # of the smallest sub-interval)
    ends = iv.ravel()
    ends = ends[(ends > traj.start_time) & (ends < traj.end_time)]
    fe = flat_to_state(_flat(traj, ends), vehicle).rotor_forces
    gap = np.minimum(np.abs(fe.max(axis=1) - fmax), np.abs(fe.min(axis=1) - fmin))
    assert ends.size and gap.max() < 1e-6 * fmax
    # the interval count equals the sampled count of violated stretches
    runs = np.count_nonzero(np.diff(np.r_[0, np.isin(t, bad).astype(int)]) == 1)
    assert iv.shape[0] == runs


def test_a_violation_narrower_than_the_sample_spacing_is_found():
    traj = _walk(1)
    base = lr.check_rotor_thrust(traj, PAPER_VEHICLE)
    excess = 2e-9
    vehicle = PAPER_VEHICLE.replace(rotor_force_max=base.peak * (1 - excess))
    check = lr.check_rotor_thrust(traj, vehicle)
    assert check.violations.shape == (1, 2)
    a, b = check.violations[0]
    assert a <= base.peak_time <= b
    # width of a quadratic peak: 2 sqrt(2 excess peak / |f''|), f'' by central differences
    h = 1e-4
    tt = base.peak_time + np.array([-h, 0.0, h])
    fr = flat_to_state(_flat(traj, tt), PAPER_VEHICLE).rotor_forces.max(axis=1)
    curvature = abs(fr[0] - 2 * fr[1] + fr[2]) / h**2
    # a violation is an excess over the bound by more than ROTOR_TOLERANCE f_max
    width = 2 * np.sqrt(2 * (excess - lr.ROTOR_TOLERANCE) * base.peak / curvature)
    assert b - a == pytest.approx(width, rel=0.05)
    assert b - a < (traj.end_time - traj.start_time) / 1e5  # sampling's spacing is wider


def test_check_limits_reports_rotor_thrust_with_the_vehicle():
    traj = _walk(2)
    limits = Limits(max_speed=50.0, rotor_thrust=True, thrust_range=(0.0, 30.0))
    assert limits.names == ("speed", "thrust", "rotor_thrust")
    report = check_limits(traj, limits, CRAZYFLIE_2)
    assert list(report.checks) == ["speed", "thrust", "rotor_thrust"]
    direct = lr.check_rotor_thrust(traj, CRAZYFLIE_2)
    assert report["rotor_thrust"].peak == direct.peak and report["rotor_thrust"].unit == "N"
    assert report.ok == all(c.ok for c in report.checks.values())
    with pytest.raises(InvalidInputError, match="pass the `vehicle`"):
        check_limits(traj, limits)
    with pytest.raises(InvalidInputError, match="does not search on the per-rotor thrust"):
        scale_to_limits(traj, limits, CRAZYFLIE_2)
    with pytest.raises(InvalidInputError, match="`rotor_thrust` must be True or False"):
        Limits(rotor_thrust="yes")
