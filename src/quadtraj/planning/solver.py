"""The linear-time solve of the minimum-derivative problem.

Method
------
Each piece is parametrised by its Hermite data, the derivatives ``0 .. r-1`` at its two
ends, so waypoints and continuity up to ``r - 1`` hold by construction and the only
unknowns are the free derivatives ``1 .. r-1`` at the nodes. The cost is a quadratic
form in them whose Hessian is block-tridiagonal over the nodes (blocks of size r-1),
symmetric positive definite when the optimum is unique. Its blocks come from two small
matrix products with the powers of the durations; they are copied into LAPACK's
symmetric band storage (bandwidth 2r - 3) and solved by one banded Cholesky
factorisation (``dpbsv``) for all axes at once: O(M r^2) time and O(M r) memory. End
nodes whose derivatives are all fixed leave the system; other fixed derivatives become
identity rows. A batch of problems of one size is one block-diagonal band. (A
vectorised block cyclic reduction in numpy was measured slower than ``dpbsv`` at every
size from 10^3 to 10^5 pieces and for batches, and is not used.)

Stationarity gives continuity of the derivatives ``r .. 2r-2`` at free nodes, so
before returning the solver evaluates every piece's end derivatives from the computed
coefficients and checks those continuity conditions (the optimality residual). A
relative residual above ``RESIDUAL_TOLERANCE`` raises
:class:`~quadtraj.errors.NumericalError`.

Accuracy is limited by conditioning, not by the check: the supported duration ratios
of :mod:`quadtraj.planning.problem` keep the coefficients within about 1e-9 of a
90-digit reference for r <= 6.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, lru_cache

import numpy as np
from scipy.linalg.lapack import dpbsv

from .._checks import readonly
from ..errors import InvalidInputError, NumericalError
from ..polynomial import PiecewisePolynomial
from .hermite import hermite_tables
from .problem import MinimumDerivativeProblem
from .result import BatchPlanResult, PlanResult

__all__ = ["RESIDUAL_TOLERANCE", "solve"]

_TINY = float(np.finfo(float).tiny)

#: Largest accepted relative residual of the computed trajectory (see the module notes).
RESIDUAL_TOLERANCE = 1e-9


@cache
def _block_tables(r: int) -> tuple[np.ndarray, np.ndarray]:
    """Matrices mapping powers of the durations to the Hessian's blocks.

    With ``P[e, j] = T_j**(1 - 2r + e)``, the diagonal block of node ``i`` is
    ``(prev @ P[:, i - 1] + cur @ P[:, i]).reshape(m, m)`` (the pieces ending and
    starting there) and the coupling of nodes ``i`` and ``i + 1`` is
    ``(couple @ P[:, i]).reshape(m, m)``. Returned as ``[prev | cur]`` of shape
    (m * m, 2 (2r - 1)) and ``couple`` of shape (m * m, 2r - 1).
    """
    m = r - 1
    g = hermite_tables(r).gram
    prev = np.zeros((m, m, 2 * r - 1))
    cur = np.zeros((m, m, 2 * r - 1))
    couple = np.zeros((m, m, 2 * r - 1))
    for i in range(m):
        for j in range(m):
            kr, kc = i + 1, j + 1
            prev[i, j, kr + kc] = g[r + kr, r + kc]
            cur[i, j, kr + kc] = g[kr, kc]
            couple[i, j, kr + kc] = g[kr, r + kc]
    node = np.concatenate([prev.reshape(m * m, -1), cur.reshape(m * m, -1)], axis=1)
    return node, couple.reshape(m * m, -1)


@lru_cache(maxsize=32)
def _band_index(m: int, B: int, k: int) -> np.ndarray:
    """Where :func:`_band` takes each entry from ``[blocks.ravel(), coupling.ravel(), 0]``."""
    flat = np.arange(m * m * B * k, dtype=float).reshape(m, m, B, k)
    after = m * m * B * k + np.arange(m * m * B * (k - 1), dtype=float).reshape(m, m, B, k - 1)
    zero = float(m * m * B * (2 * k - 1))
    index = _band_slices(flat, after, fill=zero)
    return index.astype(np.intp)


def _band(blocks: np.ndarray, coupling: np.ndarray) -> np.ndarray:
    """LAPACK's lower band (2m, N) of the block-tridiagonal matrix, N = B k m.

    ``blocks`` (m, m, B, k) and ``coupling`` (m, m, B, k-1) are component-major; the
    unknowns are ordered (problem, node, derivative). Entry ``band[o, (b, i, l)]`` is
    the matrix entry at row ``(i, l) + o``: within the node's block while ``l + o < m``,
    in the coupling to node ``i + 1`` after that.
    """
    m, _, B, k = blocks.shape
    if B * k <= 1024:  # small: one cached gather instead of 2m^2 slice copies
        return np.concatenate([blocks.ravel(), coupling.ravel(), [0.0]])[_band_index(m, B, k)]
    return _band_slices(blocks, coupling)


def _band_slices(blocks: np.ndarray, coupling: np.ndarray, fill: float = 0.0) -> np.ndarray:
    m, _, B, k = blocks.shape
    band = np.empty((2 * m, B, k, m))
    for l in range(m):
        band[2 * m - l :, :, :, l] = fill  # rows two nodes down: outside the band
        for o in range(2 * m - l):
            if l + o < m:
                band[o, :, :, l] = blocks[l + o, l]
            else:
                band[o, :, : k - 1, l] = coupling[l, l + o - m]
                band[o, :, k - 1, l] = fill  # the last node has no right neighbour
    return band.reshape(2 * m, -1)


def _powers(dur: np.ndarray, count: int) -> np.ndarray:
    """``out[k] = dur**k`` for ``k = 0 .. count - 1``, shape (count, *dur.shape)."""
    if dur.size <= 256:  # one call; the running product below is cheaper for large arrays
        return dur[None] ** np.arange(count).reshape(-1, *([1] * dur.ndim))
    out = np.empty((count, *dur.shape))
    out[0] = 1.0
    out[1:] = dur
    np.cumprod(out[1:], axis=0, out=out[1:])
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
    times = problem._times  # (B, n)
    B, n, D = problem._waypoints.shape
    dur = times[:, 1:] - times[:, :-1]  # (B, M)
    tables = hermite_tables(r)
    # arrays are component-major: (derivative or coefficient index, B, node/piece, D)
    scale = _powers(dur, 2 * r)  # T**k, (2r, B, M)
    hermite_scale = np.concatenate([scale[:r], scale[:r]])[..., None]  # both ends
    inv_t = dur ** (1 - 2 * r)
    nodes = np.empty((r, B, n, D))
    nodes[0] = problem._waypoints
    nodes[1:] = problem._values.transpose(2, 0, 1, 3)
    fixed = _FixedRows.of(problem._fixed)  # identity rows, spans and masks, cached per mask
    if r > 1 and not problem._fixed.all():
        z = _solve_free_derivatives(problem, fixed, nodes, scale * inv_t, hermite_scale)
        free = ~problem._fixed.T  # (m, n)
        nodes[1:] = np.where(free[:, None, :, None], z, nodes[1:])

    # Hermite data per piece in normalised time, then coefficients
    h = np.concatenate([nodes[:, :, :-1], nodes[:, :, 1:]])  # (2r, B, M, D)
    h *= hermite_scale
    cn = (tables.hermite_inverse @ h.reshape(2 * r, -1)).reshape(h.shape)  # normalised
    coef = cn / scale[..., None]  # ascending local-time coefficients, (2r, B, M, D)

    hi = cn[r:].reshape(r, -1)
    cost = (hi * (tables.q0[r:, r:] @ hi)).reshape(r, B, -1, D).sum(axis=0)
    cost_axes = np.matmul(inv_t[:, None, :], cost)[:, 0]  # (B, D)

    residual = _optimality_residual(problem, fixed.continuous, cn, h, scale)
    worst = float(residual.max())
    if not worst <= RESIDUAL_TOLERANCE:
        raise NumericalError(
            f"the minimum-derivative solve lost accuracy: relative residual {worst:.3g} > "
            f"{RESIDUAL_TOLERANCE:g} (order {r}, {n - 1} pieces, durations "
            f"{dur.min():.3g}..{dur.max():.3g} s)"
        )
    node_derivatives = nodes.transpose(1, 2, 0, 3)  # (B, n, r, D)
    if problem.batched:
        return BatchPlanResult(
            order=r,
            breaks=times,
            coefficients=readonly(coef.transpose(1, 2, 0, 3)),
            cost_per_axis=readonly(cost_axes),
            residual=readonly(residual),
            node_derivatives=readonly(node_derivatives),
        )
    trajectory = PiecewisePolynomial._trusted(times[0].copy(), coef[:, 0].transpose(1, 0, 2))
    return PlanResult(
        trajectory=trajectory,
        order=r,
        cost=float(cost_axes[0].sum()),
        cost_per_axis=readonly(cost_axes[0]),
        residual=float(residual[0]),
        node_derivatives=readonly(node_derivatives[0]),
    )


def _solve_free_derivatives(
    problem: MinimumDerivativeProblem,
    fixed: _FixedRows,
    nodes: np.ndarray,
    pw: np.ndarray,
    hermite_scale: np.ndarray,
) -> np.ndarray:
    """Assemble and solve the block-tridiagonal system; returns the derivatives (m, B, n, D).

    ``pw[e] = T**(1 - 2r + e)`` (2r, B, M); ``hermite_scale`` scales node data to
    normalised Hermite data (2r, B, M, 1).
    """
    r = problem.order
    m = r - 1
    _, B, n, D = nodes.shape
    E = 2 * r - 1
    pw = pw[:E]
    node_t, couple_t = _block_tables(r)
    ends = np.zeros((2 * E, B, n))  # powers of the piece ending (first E) and starting at a node
    ends[:E, :, 1:] = pw
    ends[E:, :, :-1] = pw
    blocks = (node_t @ ends.reshape(2 * E, -1)).reshape(m, m, B, n)
    coupling = (couple_t @ pw.reshape(E, -1)).reshape(m, m, B, n - 1)

    # right-hand side: minus the gradient of the cost at the known data, i.e. the
    # waypoints on every piece and the fixed derivatives on the pieces next to them
    g_pos, g_der, der_rows = _gradient_rows(r)
    ends_pos = np.empty((2, B, n - 1, D))
    ends_pos[0] = nodes[0, :, :-1]
    ends_pos[1] = nodes[0, :, 1:]
    grad = (g_pos @ ends_pos.reshape(2, -1)).reshape(2 * m, B, n - 1, D)
    p = fixed.pieces
    if p.size and problem._has_fixed_values:
        data = np.concatenate([nodes[1:, :, p], nodes[1:, :, p + 1]])  # (2m, B, |p|, D)
        data *= hermite_scale[der_rows][:, :, p]
        grad[:, :, p] += (g_der @ data.reshape(2 * m, -1)).reshape(data.shape)
    grad *= np.concatenate([pw[1:r], pw[1:r]])[..., None]  # T**(1-2r) T**k
    rhs = np.zeros((m, B, n, D))
    rhs[:, :, :-1] -= grad[:m]
    rhs[:, :, 1:] -= grad[m:]

    # fully fixed end nodes leave the system; other fixed entries become identity rows
    lo, hi = fixed.span
    blocks, coupling, rhs = blocks[..., lo:hi], coupling[..., lo : hi - 1], rhs[:, :, lo:hi]
    if fixed.at.size:
        at = fixed.at
        blocks[..., at] *= fixed.block_mask
        blocks[fixed.diag_rows, fixed.diag_rows, :, fixed.diag_nodes] += 1.0
        coupling[..., fixed.right_nodes] *= fixed.right_mask
        coupling[..., fixed.left_nodes] *= fixed.left_mask
        rhs[..., at, :] = np.where(fixed.values_mask, nodes[1:, :, lo + at], rhs[..., at, :])
    z = np.zeros((m, B, n, D))
    z[:, :, lo:hi] = _solve_blocks(blocks, coupling, rhs)
    return z


def _solve_blocks(blocks: np.ndarray, coupling: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve the SPD block-tridiagonal system; blocks (m, m, B, k), rhs (m, B, k, D)."""
    m, B, k, D = rhs.shape
    b = np.ascontiguousarray(rhs.transpose(1, 2, 0, 3).reshape(-1, D))
    _, x, info = dpbsv(_band(blocks, coupling), b, lower=1, overwrite_ab=1, overwrite_b=1)
    if info != 0:
        raise NumericalError(
            f"the minimum-derivative Hessian is not positive definite (LAPACK dpbsv "
            f"info={info}); the constraints may leave the trajectory undetermined"
        )
    return x.reshape(B, k, m, D).transpose(2, 0, 1, 3)


@cache
def _gradient_rows(r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Hermite Gram matrix's rows for the unknown derivatives 1..r-1 of both ends,
    split into the columns of the two positions (2m, 2) and of the derivatives (2m, 2m),
    and the Hermite indices of those derivatives."""
    der = np.r_[1:r, r + 1 : 2 * r]
    rows = hermite_tables(r).gram[der]
    return rows[:, [0, r]], rows[:, der], der


@dataclass(frozen=True)
class _FixedRows:
    """Where a fixed-derivative mask (n, m) puts identity rows, precomputed per mask."""

    pieces: np.ndarray  # pieces with a fixed derivative at either end
    continuous: np.ndarray | None  # (r-1, n-2): where optimality makes q = r..2r-2 continuous
    span: tuple[int, int]  # nodes lo .. hi-1 enter the system (the others are all fixed)
    at: np.ndarray  # nodes (relative to lo) with a fixed derivative
    block_mask: np.ndarray  # (m, m, 1, len(at)): zero rows and columns of fixed entries
    diag_rows: np.ndarray
    diag_nodes: np.ndarray
    right_nodes: np.ndarray
    right_mask: np.ndarray
    left_nodes: np.ndarray
    left_mask: np.ndarray
    values_mask: np.ndarray  # (m, 1, len(at), 1)

    @staticmethod
    def of(fixed: np.ndarray) -> _FixedRows:
        return _fixed_rows(fixed.tobytes(), fixed.shape)


@lru_cache(maxsize=64)
def _fixed_rows(key: bytes, shape: tuple[int, int]) -> _FixedRows:
    fixed = np.frombuffer(key, dtype=bool).reshape(shape).T  # (m, n)
    touched = fixed.any(axis=0)
    pieces = np.flatnonzero(touched[:-1] | touched[1:])
    interior = fixed[:, 1:-1]  # row k-1; derivative q = 2r-1-k is continuous where k is free
    continuous = ~interior[::-1] if interior.any() else None
    some_free = np.flatnonzero(~fixed.all(axis=0))
    lo, hi = (int(some_free[0]), int(some_free[-1]) + 1) if some_free.size else (0, 0)
    fixed = fixed[:, lo:hi]
    n = hi - lo
    at = np.flatnonzero(fixed.any(axis=0))
    f = fixed[:, at]
    free = (~f).astype(float)
    rows, cols = np.nonzero(f)
    right, left = at < n - 1, at > 0
    return _FixedRows(
        pieces=pieces,
        continuous=continuous,
        span=(lo, hi),
        at=at,
        block_mask=(free[:, None, None, :] * free[None, :, None, :]),
        diag_rows=rows,
        diag_nodes=at[cols],
        right_nodes=at[right],
        right_mask=free[:, None, None, right],
        left_nodes=at[left] - 1,
        left_mask=free[None, :, None, left],
        values_mask=f[:, None, :, None],
    )


@cache
def _residual_tables(r: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows giving derivatives r..2r-2 at the end (first r-1) and the start (last r-1)
    of a piece from its normalised coefficients, and the bound ``sum |rows V^{-1}|`` of
    each row's value per unit of the largest Hermite datum, shape (2, r-1)."""
    t = hermite_tables(r)
    q = np.arange(r, 2 * r - 1)
    start = np.zeros((r - 1, 2 * r))
    start[np.arange(r - 1), q] = t.end_derivative[q, q]  # q!
    rows = np.vstack([t.end_derivative[q], start])
    bound = (np.abs(rows) @ np.abs(t.hermite_inverse)).sum(axis=1)
    return rows, bound.reshape(2, r - 1)


def _optimality_residual(
    problem: MinimumDerivativeProblem,
    keep: np.ndarray | None,
    cn: np.ndarray,
    h: np.ndarray,
    scale: np.ndarray,
) -> np.ndarray:
    """Per problem, the largest relative jump of the derivatives that optimality makes
    continuous (r..2r-2 at interior nodes whose matching derivative 2r-1-q is free).

    Each jump is divided by a bound on the magnitude at which its two sides are computed
    from the node data (``sum |rows V^{-1}|`` times the piece's largest Hermite datum), so
    a correct solve sits at the rounding level (1e-16 .. 1e-14) and a wrong one near 1.
    Waypoints and derivatives 0..r-1 are shared node data and hold by construction. A
    NaN anywhere makes the residual NaN, which the caller's check rejects.
    """
    r = problem.order
    B, M, D = cn.shape[1:]
    if r == 1 or M == 1:
        bad = ~np.isfinite(cn).all(axis=(0, 2, 3))
        return np.where(bad, np.inf, 0.0)
    rows, bound = _residual_tables(r)
    vals = (rows @ cn.reshape(2 * r, -1)).reshape(2, r - 1, B, M, D)
    size = np.abs(h, out=h).max(axis=0)  # (B, M, D); h is not needed afterwards
    inv = 1.0 / scale[r:-1, :, :, None]
    inv_end, inv_start = inv[:, :, :-1], inv[:, :, 1:]  # 1 / T**q, pieces ending / starting
    jump = np.abs(vals[0, :, :, :-1] * inv_end - vals[1, :, :, 1:] * inv_start)
    mag_end = bound[0, :, None, None, None] * size[:, :-1] * inv_end
    mag_start = bound[1, :, None, None, None] * size[:, 1:] * inv_start
    jump /= mag_end + mag_start + _TINY
    if keep is not None:  # (r-1, n-2): derivative q pairs with k = 2r-1-q
        jump = np.where(keep[:, None, :, None], jump, 0.0)
    return jump.max(axis=(0, 2, 3))  # NaN stays NaN and fails the caller's check
