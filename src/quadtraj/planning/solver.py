"""The linear-time solve of the minimum-derivative problem.

Method
------
Each piece is parametrised by its Hermite data, the derivatives ``0 .. r-1`` at its two
ends, so waypoints and continuity up to ``r - 1`` hold by construction and the only
unknowns are the free derivatives ``1 .. r-1`` at the nodes. The cost is a quadratic
form in them whose Hessian is block-tridiagonal over the nodes (blocks of size r-1),
symmetric positive definite when the optimum is unique. It is assembled directly in
LAPACK's symmetric band storage (bandwidth 2r - 3) with two small matrix products and
solved by one banded Cholesky factorisation (``dpbsv``) for all axes at once: O(M r^2)
time and O(M r) memory. Fixed derivatives become identity rows. A batch of problems of
one size is one block-diagonal band.

Stationarity gives continuity of the derivatives ``r .. 2r-2`` at free nodes, so
before returning the solver evaluates every piece's end derivatives from the computed
coefficients and checks the waypoints, the continuity up to ``2r - 2`` and the linear
system's componentwise backward error. A relative residual above
``RESIDUAL_TOLERANCE`` raises :class:`~quadtraj.errors.NumericalError`.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from scipy.linalg.lapack import dpbsv

from ..errors import InvalidInputError, NumericalError
from ..polynomial import PiecewisePolynomial
from .hermite import hermite_tables
from .problem import MinimumDerivativeProblem
from .result import BatchPlanResult, PlanResult

__all__ = ["RESIDUAL_TOLERANCE", "solve"]

#: Largest accepted relative residual of the computed trajectory (see the module notes).
RESIDUAL_TOLERANCE = 1e-9


@cache
def _band_tables(r: int) -> tuple[np.ndarray, np.ndarray]:
    """Matrices that map powers of the durations to the lower band of the Hessian.

    The band entry at diagonal ``o`` of the column for derivative ``l + 1`` of node
    ``i`` is ``prev[:, (l, o)] @ P[i - 1] + cur[:, (l, o)] @ P[i]`` where
    ``P[j, e] = T_j**(1 - 2r + e)`` are powers of the durations of the pieces ending
    and starting at node ``i``. Returned with shape (2r - 1, m * 2m), m = r - 1.
    """
    m = r - 1
    g = hermite_tables(r).gram
    n_exp = 2 * r - 1
    prev = np.zeros((n_exp, m, 2 * m))
    cur = np.zeros((n_exp, m, 2 * m))
    for l in range(m):
        kc = l + 1
        for o in range(2 * m):
            if l + o < m:  # row in the same node
                kr = l + o + 1
                prev[kr + kc, l, o] = g[r + kr, r + kc]
                cur[kr + kc, l, o] = g[kr, kc]
            else:  # row in the next node, coupled by the piece starting here
                kr = l + o - m + 1
                if kr <= m:
                    cur[kr + kc, l, o] = g[r + kr, kc]
    return prev.reshape(n_exp, -1), cur.reshape(n_exp, -1)


def _duration_powers(dur: np.ndarray, r: int) -> np.ndarray:
    """``P[..., e] = T**(1 - 2r + e)`` for ``e = 0 .. 2r - 2``, shape dur.shape + (2r-1,)."""
    out = np.empty((*dur.shape, 2 * r - 1))
    out[..., 0] = dur ** (1 - 2 * r)
    for e in range(1, 2 * r - 1):
        out[..., e] = out[..., e - 1] * dur
    return out


def _scale_powers(dur: np.ndarray, r: int) -> np.ndarray:
    """``S[..., k] = T**k`` for ``k = 0 .. 2r - 1``."""
    out = np.empty((*dur.shape, 2 * r))
    out[..., 0] = 1.0
    for k in range(1, 2 * r):
        out[..., k] = out[..., k - 1] * dur
    return out


def solve(problem: MinimumDerivativeProblem) -> PlanResult | BatchPlanResult:
    """Solve a :class:`MinimumDerivativeProblem` exactly.

    Returns a :class:`PlanResult` for a single problem and a :class:`BatchPlanResult`
    for a batch. Raises :class:`~quadtraj.errors.NumericalError` when the computed
    trajectory fails its residual check.
    """
    if not isinstance(problem, MinimumDerivativeProblem):
        raise InvalidInputError(f"`problem` must be a MinimumDerivativeProblem; got {type(problem).__name__}")
    r = problem.order
    m = r - 1
    W = problem._waypoints  # (B, n, D)
    times = problem._times  # (B, n)
    B, n, D = W.shape
    M = n - 1
    dur = times[:, 1:] - times[:, :-1]  # (B, M)
    tables = hermite_tables(r)

    # node data: derivatives 0..r-1 at every node, known ones filled in
    nodes = np.empty((B, n, r, D))
    nodes[:, :, 0, :] = W
    nodes[:, :, 1:, :] = problem._values
    backward_error = 0.0
    free = ~problem._fixed  # (n, m)
    if m > 0 and free.any():
        z, backward_error = _solve_free_derivatives(problem, nodes, dur)
        nodes[:, :, 1:, :] = np.where(free[None, :, :, None], z, nodes[:, :, 1:, :])

    # Hermite data per piece in normalised time, then coefficients
    scale = _scale_powers(dur, r)  # (B, M, 2r)
    h = np.concatenate([nodes[:, :-1], nodes[:, 1:]], axis=2)  # (B, M, 2r, D)
    h *= np.concatenate([scale[..., :r], scale[..., :r]], axis=-1)[..., None]
    cn = np.matmul(tables.hermite_inverse, h)  # normalised coefficients (B, M, 2r, D)
    coef = cn / scale[..., None]

    cost_axes = np.einsum("bmjd,bmjd->bmd", cn, np.matmul(tables.q0, cn))
    cost_axes *= dur[..., None] ** (1 - 2 * r)
    cost_axes = cost_axes.sum(axis=1)  # (B, D)

    cn_mag = np.matmul(np.abs(tables.hermite_inverse), np.abs(h))  # rounding scale of cn
    residual = _trajectory_residual(problem, cn, cn_mag, scale, nodes)
    worst = float(np.max(np.maximum(residual, backward_error)))
    if not worst <= RESIDUAL_TOLERANCE:
        raise NumericalError(
            f"the minimum-derivative solve lost accuracy: relative residual {worst:.3g} > "
            f"{RESIDUAL_TOLERANCE:g} (order {r}, {M} pieces, durations "
            f"{dur.min():.3g}..{dur.max():.3g} s)"
        )
    if problem.batched:
        return BatchPlanResult(
            order=r,
            breaks=times,
            coefficients=coef,
            cost_per_axis=cost_axes,
            residual=np.maximum(residual, backward_error),
            node_derivatives=nodes,
        )
    trajectory = PiecewisePolynomial._trusted(times[0].copy(), coef[0])
    return PlanResult(
        trajectory=trajectory,
        order=r,
        cost=float(cost_axes[0].sum()),
        cost_per_axis=cost_axes[0],
        residual=max(float(residual[0]), backward_error),
        node_derivatives=nodes[0],
    )


def _assemble(problem: MinimumDerivativeProblem, nodes: np.ndarray, dur: np.ndarray):
    """The band (2m, N) in LAPACK lower storage and the right-hand side (N, D)."""
    r = problem.order
    m = r - 1
    B, n, _, D = nodes.shape
    N = B * n * m
    pw = _duration_powers(dur, r)  # (B, M, 2r-1)
    prev_t, cur_t = _band_tables(r)
    zero = np.zeros((B, 1, 2 * r - 1))
    pw_prev = np.concatenate([zero, pw], axis=1).reshape(B * n, -1)
    pw_cur = np.concatenate([pw, zero], axis=1).reshape(B * n, -1)
    # (B*n, m*2m) C-order == (N, 2m) C-order: its transpose is the F-order band dpbsv wants
    band = (pw_prev @ prev_t + pw_cur @ cur_t).reshape(N, 2 * m).T

    # right-hand side: minus the gradient of the cost at the known data
    g = hermite_tables(r).gram
    rows = np.r_[1:r, r + 1 : 2 * r]  # Hermite rows of the unknown derivatives
    scale = _scale_powers(dur, r)
    known = np.concatenate([nodes[:, :-1], nodes[:, 1:]], axis=2)  # free slots hold 0
    known = known * np.concatenate([scale[..., :r], scale[..., :r]], axis=-1)[..., None]
    grad = np.matmul(g[rows], known)  # (B, M, 2m, D)
    grad *= (pw[..., 0:1] * np.concatenate([scale[..., 1:r], scale[..., 1:r]], axis=-1))[..., None]
    rhs = np.zeros((B, n, m, D))
    rhs[:, :-1] -= grad[:, :, :m]
    rhs[:, 1:] -= grad[:, :, m:]

    fixed = np.broadcast_to(problem._fixed, (B, n, m)).reshape(N)
    rhs = rhs.reshape(N, D)
    if fixed.any():
        keep = (~fixed).astype(float)
        band *= keep
        for o in range(1, 2 * m):
            band[o, : N - o] *= keep[o:]
        band[0, fixed] = 1.0
        rhs[fixed] = problem._values.reshape(N, D)[fixed]
    return band, rhs


def _solve_free_derivatives(
    problem: MinimumDerivativeProblem, nodes: np.ndarray, dur: np.ndarray
) -> tuple[np.ndarray, float]:
    """Solve the banded system for the free derivatives; returns them (B, n, m, D)."""
    B, n, _, D = nodes.shape
    m = problem.order - 1
    band, rhs = _assemble(problem, nodes, dur)
    _, x, info = dpbsv(band, rhs, lower=1)
    if info > 0:
        raise NumericalError(
            f"the minimum-derivative Hessian is not positive definite (LAPACK dpbsv info={info}); "
            "the constraints may leave the trajectory undetermined"
        )
    if info < 0:  # pragma: no cover - argument error inside LAPACK
        raise NumericalError(f"LAPACK dpbsv rejected argument {-info}")
    berr = _band_backward_error(band, x, rhs)
    return x.reshape(B, n, m, D), berr


def _band_matvec(band: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A @ x`` for the symmetric band ``A`` in lower storage."""
    N = x.shape[0]
    out = band[0][:, None] * x
    for o in range(1, band.shape[0]):
        a = band[o, : N - o][:, None]
        out[o:] += a * x[: N - o]
        out[: N - o] += a * x[o:]
    return out


def _band_backward_error(band: np.ndarray, x: np.ndarray, rhs: np.ndarray) -> float:
    """Componentwise backward error ``max |A x - b| / (|A| |x| + |b|)`` (Oettli-Prager)."""
    res = np.abs(_band_matvec(band, x) - rhs)
    mag = _band_matvec(np.abs(band), np.abs(x)) + np.abs(rhs)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(mag > 0, res / mag, np.where(res == 0, 0.0, np.inf))
    return float(ratio.max()) if ratio.size else 0.0


def _trajectory_residual(
    problem: MinimumDerivativeProblem,
    cn: np.ndarray,
    cn_mag: np.ndarray,
    scale: np.ndarray,
    nodes: np.ndarray,
) -> np.ndarray:
    """Per problem, the largest relative defect of the coefficients, shape (B,).

    Checks, from the normalised coefficients ``cn`` (B, M, 2r, D): every piece starts
    and ends on its node data (waypoints and derivatives 0..r-1), and at interior nodes
    the derivatives r..2r-2 that optimality makes continuous are continuous.
    Each defect is divided by the magnitude at which the value is computed from the node
    data, ``|E_q| |V^{-1}| |h| / T**q`` (``cn_mag = |V^{-1}| |h|``), so the measure sits at
    the rounding level of the computation: about 1e-15 for a correct solve, order 1 for a
    wrong one.
    """
    r = problem.order
    tables = hermite_tables(r)
    nq = 2 * r - 1
    fact = tables.end_derivative[np.arange(nq), np.arange(nq)]  # q!
    inv = 1.0 / scale[..., :nq, None]
    start = cn[:, :, :nq, :] * fact[:, None] * inv  # physical derivatives at piece starts
    end = np.matmul(tables.end_derivative, cn) * inv
    start_mag = cn_mag[:, :, :nq, :] * fact[:, None] * inv
    end_mag = np.matmul(tables.end_derivative, cn_mag) * inv
    tiny = np.finfo(float).tiny
    n = nodes.shape[1]
    d_start = np.abs(start[:, :, :r] - nodes[:, :-1]) / (start_mag[:, :, :r] + np.abs(nodes[:, :-1]) + tiny)
    d_end = np.abs(end[:, :, :r] - nodes[:, 1:]) / (end_mag[:, :, :r] + np.abs(nodes[:, 1:]) + tiny)
    worst = np.maximum(d_start.max(axis=(1, 2, 3)), d_end.max(axis=(1, 2, 3)))
    if n > 2 and r > 1:
        jump = np.abs(end[:, :-1, r:] - start[:, 1:, r:])
        jump /= end_mag[:, :-1, r:] + start_mag[:, 1:, r:] + tiny  # (B, M-1, r-1, D)
        # derivative q = 2r-1-k is continuous where derivative k is free (k = 1..r-1)
        mask = (~problem._fixed[1:-1])[:, ::-1]  # column q - r  <->  k = 2r-1-q
        jump = np.where(mask[None, :, :, None], jump, 0.0)
        worst = np.maximum(worst, jump.max(axis=(1, 2, 3)))
    return np.where(np.isnan(worst), np.inf, worst)
