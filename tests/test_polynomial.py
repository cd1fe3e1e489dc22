"""Tests of the PiecewisePolynomial value type against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.interpolate import PPoly

from quadtraj import InvalidInputError, PiecewisePolynomial, plan


def random_traj(seed=0, M=3, degree=5, D=2, t0=0.5):
    rng = np.random.default_rng(seed)
    durations = rng.uniform(0.3, 2.0, M)
    breaks = t0 + np.concatenate([[0.0], np.cumsum(durations)])
    return PiecewisePolynomial(breaks, rng.normal(size=(M, degree + 1, D)))


def direct_eval(traj, t, k=0):
    """Evaluate with numpy's polyval on the right segment: an independent path."""
    b = traj.breaks
    i = min(np.searchsorted(b, t, side="right") - 1, traj.num_segments - 1)
    out = []
    for d in range(traj.dimension):
        p = np.polynomial.Polynomial(traj.coefficients[i, :, d]).deriv(k)
        out.append(p(t - b[i]))
    return np.array(out)


def test_evaluation_matches_polyval_and_shapes():
    traj = random_traj()
    ts = np.linspace(traj.start_time, traj.end_time, 37)
    for k in range(4):
        got = traj(ts, derivative=k)
        want = np.array([direct_eval(traj, t, k) for t in ts])
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert traj(1.0).shape == (2,)
    assert traj(np.ones((4, 5))).shape == (4, 5, 2)
    assert traj([]).shape == (0, 2)


def test_break_uses_right_segment_and_last_point_is_closed():
    coef = np.zeros((2, 1, 1))
    coef[0, 0, 0] = 1.0
    coef[1, 0, 0] = 2.0
    traj = PiecewisePolynomial([0.0, 1.0, 2.0], coef)
    assert traj(1.0)[0] == 2.0
    assert traj(np.nextafter(1.0, 0.0))[0] == 1.0
    assert traj(2.0)[0] == 2.0
    np.testing.assert_array_equal(traj.segment_index([0.0, 0.5, 1.0, 2.0]), [0, 0, 1, 1])


def test_outside_policies():
    traj = random_traj(M=2)
    t_after = traj.end_time + 1.0
    t_before = traj.start_time - 0.5
    with pytest.raises(InvalidInputError, match=r"`t`=.* is outside the trajectory's time range"):
        traj(t_after)
    held = traj.with_outside("hold")
    np.testing.assert_allclose(held(t_after), traj(traj.end_time))
    np.testing.assert_allclose(held(t_before), traj(traj.start_time))
    np.testing.assert_array_equal(held([t_before, t_after], derivative=1), np.zeros((2, 2)))
    ext = traj(t_after, outside="extrapolate")
    last = traj.coefficients[-1]
    tau = t_after - traj.breaks[-2]
    np.testing.assert_allclose(ext, sum(last[j] * tau**j for j in range(last.shape[0])))
    with pytest.raises(InvalidInputError, match="`outside` must be one of"):
        traj.with_outside("clip")


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(0, 3))
def test_derivative_matches_finite_differences(seed, k):
    traj = random_traj(seed=seed, degree=7)
    rng = np.random.default_rng(seed)
    i = rng.integers(traj.num_segments)
    t = traj.breaks[i] + rng.uniform(0.2, 0.8) * traj.durations[i]
    h = 1e-5
    fd = (traj(t + h, k) - traj(t - h, k)) / (2 * h)
    np.testing.assert_allclose(traj(t, k + 1), fd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(traj.derivative(k + 1)(t), traj(t, k + 1), rtol=1e-13)


def test_cost_matches_quadrature():
    traj = random_traj(degree=7, D=3)
    for order in (0, 2, 4):
        want = 0.0
        for i in range(traj.num_segments):
            for d in range(3):
                f = lambda t, d=d, k=order: traj(t, k)[d] ** 2  # noqa: E731
                want += quad(f, traj.breaks[i], traj.breaks[i + 1], epsabs=0, epsrel=1e-12)[0]
        assert traj.cost(order) == pytest.approx(want, rel=1e-9)


def test_ppoly_round_trip_and_agreement():
    traj = random_traj(D=3)
    pp = traj.to_ppoly()
    ts = np.linspace(traj.start_time, traj.end_time, 41)
    np.testing.assert_allclose(pp(ts), traj(ts), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(pp.derivative(2)(ts), traj(ts, 2), rtol=1e-11, atol=1e-11)
    back = PiecewisePolynomial.from_ppoly(pp)
    np.testing.assert_array_equal(back.coefficients, traj.coefficients)
    np.testing.assert_array_equal(back.breaks, traj.breaks)
    one = PiecewisePolynomial.from_ppoly(PPoly(np.array([[1.0, 2.0]]).T, [0.0, 1.0]))
    assert one.dimension == 1 and one(0.5)[0] == pytest.approx(2.5)
    np.testing.assert_allclose(traj.to_ppoly(axis=1)(ts), traj(ts)[:, 1], rtol=1e-12)


def test_time_operations():
    traj = random_traj(D=2)
    ts = np.linspace(traj.start_time, traj.end_time, 23)
    shifted = traj.shift(2.5)
    np.testing.assert_allclose(shifted(ts + 2.5), traj(ts), rtol=1e-12, atol=1e-12)
    slow = traj.scale_time(2.0)
    t0 = traj.start_time
    s2 = t0 + 2.0 * (ts - t0)
    np.testing.assert_allclose(slow(s2), traj(ts), rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(slow(s2, 1), traj(ts, 1) / 2.0, rtol=1e-10, atol=1e-10)
    a, z = traj.breaks[0] + 0.3, traj.breaks[2] + 0.1
    part = traj.slice(a, z)
    tp = np.linspace(a, z, 31)
    np.testing.assert_allclose(part(tp), traj(tp), rtol=1e-10, atol=1e-10)
    assert part.start_time == a and part.end_time == z
    first = traj.slice(traj.start_time, traj.breaks[1])
    rest = traj.slice(traj.breaks[1], traj.end_time)
    joined = PiecewisePolynomial.concatenate([first, rest])
    np.testing.assert_allclose(joined(ts), traj(ts), rtol=1e-12, atol=1e-12)
    low = PiecewisePolynomial([traj.end_time, traj.end_time + 1], np.ones((1, 2, 2)))
    mixed = PiecewisePolynomial.concatenate([traj, low])
    assert mixed.degree == traj.degree and mixed.num_segments == traj.num_segments + 1
    assert mixed(traj.end_time + 0.5)[0] == pytest.approx(1.5)


def test_time_operation_errors():
    traj = random_traj()
    with pytest.raises(InvalidInputError, match="`factor` must be a positive"):
        traj.scale_time(0.0)
    with pytest.raises(InvalidInputError, match="t_start < t_end"):
        traj.slice(traj.end_time, traj.start_time)
    other = random_traj(t0=traj.end_time + 1.0)
    with pytest.raises(InvalidInputError, match=r"`trajectories\[1\]` starts at .* shift it first"):
        PiecewisePolynomial.concatenate([traj, other])
    with pytest.raises(InvalidInputError, match="share one dimension"):
        PiecewisePolynomial.concatenate([traj, random_traj(D=3, t0=traj.end_time)])


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(0, 2))
def test_extrema_and_norm_match_dense_sampling(seed, k):
    rng = np.random.default_rng(seed)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, 4))])
    traj = plan(rng.normal(size=(5, 3)), times, "snap", start="free").trajectory
    ts = np.linspace(traj.start_time, traj.end_time, 200_001)
    vals = traj(ts, k)
    ext = traj.extrema(k)
    # the exact extremes bound every sample and are approached by the dense samples
    assert np.all(ext.maximum >= vals.max(axis=0) - 1e-9 * (1 + np.abs(vals).max()))
    assert np.all(ext.minimum <= vals.min(axis=0) + 1e-9 * (1 + np.abs(vals).max()))
    scale = np.abs(vals).max(axis=0) + 1
    np.testing.assert_allclose(ext.maximum, vals.max(axis=0), atol=1e-6 * scale.max())
    np.testing.assert_allclose(ext.minimum, vals.min(axis=0), atol=1e-6 * scale.max())
    np.testing.assert_allclose(traj(ext.argmax, k)[np.arange(3), np.arange(3)], ext.maximum)
    norm = traj.max_norm(k)
    sampled = np.linalg.norm(vals, axis=1).max()
    assert norm.value >= sampled - 1e-9 * (1 + sampled)
    assert norm.value == pytest.approx(sampled, rel=1e-6)
    assert np.linalg.norm(traj(norm.time, k)) == pytest.approx(norm.value, rel=1e-12)


def test_extrema_of_a_discontinuous_trajectory_bound_one_sided_limits():
    traj = random_traj(seed=0, degree=7, D=3)
    ts = np.linspace(traj.start_time, traj.end_time, 200_001)
    vals = traj(ts)
    ext = traj.extrema(0)
    np.testing.assert_allclose(ext.maximum, vals.max(axis=0), rtol=1e-4)
    np.testing.assert_allclose(ext.minimum, vals.min(axis=0), rtol=1e-4)


def test_immutability_and_copies():
    breaks = np.array([0.0, 1.0])
    coef = np.ones((1, 2, 1))
    traj = PiecewisePolynomial(breaks, coef)
    coef[0, 0, 0] = 5.0
    assert traj(0.0)[0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        traj.coefficients[0, 0, 0] = 3.0
    with pytest.raises(ValueError, match="read-only"):
        traj.breaks[0] = 3.0


@pytest.mark.parametrize(
    ("breaks", "coef", "match"),
    [
        ([0.0], np.ones((0, 2, 1)), "at least 2 times"),
        (
            [0.0, 1.0, 1.0],
            np.ones((2, 2, 1)),
            r"strictly increasing; breaks\[2\]=1.0 <= breaks\[1\]=1.0",
        ),
        ([0.0, np.nan], np.ones((1, 2, 1)), r"`breaks` must be finite; breaks\[1\]=nan"),
        ([0.0, 1.0], np.ones((2, 2, 1)), "one row per segment"),
        ([0.0, 1.0], np.ones((1, 2)), "3 dimension"),
        ([0.0, 1.0], np.full((1, 2, 1), np.inf), r"coefficients\[0, 0, 0\]=inf"),
    ],
)
def test_invalid_construction(breaks, coef, match):
    with pytest.raises(InvalidInputError, match=match):
        PiecewisePolynomial(breaks, coef)


def test_invalid_evaluation():
    traj = random_traj()
    with pytest.raises(InvalidInputError, match="`derivative` must be a non-negative integer"):
        traj(1.0, derivative=-1)
    with pytest.raises(InvalidInputError, match="`t` must be finite"):
        traj([1.0, np.nan])


def test_per_segment_extrema_match_dense_sampling():
    rng = np.random.default_rng(8)
    times = np.array([0.0, 1.0, 2.5, 3.0])
    traj = plan(rng.normal(size=(4, 2)), times, "snap").trajectory
    ext = traj.extrema(1, per_segment=True)
    assert ext.maximum.shape == (3, 2)
    for i in range(3):
        ts = np.linspace(times[i], times[i + 1], 20_001)
        vals = traj(ts, 1)
        np.testing.assert_allclose(ext.maximum[i], vals.max(axis=0), rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(ext.minimum[i], vals.min(axis=0), rtol=1e-7, atol=1e-9)
        assert np.all((ext.argmax[i] >= times[i]) & (ext.argmax[i] <= times[i + 1]))


def test_real_roots_on_the_unit_interval_against_numpy():
    from quadtraj.roots import real_roots_unit_interval

    rng = np.random.default_rng(3)
    coef = rng.normal(size=(200, 6))
    coef[:20, 4:] = 0.0  # lower effective degree
    coef[20:25] = 0.0  # the zero polynomial has no roots to report
    coef[25] = np.polynomial.polynomial.polyfromroots([0.3, 0.3, 0.7, 2.0, -1.0])  # a double root
    got = real_roots_unit_interval(coef)
    for row, roots in zip(coef, got, strict=True):
        found = np.sort(roots[~np.isnan(roots)])
        if not np.any(row):
            assert found.size == 0
            continue
        want = np.polynomial.polynomial.polyroots(np.trim_zeros(row, "b"))
        want = np.sort(want.real[(np.abs(want.imag) < 1e-7) & (want.real >= 0) & (want.real <= 1)])
        np.testing.assert_allclose(found, want, atol=1e-6)


def test_select_and_from_ppoly_errors():
    traj = random_traj(D=3)
    assert traj.select([0, 2]).dimension == 2
    with pytest.raises(InvalidInputError, match="`axes` must index the trajectory's 3 axes"):
        traj.select(5)
    with pytest.raises(InvalidInputError, match="`axes` selects no axis"):
        traj.select(slice(3, 3))
    with pytest.raises(InvalidInputError, match=r"`ppoly` must be a scipy\.interpolate\.PPoly"):
        PiecewisePolynomial.from_ppoly([1, 2, 3])


@pytest.mark.parametrize("k", [8, 9, 2**31, 2**63, np.int64(2**62)])
def test_derivatives_above_the_degree_are_zero_at_any_order(k):
    # the compiled loop takes a C int; orders beyond it used to fail with a TypeError
    traj = PiecewisePolynomial([0.0, 1.0, 2.0], np.ones((2, 8, 2)))  # degree 7
    out = traj([0.0, 0.5, 2.0], derivative=k)
    assert out.shape == (3, 2) and np.array_equal(out, np.zeros((3, 2)))
    assert not np.array_equal(traj([0.5], derivative=7), np.zeros((1, 2)))  # degree 7 itself
