"""Hoops: validation, exact plane crossings against dense sampling, ordered passage."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.planning.hoops import Hoop, check_hoops, plane_crossings
from quadtraj.planning.plan import plan
from quadtraj.polynomial import PiecewisePolynomial


def _poly(segments, breaks) -> PiecewisePolynomial:
    """Segments given as lists of ascending coefficients per axis: [[x...], [y...], [z...]]."""
    width = max(len(c) for segment in segments for c in segment)
    coef = np.zeros((len(segments), width, 3))
    for i, segment in enumerate(segments):
        for d, c in enumerate(segment):
            coef[i, : len(c), d] = c
    return PiecewisePolynomial(breaks, coef)


def test_hoop_normalises_and_is_immutable():
    hoop = Hoop([1.0, 2.0, 3.0], [0.0, 3.0, 4.0], 0.5)
    np.testing.assert_allclose(hoop.normal, [0.0, 0.6, 0.8])
    basis = hoop.basis
    np.testing.assert_allclose(basis @ basis.T, np.eye(2), atol=1e-15)
    np.testing.assert_allclose(basis @ hoop.normal, 0.0, atol=1e-15)
    np.testing.assert_allclose(hoop.point([0.3, -0.4]) - hoop.center, [0.3, -0.4] @ basis)
    assert hoop.offset(hoop.point([0.3, -0.4])) == pytest.approx(0.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        hoop.radius = 1.0
    with pytest.raises(ValueError, match="read-only"):
        hoop.center[0] = 0.0


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([0, 0, 0], [0, 0, 0], 0.5), r"`normal` must be a non-zero vector; got \[0.0, 0.0, 0.0\]"),
        (([0, 0, 0], [0, 0, 1], 0.0), "`radius` must be a positive finite number; got 0.0"),
        (([0, 0, 0], [0, 0, 1], -1.0), "`radius` must be a positive"),
        (([0, 0, 0], [0, 0, 1], float("nan")), "`radius` must be a positive"),
        (([0, 0], [0, 0, 1], 1.0), r"`center` must have shape \(3,?\); got \(2,\)"),
        (([0, 0, 0], [0, np.inf, 1], 1.0), "`normal` must be finite"),
    ],
)
def test_bad_hoop_raises(args, match):
    with pytest.raises(InvalidInputError, match=match):
        Hoop(*args)


def _sampled_crossings(traj, hoop, n=200001):
    t = np.linspace(traj.start_time, traj.end_time, n)
    s = hoop.signed_distance(traj(t))
    i = np.nonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)[0]
    # linear interpolation inside each bracketing interval
    return t[i] - s[i] * (t[i + 1] - t[i]) / (s[i + 1] - s[i]), t[1] - t[0]


@pytest.mark.parametrize("seed", range(6))
def test_crossings_agree_with_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(6, 3))
    times = np.r_[0.0, np.cumsum(rng.uniform(0.5, 1.5, size=5))]
    traj = plan(w, times).trajectory
    hoop = Hoop(w[rng.integers(1, 5)] + 0.1 * rng.normal(size=3), rng.normal(size=3), 0.7)
    exact = plane_crossings(traj, hoop, vehicle_radius=0.05)
    sampled, dt = _sampled_crossings(traj, hoop)
    assert len(exact) == sampled.size >= 1
    for c, ts in zip(exact, sampled, strict=True):
        assert c.time == pytest.approx(ts, abs=dt)
        assert abs(hoop.signed_distance(traj(c.time))) < 1e-10
        np.testing.assert_allclose(c.point, traj(c.time), atol=1e-14)
        assert c.offset == pytest.approx(hoop.offset(traj(c.time)), abs=1e-12)
        assert c.margin == pytest.approx(0.7 - c.offset - 0.05, abs=1e-12)
        v = traj(c.time, 1) @ hoop.normal
        assert c.direction == int(np.sign(v))
    assert [c.time for c in exact] == sorted(c.time for c in exact)


def test_touching_is_not_crossing_and_odd_roots_are():
    plane = Hoop([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 1.0)
    touch = _poly([[[0.0, 1.0], [0.0], [1.0, -2.0, 1.0]]], [0.0, 2.0])  # z = (t - 1)^2
    assert plane_crossings(touch, plane) == ()
    cubic = _poly([[[0.0, 1.0], [0.0], [-1.0, 3.0, -3.0, 1.0]]], [0.0, 2.0])  # z = (t - 1)^3
    (c,) = plane_crossings(cubic, plane)
    assert c.time == pytest.approx(1.0, abs=1e-5) and c.direction == 1
    assert c.offset == pytest.approx(1.0, abs=1e-5)


def test_crossing_at_a_break_is_counted_once_and_the_ends_do_not_count():
    plane = Hoop([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.0)
    line = _poly([[[0.0, 1.0], [0.0], [0.0]], [[1.0, 1.0], [0.0], [0.0]]], [0.0, 1.0, 2.0])
    (c,) = plane_crossings(line, plane)
    assert c.time == pytest.approx(1.0, abs=1e-12)
    start_in_plane = Hoop([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.0)
    assert plane_crossings(line, start_in_plane) == ()


def _two_hoop_course():
    w = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.5, 0.0], [3.0, 0.5, 0.0]])
    traj = plan(w, [0.0, 1.0, 2.0, 3.0]).trajectory
    a = Hoop([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.3)
    b = Hoop([2.0, 0.5, 0.0], [1.0, 0.0, 0.0], 0.3)
    return traj, a, b


def test_check_hoops_requires_the_order():
    traj, a, b = _two_hoop_course()
    good = check_hoops(traj, [a, b])
    assert good.passed and good.times[0] < good.times[1]
    np.testing.assert_allclose(good.times, [1.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(good.margins, [0.3, 0.3], atol=1e-9)
    backwards = check_hoops(traj, [b, a])
    assert not backwards.passed
    assert backwards.passages[0].passed and not backwards.passages[1].passed
    assert backwards.passages[1].best_margin == -np.inf and np.isnan(backwards.times[1])


def test_check_hoops_needs_a_sequence_of_hoops():
    traj = _two_hoop_course()[0]
    with pytest.raises(InvalidInputError, match="`hoops` must be a sequence of Hoop; got NoneType"):
        check_hoops(traj, None)
    with pytest.raises(InvalidInputError, match="at least one Hoop"):
        check_hoops(traj, [])


def test_vehicle_radius_and_a_crossing_outside_the_disc():
    traj, a, _ = _two_hoop_course()
    np.testing.assert_allclose(check_hoops(traj, [a], vehicle_radius=0.1).margins, [0.2])
    assert not check_hoops(traj, [a], vehicle_radius=0.31).passed
    # the plane x = 1 crossed 0.5 m off a small hoop: a miss whose best margin says by how much
    off = Hoop([1.0, 0.5, 0.0], [1.0, 0.0, 0.0], 0.2)
    miss = check_hoops(traj, [off])
    assert not miss.passed and miss.passages[0].best_margin == pytest.approx(-0.3, abs=1e-9)


def test_position_axes_are_selected():
    traj, a, _ = _two_hoop_course()
    yaw = PiecewisePolynomial(
        traj.breaks,
        np.concatenate(
            [np.zeros((traj.num_segments, traj.degree + 1, 1)), traj.coefficients], axis=2
        ),
    )
    assert check_hoops(yaw, [a], axes=[1, 2, 3]).passed
    with pytest.raises(InvalidInputError, match="3 position axes"):
        plane_crossings(traj.select([0, 1]), a, axes=slice(0, 3))
    with pytest.raises(
        InvalidInputError, match=r"`axes` must index the trajectory's 3 axes; got \[1, 2, 3\]"
    ):
        plane_crossings(traj, a, axes=[1, 2, 3])
    with pytest.raises(InvalidInputError, match="at least one Hoop"):
        check_hoops(traj, [])
    with pytest.raises(InvalidInputError, match="`vehicle_radius` must be >= 0"):
        plane_crossings(traj, a, vehicle_radius=-0.1)


def test_plot_course_draws_circles_with_equal_axes():
    pytest.importorskip("matplotlib")
    from quadtraj.plotting.hoops import hoop_circle, plot_course

    traj, a, b = _two_hoop_course()
    rim = hoop_circle(b, 50)
    np.testing.assert_allclose(np.linalg.norm(rim - b.center, axis=1), b.radius, rtol=1e-12)
    np.testing.assert_allclose((rim - b.center) @ b.normal, 0.0, atol=1e-12)
    ax = plot_course(traj, [a, b], labels=["course"])
    spans = [np.diff(lim)[0] for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    np.testing.assert_allclose(spans, spans[0])
    assert len(ax.lines) == 3
    import matplotlib.pyplot as plt

    plt.close(ax.figure)


@pytest.mark.parametrize("seed", range(5))
def test_crossing_exactly_at_a_node_is_found_once(seed):
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(5, 3))
    traj = plan(w, [0.0, 1.0, 2.0, 3.0, 4.0]).trajectory
    hoop = Hoop(w[2], traj(2.0, 1) + 0.3 * rng.normal(size=3), 0.5)  # plane through node 2
    near = [c for c in plane_crossings(traj, hoop) if abs(c.time - 2.0) < 1e-3]
    assert len(near) == 1
    assert near[0].time == pytest.approx(2.0, abs=1e-9)
    assert near[0].offset == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    "normal", [[0.0, 5e-324, 5e-324], [1e-310, 0.0, 3e-310], [1e300, 1e300, 0.0], [0, 0, 2]]
)
def test_the_normal_is_a_unit_vector_at_any_scale(normal):
    # a subnormal normal's scaled norm used to round (5e-324 * sqrt(2) = 5e-324): |n| = 1.41
    n = Hoop([0.0, 0.0, 0.0], normal, 1.0).normal
    assert np.linalg.norm(n) == pytest.approx(1.0, rel=1e-15)
    direction = np.asarray(normal, dtype=float) / np.abs(normal).max()
    np.testing.assert_allclose(n, direction / np.linalg.norm(direction), rtol=1e-15)
