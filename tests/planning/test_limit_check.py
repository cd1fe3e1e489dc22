"""Exact limit checks against independent dense sampling (evaluation and the flatness map)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from quadtraj import (
    CRAZYFLIE_2,
    PAPER_VEHICLE,
    InvalidInputError,
    Limits,
    PiecewisePolynomial,
    check_limits,
    plan,
)
from quadtraj.vehicle.flatness import FlatOutputs, flat_to_state

G = 9.81
SAMPLES = 100_001


def _oracle(traj: PiecewisePolynomial, t: np.ndarray, limits: Limits) -> dict:
    """Every limited quantity at the times ``t``, from evaluation and flat_to_state."""
    v, a, j = (traj(t, k)[:, :3] for k in (1, 2, 3))
    yaw = [traj(t, k)[:, 3] if traj.dimension > 3 else np.zeros(t.size) for k in (0, 1, 2)]
    flat = FlatOutputs(t, traj(t)[:, :3], v, a, j, traj(t, 4)[:, :3], *yaw)
    state = flat_to_state(flat, PAPER_VEHICLE.replace(gravity=limits.gravity))
    out = {
        "speed": np.linalg.norm(v, axis=1),
        "acceleration": np.linalg.norm(a, axis=1),
        "jerk": np.linalg.norm(j, axis=1),
        "tilt": np.arccos(np.clip(state.rotation[:, 2, 2], -1.0, 1.0)),
        "thrust": state.thrust / PAPER_VEHICLE.mass,
        "body_rate": np.hypot(state.body_rates[:, 0], state.body_rates[:, 1]),
        "yaw_rate": np.abs(yaw[1]),
    }
    for name, x in (("velocity_box", v), ("acceleration_box", a), ("jerk_box", j)):
        box = getattr(limits, name)
        if box is not None:
            out[name] = np.max(np.abs(x) / np.asarray(box), axis=1)
    return out


def _refined_max(traj, limits, name, t_guess, h) -> float:
    """The oracle's local maximum near ``t_guess``: a finer grid, then a bounded scalar search."""
    lo, hi = max(traj.start_time, t_guess - h), min(traj.end_time, t_guess + h)
    fine = np.linspace(lo, hi, 1001)
    best = fine[np.argmax(_oracle(traj, fine, limits)[name])]
    step = fine[1] - fine[0]
    lo, hi = max(lo, best - 2 * step) - best, min(hi, best + 2 * step) - best

    def f(u):  # in u = t - best: the search's relative tolerance then stays small
        return -_oracle(traj, np.array([best + u]), limits)[name][0]

    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-15})
    return max(-res.fun, -f(lo), -f(hi), -f(0.0))


def _random_plan(seed: int, n: int = 6, scale: float = 1.0) -> PiecewisePolynomial:
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(n, 4)) * [1.0, 1.0, 0.5, 1.0]
    times = np.cumsum(np.r_[0.0, rng.uniform(0.8, 1.6, n - 1)]) * scale
    return plan(w, times).trajectory


ALL = Limits(
    max_speed=1.0,
    max_acceleration=2.0,
    max_jerk=6.0,
    velocity_box=(0.8, 0.8, 0.5),
    acceleration_box=(1.5, 1.5, 1.0),
    jerk_box=(4.0, 4.0, 3.0),
    max_tilt=0.15,
    thrust_range=(9.0, 11.0),
    max_body_rate=0.8,
    max_yaw_rate=1.0,
)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_peaks_agree_with_dense_sampling_and_intervals_cover_every_sampled_violation(seed):
    traj = _random_plan(seed)
    report = check_limits(traj, ALL)
    t = np.linspace(traj.start_time, traj.end_time, SAMPLES)
    sampled = _oracle(traj, t, ALL)
    h = 2 * (t[1] - t[0])
    assert set(report.checks) == set(sampled)
    for name, check in report.checks.items():
        x = sampled[name]
        scale = check.limit
        # never below a sampled value; equal to the refined sampled maximum to 1e-9
        assert x.max() <= check.peak + 1e-12 * max(scale, check.peak), name
        refined = _refined_max(traj, ALL, name, t[np.argmax(x)], h)
        assert check.peak == pytest.approx(refined, rel=1e-9, abs=1e-12), name
        assert _oracle(traj, np.array([check.peak_time]), ALL)[name][0] == pytest.approx(
            check.peak, rel=1e-9
        )
        lo = check.lower_limit if name == "thrust" else -np.inf
        viol = (x > check.limit * (1 + 1e-9)) | (x < lo - 1e-9 * check.limit)
        iv = check.violations
        inside = np.zeros(t.size, bool)
        for a, b in iv:
            inside |= (t >= a - 1e-9) & (t <= b + 1e-9)
        assert np.all(inside[viol]), name
        assert check.ok == (not viol.any()) or abs(check.margin) < 1e-6 * scale, name
        # interval ends are crossings (or ends of the trajectory)
        ends = iv.ravel()
        ends = ends[(ends > traj.start_time + 1e-9) & (ends < traj.end_time - 1e-9)]
        if ends.size:
            at = _oracle(traj, ends, ALL)[name]
            near = np.minimum(np.abs(at - check.limit), np.abs(at - lo))
            assert np.all(near <= 1e-8 * check.limit), name
    assert report.ok == all(c.ok for c in report.checks.values())


def test_thrust_trough_matches_sampling():
    traj = _random_plan(5)
    check = check_limits(traj, Limits(thrust_range=(1.0, 100.0)))["thrust"]
    t = np.linspace(traj.start_time, traj.end_time, SAMPLES)
    x = _oracle(traj, t, ALL)["thrust"]
    assert x.min() >= check.trough - 1e-12
    assert check.trough == pytest.approx(x.min(), rel=1e-6)
    assert check.margin == pytest.approx(min(100.0 - check.peak, check.trough - 1.0))


def _from_velocity(breaks, vel_segments) -> PiecewisePolynomial:
    """x-axis position whose velocity on segment i has ascending local coefficients vel_segments[i]."""
    width = max(len(v) for v in vel_segments) + 1
    coef = np.zeros((len(vel_segments), width, 3))
    for i, v in enumerate(vel_segments):
        coef[i, 1 : len(v) + 1, 0] = np.asarray(v) / np.arange(1, len(v) + 1)
    return PiecewisePolynomial(breaks, coef)


def _bump(height: float, width: float) -> list[float]:
    """Local coefficients of ``height * (4 tau (width - tau) / width^2)^2`` on [0, width]."""
    base = [0.0, 4.0 / width, -4.0 / width**2]
    return list(height * np.polynomial.polynomial.polymul(base, base))


def test_a_narrow_spike_between_samples_is_found_exactly():
    width = 2e-6  # far narrower than the 1e-5 s spacing of 1e5 samples over 1 s
    bump = _bump(1.0, width)
    bump[0] += 0.5
    traj = _from_velocity([0.0, 0.5, 0.5 + width, 1.0], [[0.5], bump, [0.5]])
    check = check_limits(traj, Limits(max_speed=1.2))["speed"]
    assert check.peak == pytest.approx(1.5, rel=1e-12)
    assert check.peak_time == pytest.approx(0.5 + width / 2, abs=1e-15)
    # the exact crossings: 0.5 + h (4 s (1 - s))^2 = 1.2 on the bump, s in [0, 1]
    s = np.roots([16.0, -32.0, 16.0, 0.0, -0.7])
    s = np.sort(s[np.isreal(s)].real)
    s = s[(s >= 0) & (s <= 1)]
    np.testing.assert_allclose(check.violations, [0.5 + width * s], rtol=0, atol=1e-15)


def test_a_spike_that_sampling_sees_is_never_missed():
    width = 1e-4
    bump = _bump(0.3, width)
    bump[0] += 0.9
    traj = _from_velocity([0.0, 0.37, 0.37 + width, 1.0], [[0.9], bump, [0.9]])
    t = np.linspace(0.0, 1.0, SAMPLES)
    speed = np.abs(traj(t, 1)[:, 0])
    assert np.any(speed > 1.0)  # sampling sees it
    check = check_limits(traj, Limits(max_speed=1.0))["speed"]
    assert not check.ok
    ((a, b),) = check.violations
    assert np.all((t[speed > 1.0] >= a) & (t[speed > 1.0] <= b))
    assert speed.max() <= check.peak * (1 + 1e-12)


def test_peak_exactly_at_a_break():
    # speed rises to 2 at t = 1 and falls after it
    traj = _from_velocity([0.0, 1.0, 2.0], [[0.0, 2.0], [2.0, -2.0]])
    at_limit = check_limits(traj, Limits(max_speed=2.0))["speed"]
    assert at_limit.ok and at_limit.peak == 2.0 and at_limit.peak_time == 1.0
    over = check_limits(traj, Limits(max_speed=1.9))["speed"]
    np.testing.assert_allclose(over.violations, [[0.95, 1.05]], rtol=0, atol=1e-15)


def test_a_jump_at_a_break_counts_its_one_sided_limit():
    traj = _from_velocity([0.0, 1.0, 2.0], [[2.0], [1.0]])
    check = check_limits(traj, Limits(max_speed=1.5))["speed"]
    assert check.peak == 2.0 and not check.ok
    np.testing.assert_allclose(check.violations, [[0.0, 1.0]])


def test_tilt_and_body_rate_of_a_constant_jerk_sideways_have_closed_forms():
    jerk = (
        2.0  # a_x = jerk * t, a_z = 0: tilt = atan(jerk t / g), rate = g jerk / (g^2 + jerk^2 t^2)
    )
    coef = np.zeros((1, 4, 3))
    coef[0, 3, 0] = jerk / 6.0
    traj = PiecewisePolynomial([0.0, 3.0], coef)
    limit = 0.4
    report = check_limits(traj, Limits(max_tilt=limit, max_body_rate=0.15))
    tilt = report["tilt"]
    assert tilt.peak == pytest.approx(math.atan(jerk * 3.0 / G), rel=1e-14)
    np.testing.assert_allclose(tilt.violations, [[G * math.tan(limit) / jerk, 3.0]], rtol=1e-13)
    rate = report["body_rate"]
    assert rate.peak == pytest.approx(jerk / G, rel=1e-13) and rate.peak_time == 0.0
    t_cross = math.sqrt((G * jerk / 0.15 - G**2) / jerk**2)
    np.testing.assert_allclose(rate.violations, [[0.0, t_cross]], rtol=1e-12)


def test_yaw_rate_and_missing_yaw_axis():
    traj = _random_plan(7)
    check = check_limits(traj, Limits(max_yaw_rate=1.0))["yaw_rate"]
    t = np.linspace(traj.start_time, traj.end_time, SAMPLES)
    assert check.peak == pytest.approx(np.abs(traj(t, 1)[:, 3]).max(), rel=1e-8)
    flat3 = traj.select(slice(0, 3))
    assert check_limits(flat3, Limits(max_yaw_rate=1.0))["yaw_rate"].peak == 0.0


def test_long_trajectory_agrees_with_unpruned_sampling():
    traj = _random_plan(11, n=150, scale=0.5)
    report = check_limits(traj, ALL.replace(max_speed=50.0, max_tilt=3.0, max_body_rate=100.0))
    t = np.linspace(traj.start_time, traj.end_time, SAMPLES)
    sampled = _oracle(traj, t, ALL)
    h = 2 * (t[1] - t[0])
    for name, check in report.checks.items():
        x = sampled[name]
        assert x.max() <= check.peak * (1 + 1e-12), name
        refined = _refined_max(traj, ALL, name, t[np.argmax(x)], h)
        assert check.peak == pytest.approx(refined, rel=1e-9), name


def test_vehicle_supplies_gravity_and_thrust_range():
    traj = _random_plan(2)
    report = check_limits(traj, Limits(max_speed=10.0, gravity=CRAZYFLIE_2.gravity), CRAZYFLIE_2)
    assert report["thrust"].limit == pytest.approx(
        4 * CRAZYFLIE_2.rotor_force_max / CRAZYFLIE_2.mass
    )
    assert check_limits(traj, None, CRAZYFLIE_2).checks.keys() == {"tilt", "thrust"}
    with pytest.raises(InvalidInputError, match="gravity"):
        check_limits(traj, Limits(max_speed=1.0, gravity=9.8), CRAZYFLIE_2)


def test_bad_arguments_and_free_fall_are_named():
    traj = _random_plan(0)
    with pytest.raises(InvalidInputError, match="`traj`"):
        check_limits(np.zeros(3), ALL)
    with pytest.raises(InvalidInputError, match="`limits`"):
        check_limits(traj, {"max_speed": 1.0})
    with pytest.raises(InvalidInputError, match="no limit named"):
        check_limits(traj, Limits(max_speed=1.0))["tilt"]
    coef = np.zeros((1, 3, 3))
    coef[0, 2, 2] = -G / 2  # falling freely: the thrust vanishes
    with pytest.raises(InvalidInputError, match="thrust r'' \\+ g e3 vanishes"):
        check_limits(PiecewisePolynomial([0.0, 1.0], coef), Limits(max_tilt=0.5))
    with pytest.raises(InvalidInputError, match="x, y, z"):
        check_limits(traj.select([0, 1]), Limits(max_tilt=0.5))


@pytest.mark.parametrize("excess", [1e-10, 1e-6])
def test_a_barely_exceeded_peak_is_reported_around_its_time(excess):
    # speed 1 + 4 tau (1 - tau): peak 2 at tau = 0.5
    traj = _from_velocity([0.0, 1.0], [[1.0, 4.0, -4.0]])
    check = check_limits(traj, Limits(max_speed=2.0 / (1 + excess)))["speed"]
    assert not check.ok and check.peak_time == pytest.approx(0.5, abs=1e-12)
    ((a, b),) = check.violations
    half = math.sqrt(2.0 * excess / (1 + excess)) / 2  # exact half-width of the interval
    assert a <= 0.5 <= b
    assert b - a == pytest.approx(2 * half, rel=1e-3)
    within = check_limits(traj, Limits(max_speed=2.0 * (1 + 1e-13)))["speed"]
    assert within.ok and within.violations.shape == (0, 2)
