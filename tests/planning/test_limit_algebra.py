"""The batched polynomial algebra and the segment tables of the limit checks, against NumPy."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from quadtraj import PiecewisePolynomial
from quadtraj.planning.limit_algebra import (
    bernstein_range,
    poly_cross,
    poly_dot,
    poly_mul,
    poly_values,
)
from quadtraj.planning.limit_tables import SegmentTables


def _rng():
    return np.random.default_rng(7)


def test_products_sums_and_cross_products_match_numpy():
    rng = _rng()
    a, b = rng.normal(size=(5, 4)), rng.normal(size=(5, 7))
    np.testing.assert_allclose(
        poly_mul(a, b), [npoly.polymul(a[i], b[i]) for i in range(5)], rtol=1e-14, atol=1e-14
    )
    x, y = rng.normal(size=(6, 5, 3)), rng.normal(size=(6, 3, 3))
    dot = [sum(npoly.polymul(x[i, :, d], y[i, :, d]) for d in range(3)) for i in range(6)]
    np.testing.assert_allclose(poly_dot(x, y), dot, rtol=1e-13, atol=1e-13)
    # the cross product's values are the cross products of the values
    s = rng.uniform(0, 1, (6, 9))
    at = np.cross(poly_values(x, s), poly_values(y, s))
    np.testing.assert_allclose(poly_values(poly_cross(x, y), s), at, rtol=1e-12, atol=1e-12)
    # non-contiguous views (one axis of a stack) are accepted
    np.testing.assert_allclose(
        poly_mul(x[:, :, 2], y[:, :, 1]),
        [npoly.polymul(x[i, :, 2], y[i, :, 1]) for i in range(6)],
        rtol=1e-14,
        atol=1e-14,
    )


def test_values_match_numpy_and_keep_the_shapes():
    rng = _rng()
    c = rng.normal(size=(4, 6, 2))
    s = rng.uniform(-1, 2, (4, 5))
    ref = np.stack([npoly.polyval(s[i], c[i]).T for i in range(4)])  # (4, 5, 2)
    np.testing.assert_allclose(poly_values(c, s), ref, rtol=1e-13)
    flat = rng.normal(size=(3, 4))
    t = rng.uniform(0, 1, (3, 2))
    np.testing.assert_allclose(
        poly_values(flat, t), [npoly.polyval(t[i], flat[i]) for i in range(3)], rtol=1e-13
    )
    assert poly_values(np.zeros((0, 3, 3)), np.zeros((0, 2))).shape == (0, 2, 3)


def test_bernstein_range_encloses_dense_values():
    rng = _rng()
    p = rng.normal(size=(20, 9))
    lo, hi = bernstein_range(p)
    grid = np.linspace(0.0, 1.0, 2001)
    values = np.stack([npoly.polyval(grid, p[i]) for i in range(20)])
    assert np.all(lo <= values.min(axis=1) + 1e-12) and np.all(values.max(axis=1) <= hi + 1e-12)


@pytest.mark.parametrize("degree, dim", [(7, 4), (5, 3), (2, 3), (0, 2)])
def test_segment_tables_are_the_derivatives_in_normalised_time(degree, dim):
    rng = _rng()
    m = 5
    breaks = np.cumsum(np.r_[0.0, rng.uniform(0.3, 2.0, m)])
    traj = PiecewisePolynomial(breaks, rng.normal(size=(m, degree + 1, dim)))
    tables = SegmentTables.from_trajectory(traj, 9.81)
    s = rng.uniform(0, 1, (m, 7))
    t = breaks[:-1, None] + s * np.diff(breaks)[:, None]
    axes = min(3, dim)
    for k in (1, 2, 3):
        expected = traj(t.ravel(), derivative=k)[:, :axes].reshape(m, 7, axes)
        np.testing.assert_allclose(tables.values(k, s), expected, rtol=1e-11, atol=1e-11)
    yaw = traj(t.ravel(), derivative=1)[:, 3].reshape(m, 7) if dim >= 4 else np.zeros((m, 7))
    np.testing.assert_allclose(tables.yaw_values(s), yaw, rtol=1e-11, atol=1e-11)
    # a table taken on some segments holds those segments' rows (products included)
    sub = tables.take(np.array([3, 1]))
    np.testing.assert_array_equal(sub.derivative(2), tables.derivative(2)[[3, 1]])
    if dim >= 3:
        thrust = tables.product("P")  # |r'' + g e3|^2 in s
        np.testing.assert_array_equal(sub.product("P"), thrust[[3, 1]])
        a = traj(t.ravel(), derivative=2)[:, :3].reshape(m, 7, 3) + np.array([0.0, 0.0, 9.81])
        np.testing.assert_allclose(
            poly_values(thrust, s), (a * a).sum(axis=2), rtol=1e-11, atol=1e-11
        )
