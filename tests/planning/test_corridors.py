"""Corridor planning: the convex-hull guarantee by sampling, a generic-solver oracle, KKT, names."""

from __future__ import annotations

import numpy as np
import pytest
from reference_qp import cost_matrix, derivative_row
from scipy.interpolate import BPoly, PPoly

from quadtraj import Box, InfeasibleError, InvalidInputError, Polytope, plan, plan_in_corridors

pytest.importorskip("clarabel", reason="corridor planning needs the qp extra (clarabel)")

W = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.5], [2.0, 0.0, 1.0], [3.0, 1.0, 0.5]])
T = [0.0, 1.0, 2.0, 3.0]
CORRIDORS = [
    Box([-0.1, -0.1, -0.1], [1.1, 1.1, 0.6]),
    Box([0.9, -0.01, 0.45], [2.1, 1.01, 1.05]),
    Polytope(
        [[1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]],
        [4.05, -1.95, 0.02, 1.02, 0.45],
    ),
]
SAMPLES = 100_000


def _inside(corridor, points) -> np.ndarray:
    a, b = corridor.halfspaces()
    return (points @ a.T - b).max(axis=1)


def test_without_constraints_it_is_the_planner_s_trajectory():
    res = plan_in_corridors(W, T)
    ref = plan(W, T)
    np.testing.assert_allclose(res.trajectory.coefficients, ref.trajectory.coefficients, atol=1e-9)
    assert res.cost == pytest.approx(ref.cost, rel=1e-10)
    assert res.active == () and res.kkt_residual < 1e-8


def test_corridors_and_boxes_hold_at_every_sample_and_bind():
    vbox = np.array([2.0, 1.95, 1.1])
    res = plan_in_corridors(
        W,
        T,
        corridors=CORRIDORS,
        velocity_box=vbox,
        acceleration_box=[12.0, 12.0, 8.0],
        subdivisions=4,
    )
    free = plan(W, T)
    # the free plan leaves corridor 1 (it overshoots to y = -0.026 and z = 1.116)
    tt = np.linspace(1.0, 2.0, SAMPLES)
    assert _inside(CORRIDORS[1], free.trajectory(tt)).max() > 0.01
    for i, corridor in enumerate(CORRIDORS):
        t = np.linspace(T[i], T[i + 1], SAMPLES)
        assert _inside(corridor, res.trajectory(t)).max() <= 1e-9, i
        assert np.all(np.abs(res.trajectory(t, 1)) <= vbox * (1 + 1e-9)), i
        assert np.all(np.abs(res.trajectory(t, 2)) <= np.array([12.0, 12.0, 8.0]) * (1 + 1e-9)), i
    assert "corridor[1]" in res.active
    assert res.cost > free.cost
    np.testing.assert_allclose(res.trajectory(T), W, atol=1e-9)
    for k in (1, 2, 3):  # continuity at the nodes up to r - 1
        left = res.trajectory(np.array(T[1:-1]) - 1e-12, k, outside="extrapolate")
        right = res.trajectory(np.array(T[1:-1]), k)
        np.testing.assert_allclose(left, right, atol=1e-6 * max(1.0, np.abs(right).max()))
    assert res.kkt_residual < 1e-5


def test_more_subdivisions_are_less_conservative():
    costs = [
        plan_in_corridors(
            W, T, corridors=CORRIDORS, velocity_box=[2.2, 2.2, 1.5], subdivisions=k
        ).cost
        for k in (2, 4, 8)
    ]
    assert costs[0] >= costs[1] * (1 - 1e-9) >= costs[2] * (1 - 2e-9)
    with pytest.raises(InfeasibleError, match="velocity_box"):  # one hull per piece: too coarse
        plan_in_corridors(W, T, corridors=CORRIDORS, velocity_box=[2.2, 2.2, 1.5], subdivisions=1)


def _generic(corridors, order: int = 4) -> float:
    """The same problem written independently (dense, monomials in local time, the test
    reference's cost and derivative rows, scipy's Bernstein conversion, one hull per piece)
    and handed to clarabel as a generic QP: the optimal cost."""
    r, m = order, len(T) - 1
    n = 2 * r
    dur = np.diff(T)
    blocks = [np.array(cost_matrix(r, d)) for d in dur]

    def cost(x):
        c = x.reshape(m, 3, n)
        return sum(c[i, d] @ blocks[i] @ c[i, d] for i in range(m) for d in range(3))

    def grad(x):
        c = x.reshape(m, 3, n)
        return np.concatenate([2 * blocks[i] @ c[i, d] for i in range(m) for d in range(3)])

    eq_rows, eq_b = [], []

    def row(i, d, coeffs):
        out = np.zeros(m * 3 * n)
        out[(i * 3 + d) * n : (i * 3 + d + 1) * n] = coeffs
        return out

    for i in range(m):
        for d in range(3):
            eq_rows += [
                row(i, d, derivative_row(r, 0, 0.0)),
                row(i, d, derivative_row(r, 0, dur[i])),
            ]
            eq_b += [W[i, d], W[i + 1, d]]
    for d in range(3):
        for k in range(1, r):
            eq_rows += [
                row(0, d, derivative_row(r, k, 0.0)),
                row(m - 1, d, derivative_row(r, k, dur[-1])),
            ]
            eq_b += [0.0, 0.0]
            for i in range(m - 1):
                eq_rows.append(
                    row(i, d, derivative_row(r, k, dur[i]))
                    - row(i + 1, d, derivative_row(r, k, 0.0))
                )
                eq_b.append(0.0)
    # Bernstein coefficients of each piece, linear in the coefficients: scipy's conversion
    bern = []
    for i in range(m):
        unit = np.eye(n)
        cols = [
            BPoly.from_power_basis(PPoly(unit[j][::-1, None], [0.0, dur[i]])).c[:, 0]
            for j in range(n)
        ]
        bern.append(np.column_stack(cols))
    in_rows, in_b = [], []
    for i, corr in enumerate(corridors):
        a, b = corr.halfspaces()
        for f in range(a.shape[0]):
            for k in range(n):
                out = np.zeros(m * 3 * n)
                for d in range(3):
                    out[(i * 3 + d) * n : (i * 3 + d + 1) * n] = a[f, d] * bern[i][k]
                in_rows.append(out)
                in_b.append(b[f])
    aeq, beq, ain, bin_ = map(np.array, (eq_rows, eq_b, in_rows, in_b))
    import clarabel
    from scipy.linalg import block_diag
    from scipy.sparse import csc_matrix

    p = block_diag(*[2 * blocks[i] for i in range(m) for _ in range(3)])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    sol = clarabel.DefaultSolver(
        csc_matrix(np.triu(p)),
        np.zeros(p.shape[0]),
        csc_matrix(np.vstack([aeq, ain])),
        np.r_[beq, bin_],
        [clarabel.ZeroConeT(len(beq)), clarabel.NonnegativeConeT(len(bin_))],
        settings,
    ).solve()
    assert str(sol.status).endswith("Solved")
    x = np.array(sol.x)
    assert np.abs(aeq @ x - beq).max() < 1e-8 and (ain @ x - bin_).max() < 1e-8
    return float(cost(x))


def test_optimal_cost_matches_a_generic_solver(monkeypatch):
    from quadtraj.planning import corridor_qp

    kept = []
    eliminate = corridor_qp.eliminate

    def counted(P, used):
        kept.append((int(used.sum()), used.size))
        return eliminate(P, used)

    monkeypatch.setattr(corridor_qp, "eliminate", counted)
    res = plan_in_corridors(W, T, corridors=CORRIDORS, subdivisions=1)
    assert res.cost == pytest.approx(_generic(CORRIDORS), rel=1e-6)
    # the solve went through the elimination: clarabel saw only the unknowns its rows touch
    assert kept and all(k < n for k, n in kept)


def test_infeasible_problems_name_the_constraint():
    with pytest.raises(InfeasibleError, match=r"waypoint 0 .* outside corridor\[0\]"):
        plan_in_corridors(W, T, corridors=[Box([0.1, 0, 0], [1, 1, 1]), None, None])
    with pytest.raises(InfeasibleError, match="velocity_box"):
        plan_in_corridors(W, T, velocity_box=[0.5, 3.0, 3.0])
    with pytest.raises(InfeasibleError, match=r"acceleration_box \(on several segments"):
        plan_in_corridors(W, T, corridors=CORRIDORS, acceleration_box=[0.5, 12.0, 12.0])


def test_bad_corridors_are_named():
    with pytest.raises(InvalidInputError, match="one Box, Polytope or None per segment"):
        plan_in_corridors(W, T, corridors=[None])
    with pytest.raises(InvalidInputError, match="corridors\\[1\\]"):
        plan_in_corridors(W, T, corridors=[None, "box", None])
    with pytest.raises(InvalidInputError, match="lower < upper"):
        Box([0, 0, 0], [1, 0, 1])
    with pytest.raises(InvalidInputError, match="velocity_box"):
        plan_in_corridors(W, T, velocity_box=[1.0, -1.0, 1.0])


def test_a_hoop_node_crosses_within_radius_minus_margin():
    from quadtraj import Hoop, check_hoops

    hoop = Hoop([1.3, 0.6, 0.4], [1.0, 0.0, 0.2], 0.3)
    assert check_hoops(plan(W, T).trajectory, [hoop]).margins[0] < 0  # the free plan misses it
    res = plan_in_corridors(W, T, hoop_nodes={1: (hoop, 0.05)})
    node = res.trajectory(1.0)
    assert abs(hoop.signed_distance(node)) < 1e-9
    assert hoop.offset(node) <= hoop.radius - 0.05 + 1e-9
    assert check_hoops(res.trajectory, [hoop]).margins[0] >= 0.05 - 1e-9
    assert res.active == ("hoop[1]",)
    # no placement of the node inside the disc does better, e.g. at the hoop's centre
    at_centre = W.copy()
    at_centre[1] = hoop.center
    assert res.cost <= plan(at_centre, T).cost
    with pytest.raises(InvalidInputError, match="interior node"):
        plan_in_corridors(W, T, hoop_nodes={0: hoop})
    with pytest.raises(InvalidInputError, match="margin"):
        plan_in_corridors(W, T, hoop_nodes={1: (hoop, 0.4)})


def test_free_ends_without_a_unique_minimiser():
    """Free end derivatives through three nodes: a cubic per axis costs nothing, so P is
    singular; the solve starts from zero instead and still meets every constraint."""
    w = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.2], [2.0, 0.4, 0.0]])
    t = [0.0, 1.0, 2.2]
    res = plan_in_corridors(w, t, start="free", end="free")
    assert abs(res.cost) < 1e-8 and res.kkt_residual < 1e-8
    np.testing.assert_allclose(res.trajectory(t), w, atol=1e-9)
    capped = plan_in_corridors(w, t, start="free", end="free", velocity_box=[1.0, 1.0, 1.0])
    samples = np.linspace(0.0, 2.2, SAMPLES)
    assert np.abs(capped.trajectory(samples, 1)).max() <= 1.0 + 1e-9
    np.testing.assert_allclose(capped.trajectory(t), w, atol=1e-9)
    assert capped.cost > 0.0 and "velocity_box[0]" in capped.active
    assert capped.kkt_residual < 1e-5
