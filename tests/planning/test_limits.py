"""The Limits record, its presets, and the smallest time stretch that meets it."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from quadtraj import (
    CRAZYFLIE_2,
    CRAZYFLIE_2_LIMITS,
    PAPER_VEHICLE,
    PAPER_VEHICLE_LIMITS,
    InfeasibleError,
    InvalidInputError,
    Limits,
    PiecewisePolynomial,
    check_limits,
    plan,
    scale_to_limits,
)


def test_presets_are_derived_from_the_vehicles():
    assert PAPER_VEHICLE_LIMITS.thrust_range == pytest.approx((0.0, 2 * PAPER_VEHICLE.gravity))
    assert PAPER_VEHICLE_LIMITS.max_tilt == pytest.approx(math.radians(60.0))
    hi = 4 * CRAZYFLIE_2.rotor_force_max / CRAZYFLIE_2.mass
    assert CRAZYFLIE_2_LIMITS.thrust_range == pytest.approx((0.0, hi))
    assert hi == pytest.approx(23.58, abs=0.01)
    assert CRAZYFLIE_2_LIMITS.max_tilt == pytest.approx(math.acos(CRAZYFLIE_2.gravity / hi))
    assert CRAZYFLIE_2_LIMITS.max_body_rate == pytest.approx(math.radians(2000.0))
    assert "Foerster" in CRAZYFLIE_2_LIMITS.source and "2 g" in PAPER_VEHICLE_LIMITS.source
    weak = PAPER_VEHICLE.replace(rotor_force_max=0.2 * PAPER_VEHICLE.weight)
    assert Limits.from_vehicle(weak).max_tilt is None  # 0.8 g of thrust: no level flight


def test_limits_validate_and_are_frozen():
    lim = Limits(max_speed=2, velocity_box=[1, 2, 3], thrust_range=[0, 20])
    assert lim.velocity_box == (1.0, 2.0, 3.0) and lim.thrust_range == (0.0, 20.0)
    assert lim.names == ("speed", "velocity_box", "thrust")
    with pytest.raises(dataclasses.FrozenInstanceError):
        lim.max_speed = 3.0
    assert lim.replace(max_speed=None).names == ("velocity_box", "thrust")
    for kwargs, match in [
        ({"max_speed": -1.0}, "max_speed"),
        ({"max_jerk": float("nan")}, "max_jerk"),
        ({"velocity_box": (1.0, 0.0, 1.0)}, "velocity_box"),
        ({"acceleration_box": (1.0, 1.0)}, "acceleration_box"),
        ({"max_tilt": 4.0}, "max_tilt"),
        ({"thrust_range": (5.0, 2.0)}, "thrust_range"),
        ({"thrust_range": (-1.0, 2.0)}, "thrust_range"),
        ({"max_body_rate": "fast"}, "max_body_rate"),
    ]:
        with pytest.raises(InvalidInputError, match=match):
            Limits(**kwargs)


def _course(seed: int = 3, n: int = 8) -> PiecewisePolynomial:
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(n, 4))
    return plan(w, np.cumsum(np.r_[0.0, rng.uniform(0.5, 1.5, n - 1)])).trajectory


def _brute_force(traj, limits, k_lo, k_hi, steps=4000) -> float:
    """The first feasible stretch on a geometric grid, refined by bisection (oracle)."""
    grid = np.geomspace(k_lo, k_hi, steps)
    ok = np.array([check_limits(traj.scale_time(k), limits).ok for k in grid])
    assert ok[-1] and not ok[0]
    i = int(np.argmax(ok))
    a, b = grid[i - 1], grid[i]
    for _ in range(60):
        mid = 0.5 * (a + b)
        a, b = (a, mid) if check_limits(traj.scale_time(mid), limits).ok else (mid, b)
    return b


@pytest.mark.parametrize(
    "name, limits",
    [
        ("speed", Limits(max_speed=0.7)),
        ("jerk_box", Limits(jerk_box=(1.0, 2.0, 3.0), max_acceleration=5.0)),
        ("tilt", Limits(max_tilt=0.1, max_speed=5.0)),
        ("thrust", Limits(thrust_range=(8.0, 10.5))),
        ("body_rate", Limits(max_body_rate=0.3)),
        ("crazyflie", CRAZYFLIE_2_LIMITS.replace(max_tilt=0.2, max_body_rate=1.0, max_speed=3.0)),
    ],
)
def test_scale_matches_a_brute_force_search(name, limits):
    traj = _course()
    res = scale_to_limits(traj, limits)
    assert res.report.ok and check_limits(res.trajectory, limits).ok
    np.testing.assert_allclose(res.trajectory.breaks, traj.scale_time(res.factor).breaks)
    slower = check_limits(traj.scale_time(res.factor * (1 - 1e-9)), limits)
    assert not slower.ok  # smallest to 1e-9
    reference = _brute_force(traj, limits, res.factor / 3, res.factor * 3, steps=60)
    assert res.factor == pytest.approx(reference, rel=1e-9)
    assert res.binding in limits.names


def test_homogeneous_limits_scale_in_closed_form():
    traj = _course()
    peaks = check_limits(traj, Limits(max_speed=1.0, max_acceleration=1.0, max_jerk=1.0))
    res = scale_to_limits(traj, Limits(max_acceleration=0.5))
    assert res.factor == pytest.approx(math.sqrt(peaks["acceleration"].peak / 0.5), rel=1e-13)
    assert res.evaluations == 0 and res.binding == "acceleration"
    fast = scale_to_limits(traj, Limits(max_jerk=1e4))  # far inside: a speed-up
    assert fast.factor == pytest.approx((peaks["jerk"].peak / 1e4) ** (1 / 3), rel=1e-13)
    assert fast.factor < 1


def test_scale_refuses_what_no_stretch_can_meet():
    traj = _course()
    with pytest.raises(InfeasibleError, match="does not contain g"):
        scale_to_limits(traj, Limits(thrust_range=(10.0, 20.0)))
    with pytest.raises(InvalidInputError, match="bounds nothing"):
        scale_to_limits(traj, Limits())
    line = PiecewisePolynomial([0.0, 1.0], np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]]))
    with pytest.raises(InvalidInputError, match="any speed-up"):
        scale_to_limits(line, Limits(max_tilt=0.5))


@pytest.mark.parametrize(
    "limits",
    [
        CRAZYFLIE_2_LIMITS.replace(max_speed=2.0),
        Limits(max_speed=2.0, jerk_box=(30, 30, 20), max_yaw_rate=1.0),
        CRAZYFLIE_2_LIMITS.replace(max_tilt=0.3, max_speed=9.0),
    ],
)
def test_scale_report_is_the_check_of_the_stretched_trajectory(limits):
    rng = np.random.default_rng(11)
    w = np.column_stack([np.cumsum(rng.normal(size=(9, 3)), axis=0), rng.uniform(-1, 1, 9)])
    res = scale_to_limits(plan(w, np.arange(9) * 0.8).trajectory, limits)
    direct = check_limits(res.trajectory, limits)
    assert res.report.ok and direct.ok and list(res.report.checks) == list(direct.checks)
    for name, c in direct.checks.items():
        r = res.report[name]
        assert r.peak == pytest.approx(c.peak, rel=1e-12) and r.limit == c.limit
        assert r.margin == pytest.approx(c.margin, rel=1e-9, abs=1e-12 * c.limit)
        assert r.violations.shape == (0, 2)
        assert r.peak_time == pytest.approx(c.peak_time, abs=1e-9 * res.trajectory.duration)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_speed": 1e77}, r"`max_speed` must lie in \[1e-12, 1e\+12\]; got 1e\+77"),
        ({"max_acceleration": 1e-300}, r"`max_acceleration` must lie in \[1e-12, 1e\+12\]"),
        ({"velocity_box": [1.0, 1.0, 1e13]}, r"`velocity_box` must hold 3 numbers in \[1e-12"),
        ({"thrust_range": (0.0, 1e20)}, r"0 <= low < high <= 1e\+12"),
        ({"max_speed": [np.float64(0.002), 0.0]}, r"positive number; got \[0\.002, 0\.0\]$"),
        ({"max_speed": [[np.float64(0.002)], (np.int64(3),)]}, r"got \[\[0\.002\], \(3,\)\]$"),
    ],
)
def test_bounds_outside_the_representable_range_are_refused(kwargs, match):
    # squares, products and ratios of such bounds overflowed float64 inside the checks
    with pytest.raises(InvalidInputError, match=match):
        Limits(**kwargs)
    Limits(max_speed=1e12, max_acceleration=1e-12)  # the range's ends are accepted


def test_a_trajectory_too_large_for_the_checks_is_refused_by_name():
    # speed of about 1e200 m/s: its square overflows float64
    traj = PiecewisePolynomial([0.0, 1.0], np.array([[[0.0] * 3, [1e200, 0.0, 0.0]]]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidInputError, match="derivative 1 reaches about 1e"):
            check_limits(traj, Limits(max_speed=1.0))
