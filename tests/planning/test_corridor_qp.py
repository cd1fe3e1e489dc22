"""The reduced corridor QP: exact control-point rows, and rounds against one solve of all rows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from scipy.interpolate import BPoly, PPoly

from quadtraj import Box, plan_in_corridors
from quadtraj.planning import corridor_qp, corridor_rows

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
    rows = corridor_rows.control_point_rows(r, k, parts)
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


def _captured(monkeypatch, *args, **kwargs):
    """The reduced QP that ``plan_in_corridors(*args, **kwargs)`` builds, and its result."""
    from quadtraj.planning import corridors

    seen = []

    def keep(*a):
        seen.append(corridor_qp.reduce(*a))
        return seen[-1]

    monkeypatch.setattr(corridors, "reduce", keep)
    res = plan_in_corridors(*args, **kwargs)
    return seen[0], res


@pytest.mark.parametrize("with_hoop", [False, True])
def test_rows_are_the_control_points_of_the_trajectory(monkeypatch, with_hoop):
    """Every row, evaluated dense (all rows) and sparse (any subset), is the face's normal
    times scipy's Bernstein coefficient of the segment's polynomial, at a point off the
    optimum; the hoop case maps its node's position through the in-plane coordinates."""
    from quadtraj import Hoop

    pts, times, boxes = _walk(8, 3)
    hoops = None
    if with_hoop:
        boxes[3] = boxes[4] = None
        hoops = {4: (Hoop(pts[4], pts[5] - pts[3], 0.3), 0.05)}
    parts = 2
    qp, _ = _captured(
        monkeypatch,
        pts,
        times,
        corridors=boxes,
        velocity_box=[2.0, 2.0, 2.0],
        subdivisions=parts,
        hoop_nodes=hoops,
    )
    rng = np.random.default_rng(5)
    y = (qp.free if qp.free is not None else 0.0) + rng.normal(scale=0.3, size=qp.q.size)
    dur = np.diff(times)
    coef = corridor_qp.coefficients(qp, y, dur)  # (M, 2r, 3), local time
    dense = qp.b_nd - corridor_qp.slack(qp, y)
    r = qp.nodes.order
    checked = 0
    for block, start in zip(qp.rows.blocks, qp.rows.starts, strict=True):
        npts = block.cp.shape[0]
        k = 2 * r - npts // parts  # the derivative the block bounds (points per part: 2r - k)
        for f in range(block.faces.shape[0]):
            seg = int(block.segments[f])
            cuts = np.linspace(0.0, dur[seg], parts + 1)
            want = np.zeros(npts)
            if npts == 1:  # a hoop's face on its node's position (the segment's start)
                want[0] = block.faces[f] @ coef[seg, 0]
            for d in range(3 if npts > 1 else 0):
                p = Polynomial(coef[seg, :, d]).deriv(k)
                b = [_bernstein_on(p, cuts[i], cuts[i + 1], 2 * r - 1 - k) for i in range(parts)]
                want += block.faces[f, d] * np.concatenate(b)
            got = dense[start + f * npts : start + (f + 1) * npts]
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
            checked += 1
    assert checked == sum(b.faces.shape[0] for b in qp.rows.blocks)
    assert len(qp.rows.blocks) == (3 if with_hoop else 2)
    ids = np.sort(rng.choice(qp.num_rows, 300, replace=False))
    sparse = corridor_qp.row_matrix(qp, ids) @ y + qp.fixed[ids]
    np.testing.assert_allclose(sparse, dense[ids], rtol=1e-12, atol=1e-9)


def test_the_cost_from_the_cached_pattern_is_the_mapped_product():
    """P summed into the per-size layout equals ``G^T P_nd G`` for every end condition."""
    pts, times, _ = _walk(6, 11)
    dur = np.diff(times)
    for start in ("rest", "free"):
        for end in ("rest", "free"):
            nodes = corridor_qp.node_map(pts, dur, 4, start, end, {})
            cost_nd, P = corridor_qp._cost_and_map(nodes, dur)
            want = (nodes.G.T @ cost_nd @ nodes.G).toarray()
            np.testing.assert_allclose(P.toarray(), want, rtol=1e-13, atol=1e-12 * abs(want).max())
            assert P.has_sorted_indices


def test_elimination_is_the_dense_schur_complement(monkeypatch):
    from quadtraj.planning import corridor_elimination

    pts, times, boxes = _walk(12, 7)
    qp, _ = _captured(monkeypatch, pts, times, corridors=boxes, velocity_box=[2.0, 2.0, 2.0])
    rng = np.random.default_rng(2)
    used = rng.random(qp.q.size) < 0.4
    elim = corridor_elimination.eliminate(qp.P, used)
    assert elim is not None
    p = qp.P.toarray()
    c, u = np.flatnonzero(used), np.flatnonzero(~used)
    want = p[np.ix_(c, c)] - p[np.ix_(c, u)] @ np.linalg.solve(p[np.ix_(u, u)], p[np.ix_(u, c)])
    got = elim.schur_upper.toarray()
    got = got + np.triu(got, 1).T
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-10 * abs(want).max())
    g, x = rng.normal(size=qp.q.size), rng.normal(size=c.size)
    step = elim.full(x, g)
    np.testing.assert_array_equal(step[c], x)
    # the eliminated part minimises the cost for the kept part: its gradient rows vanish
    np.testing.assert_allclose((p @ step + g)[u], 0.0, atol=1e-9 * abs(g).max())
    reduced = g[c] - p[np.ix_(c, u)] @ np.linalg.solve(p[np.ix_(u, u)], g[u])
    np.testing.assert_allclose(elim.gradient(g), reduced, rtol=1e-9, atol=1e-10 * abs(g).max())


def test_eliminated_rounds_are_the_solves_without_elimination(monkeypatch):
    """The same optimum, active set and trajectory when clarabel sees every unknown."""
    pts, times, boxes = _walk(12, 7)
    kept = []
    eliminate = corridor_qp.eliminate

    def counted(P, used):
        kept.append((int(used.sum()), used.size))
        return eliminate(P, used)

    monkeypatch.setattr(corridor_qp, "eliminate", counted)
    res = plan_in_corridors(pts, times, corridors=boxes, velocity_box=[2.0, 2.0, 2.0])
    assert kept and all(k < n for k, n in kept)  # some unknowns were minimised out
    monkeypatch.setattr(corridor_qp, "eliminate", lambda P, used: None)
    whole = plan_in_corridors(pts, times, corridors=boxes, velocity_box=[2.0, 2.0, 2.0])
    assert res.cost == pytest.approx(whole.cost, rel=1e-9)
    assert set(res.active) == set(whole.active)
    assert res.kkt_residual < 1e-8 and whole.kkt_residual < 1e-8
    samples = np.linspace(times[0], times[-1], 20_001)
    np.testing.assert_allclose(
        res.trajectory(samples), whole.trajectory(samples), atol=1e-6 * np.abs(pts).max()
    )
