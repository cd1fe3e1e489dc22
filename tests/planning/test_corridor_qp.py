"""The reduced corridor QP: exact control-point rows, and rounds against one solve of all rows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from scipy.interpolate import BPoly, PPoly

from quadtraj import Box, plan_in_corridors
from quadtraj.planning import corridor_qp

pytest.importorskip("clarabel", reason="corridor planning needs the qp extra (clarabel)")


def _hermite_polynomial(r: int, h: np.ndarray) -> Polynomial:
    """The degree 2r-1 polynomial in s whose derivatives 0..r-1 at s = 0, 1 are h."""
    n = 2 * r
    rows = [
        [math.perm(j, k) * s ** (j - k) if j >= k else 0.0 for j in range(n)]
        for s in (0.0, 1.0)
        for k in range(r)
    ]
    return Polynomial(np.linalg.solve(np.array(rows), h))


def _bernstein_on(p: Polynomial, a: float, b: float, degree: int) -> np.ndarray:
    """scipy's Bernstein coefficients of p on [a, b] (degree fixed by padding)."""
    local = np.zeros(degree + 1)
    coef = p(Polynomial([a, 1.0])).coef  # in tau = s - a, ascending
    local[: coef.size] = coef
    return BPoly.from_power_basis(PPoly(local[::-1, None], [a, b])).c[:, 0]


@pytest.mark.parametrize(
    ("r", "k", "parts"), [(2, 0, 1), (3, 1, 2), (4, 0, 2), (4, 2, 3), (5, 1, 4)]
)
def test_control_point_rows_are_scipy_s_bernstein_coefficients(r, k, parts):
    rng = np.random.default_rng(100 * r + 10 * k + parts)
    rows = corridor_qp.control_point_rows(r, k, parts)
    n = 2 * r - 1
    assert rows.shape == (parts * (n + 1 - k), 2 * r)
    cuts = np.linspace(0.0, 1.0, parts + 1)
    for _ in range(3):
        h = rng.normal(size=2 * r)
        p = _hermite_polynomial(r, h).deriv(k)
        want = np.concatenate([_bernstein_on(p, cuts[i], cuts[i + 1], n - k) for i in range(parts)])
        np.testing.assert_allclose(rows @ h, want, atol=1e-10 * max(1.0, np.abs(want).max()))
    # the first and last control points depend on one end's data only: exact zeros
    assert np.all(rows[0, r:] == 0.0) and np.all(rows[-1, :r] == 0.0)


def _walk(m: int, seed: int):
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(m, 3))
    steps *= rng.uniform(0.5, 1.5, (m, 1)) / np.linalg.norm(steps, axis=1, keepdims=True)
    pts = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    times = np.r_[0.0, np.cumsum(np.linalg.norm(steps, axis=1))]
    boxes = [
        Box(np.minimum(pts[i], pts[i + 1]) - 0.05, np.maximum(pts[i], pts[i + 1]) + 0.05)
        for i in range(m)
    ]
    return pts, times, boxes


def test_rounds_reach_the_optimum_of_all_rows_at_once(monkeypatch):
    pts, times, boxes = _walk(12, 7)
    res = plan_in_corridors(pts, times, corridors=boxes, velocity_box=[2.0, 2.0, 2.0])
    assert res.rounds >= 2  # rows were added after the first solve
    samples = np.linspace(times[0], times[-1], 100_000)
    v = res.trajectory(samples, 1)
    assert np.abs(v).max() <= 2.0 * (1 + 1e-9)
    monkeypatch.setattr(corridor_qp, "MAX_ROUNDS", 0)  # every row in one solve
    whole = plan_in_corridors(pts, times, corridors=boxes, velocity_box=[2.0, 2.0, 2.0])
    assert whole.rounds == 1
    assert res.cost == pytest.approx(whole.cost, rel=1e-8)
    assert set(res.active) == set(whole.active)
    np.testing.assert_allclose(
        res.trajectory(samples), whole.trajectory(samples), atol=1e-6 * np.abs(pts).max()
    )
