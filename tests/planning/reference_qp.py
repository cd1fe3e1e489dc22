"""Dense reference formulations of the paper's QP (Sec. II-III, Fig. 1), for tests only.

The unknowns are every piece's polynomial coefficients, the cost is ``p^T Q p`` and the
constraints are the waypoints at both ends of every piece, continuity of derivatives
``1 .. continuity`` at interior nodes and the fixed derivatives: nothing is shared with
the banded solver but the problem statement.
"""

from __future__ import annotations

import math

import numpy as np


def cost_matrix(r: int, T, *, arith=float):
    """``Q`` of one piece in local time: ``Q[j, l] = j!/(j-r)! l!/(l-r)! T^(j+l-2r+1)/(j+l-2r+1)``."""
    n = 2 * r
    Q = [[arith(0)] * n for _ in range(n)]
    for j in range(r, n):
        for l in range(r, n):
            e = j + l - 2 * r + 1
            Q[j][l] = arith(math.perm(j, r) * math.perm(l, r)) * T**e / e
    return Q


def derivative_row(r: int, k: int, tau, *, arith=float):
    """Row ``a`` with ``a @ c = x^(k)(tau)`` for ascending coefficients ``c`` of degree 2r-1."""
    return [arith(math.perm(j, k)) * tau ** (j - k) if j >= k else arith(0) for j in range(2 * r)]


def constraints(waypoints_1d, durations, r, fixed, *, continuity=None, arith=float):
    """Equality constraints ``A p = b`` over all pieces' local-time coefficients.

    ``fixed`` maps ``(node, k)`` to a value.
    """
    M = len(durations)
    n = 2 * r
    cont = r - 1 if continuity is None else continuity
    rows, rhs = [], []

    def row_for(piece, k, tau):
        row = [arith(0)] * (M * n)
        row[piece * n : (piece + 1) * n] = derivative_row(r, k, tau, arith=arith)
        return row

    for i in range(M):
        rows.append(row_for(i, 0, arith(0)))
        rhs.append(arith(waypoints_1d[i]))
        rows.append(row_for(i, 0, durations[i]))
        rhs.append(arith(waypoints_1d[i + 1]))
    for i in range(1, M):
        for k in range(1, cont + 1):
            left = row_for(i - 1, k, durations[i - 1])
            right = row_for(i, k, arith(0))
            rows.append([a - b for a, b in zip(left, right, strict=True)])
            rhs.append(arith(0))
    for (node, k), value in fixed.items():
        if node < M:
            rows.append(row_for(node, k, arith(0)))
        else:
            rows.append(row_for(M - 1, k, durations[M - 1]))
        rhs.append(arith(value))
    return rows, rhs


def _scaled_dense(waypoints_1d, durations, r, fixed, continuity=None):
    """``Q`` and ``A, b`` over all pieces, columns scaled by ``T**-j`` (normalised time)."""
    M = len(durations)
    n = 2 * r
    scale = np.concatenate([np.array(durations, float)[i] ** -np.arange(n) for i in range(M)])
    Q = np.zeros((M * n, M * n))
    for i, T in enumerate(durations):
        Q[i * n : (i + 1) * n, i * n : (i + 1) * n] = np.array(cost_matrix(r, float(T)))
    A, b = constraints(waypoints_1d, [float(T) for T in durations], r, fixed, continuity=continuity)
    Qs = Q * scale[:, None] * scale[None, :]
    return Qs, np.array(A) * scale[None, :], np.array(b, float), scale


def solve_kkt(waypoints_1d, durations, r, fixed, continuity=None):
    """Solve the dense QP by its KKT system in float64 (local-time coefficients (M, 2r))."""
    M, n = len(durations), 2 * r
    Qs, As, b, scale = _scaled_dense(waypoints_1d, durations, r, fixed, continuity)
    k = As.shape[0]
    rows = np.abs(As).max(axis=1)
    As, b = As / rows[:, None], b / rows
    qs = np.abs(Qs).max()
    kkt = np.block([[2 * Qs / qs, As.T], [As, np.zeros((k, k))]])
    sol = np.linalg.solve(kkt, np.concatenate([np.zeros(M * n), b]))
    return (sol[: M * n] * scale).reshape(M, n)


def solve_clarabel(waypoints_1d, durations, r, fixed):
    """Solve the same QP with the generic conic solver clarabel (equality cone)."""
    import clarabel
    from scipy import sparse

    M, n = len(durations), 2 * r
    Qs, As, b, scale = _scaled_dense(waypoints_1d, durations, r, fixed)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = 1e-12
    settings.tol_gap_rel = 1e-12
    settings.tol_feas = 1e-12
    settings.static_regularization_constant = 1e-14
    settings.iterative_refinement_reltol = 1e-15
    settings.iterative_refinement_abstol = 1e-15
    settings.iterative_refinement_max_iter = 50
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(np.triu(2 * Qs)),
        np.zeros(M * n),
        sparse.csc_matrix(As),
        b,
        [clarabel.ZeroConeT(len(b))],
        settings,
    )
    sol = solver.solve()
    return (np.array(sol.x) * scale).reshape(M, n), str(sol.status)


def solve_mpmath(waypoints_1d, durations, r, fixed, dps=60):
    """The dense KKT system in mpmath at ``dps`` digits, for accuracy at extreme durations."""
    import mpmath

    mp = mpmath.mp
    mp.dps = dps
    arith = mpmath.mpf
    M = len(durations)
    n = 2 * r
    T = [arith(repr(float(t))) for t in durations]
    A, b = constraints([repr(float(w)) for w in waypoints_1d], T, r, fixed, arith=arith)
    size = M * n + len(b)
    K = mpmath.zeros(size, size)
    for i in range(M):
        Q = cost_matrix(r, T[i], arith=arith)
        for j in range(n):
            for l in range(n):
                K[i * n + j, i * n + l] = 2 * Q[j][l]
    for c, row in enumerate(A):
        for j, v in enumerate(row):
            K[M * n + c, j] = v
            K[j, M * n + c] = v
    rhs = mpmath.matrix([0] * (M * n) + list(b))
    sol = mpmath.lu_solve(K, rhs)
    return np.array([float(sol[i]) for i in range(M * n)]).reshape(M, n)


def solve_conditions_mpmath(waypoints_1d, durations, r, fixed, free_ends=(), dps=100):
    """The optimality conditions as a dense system in mpmath at ``dps`` digits.

    Unknowns: every piece's local-time coefficients. Rows: the waypoints at both ends of
    every piece; at interior nodes continuity of derivatives 1..2r-2, except that a fixed
    derivative k (``fixed[(node, k)] = value``) is imposed on both sides and the
    continuity of 2r-1-k is dropped; at an end node, a fixed derivative k is imposed and a
    free one (``(node, k)`` in ``free_ends``) gives the natural condition x^(2r-1-k) = 0.
    An independent statement of the optimum (the Euler-Lagrange conditions of the paper's
    Eq. 2 with the constraints of Fig. 1), solved with no shared code or scaling.
    Returns local-time coefficients (M, 2r) as floats.
    """
    import mpmath

    ctx = mpmath.mp.clone()
    ctx.dps = dps
    M, n = len(durations), 2 * r
    T = [ctx.mpf(repr(float(t))) for t in durations]
    w = [ctx.mpf(repr(float(x))) for x in waypoints_1d]
    rows, rhs = [], []

    def deriv(piece, k, at_end):
        row = [ctx.mpf(0)] * (M * n)
        for j in range(k, n):
            row[piece * n + j] = ctx.mpf(math.perm(j, k)) * (
                T[piece] ** (j - k) if at_end else (1 if j == k else 0)
            )
        return row

    for p in range(M):
        rows.append(deriv(p, 0, False))
        rhs.append(w[p])
        rows.append(deriv(p, 0, True))
        rhs.append(w[p + 1])
    for node in range(1, M):
        dropped = {2 * r - 1 - k for k in range(1, r) if (node, k) in fixed}
        for k in range(1, 2 * r - 1):
            if (node, k) in fixed:
                v = ctx.mpf(repr(float(fixed[(node, k)])))
                rows += [deriv(node - 1, k, True), deriv(node, k, False)]
                rhs += [v, v]
            elif k not in dropped:
                left, right = deriv(node - 1, k, True), deriv(node, k, False)
                rows.append([a - b for a, b in zip(left, right, strict=True)])
                rhs.append(ctx.mpf(0))
    for node, piece, at_end in ((0, 0, False), (M, M - 1, True)):
        for k in range(1, r):
            if (node, k) in free_ends:
                rows.append(deriv(piece, 2 * r - 1 - k, at_end))
                rhs.append(ctx.mpf(0))
            else:
                rows.append(deriv(piece, k, at_end))
                rhs.append(ctx.mpf(repr(float(fixed.get((node, k), 0.0)))))
    sol = ctx.lu_solve(ctx.matrix(rows), ctx.matrix(rhs))
    return np.array([float(sol[i]) for i in range(M * n)]).reshape(M, n)
