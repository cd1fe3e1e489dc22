"""The exact analysis of a piecewise polynomial: extrema, norm maxima and costs.

The computations behind :meth:`PiecewisePolynomial.extrema
<quadtraj.polynomial.PiecewisePolynomial.extrema>`, ``max_norm`` and ``segment_costs``,
on the arrays of one trajectory in *normalised* time: segment ``i`` of derivative ``k``
as a polynomial in ``s = tau / T_i`` on ``[0, 1]``, coefficients (M, K + 1 - k, D) in
ascending powers (the values are unchanged by the change of variable). Candidates for
an extremum are both ends of every segment and the real roots in ``[0, 1]`` of the next
derivative (or of ``d/ds ||y||**2 / 2`` for a norm), each evaluated with its own segment,
so at a break both one-sided limits count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import require_finite_values, scaled_norm
from .roots import real_roots_unit_interval

__all__ = ["Extrema", "NormMaximum"]


@dataclass(frozen=True)
class Extrema:
    """Exact per-axis extrema of one derivative of a trajectory.

    Attributes
    ----------
    derivative : int
        Which derivative (0 position, 1 velocity, ...).
    minimum, maximum : ndarray, shape (D,) or (M, D)
        Smallest and largest value on ``[t_0, t_M]`` (or on each segment), per axis
        (units of the trajectory divided by seconds**derivative).
    argmin, argmax : ndarray, shape (D,) or (M, D)
        Times (s) at which they occur.
    """

    derivative: int
    minimum: np.ndarray
    argmin: np.ndarray
    maximum: np.ndarray
    argmax: np.ndarray

    @property
    def max_abs(self) -> np.ndarray:
        """Largest absolute value per axis, shape (D,)."""
        return np.maximum(np.abs(self.minimum), np.abs(self.maximum))


@dataclass(frozen=True)
class NormMaximum:
    """The exact maximum of the Euclidean norm of one derivative over all axes.

    Attributes
    ----------
    derivative : int
        Which derivative.
    value : float
        ``max_t ||x^(derivative)(t)||``.
    time : float
        Time (s) at which it occurs.
    """

    derivative: int
    value: float
    time: float


def local_candidates(
    breaks: np.ndarray, durations: np.ndarray, table: np.ndarray, roots_of: np.ndarray
):
    """Per segment: s in {0, 1, roots in [0, 1] of ``roots_of``} and ``table``'s values there.

    Parameters
    ----------
    breaks : ndarray, shape (M + 1,)
        Break times, s.
    durations : ndarray, shape (M,)
        Segment durations, s.
    table : ndarray, shape (M, n, D)
        The polynomial evaluated, in normalised time.
    roots_of : ndarray, shape (R, m)
        Rows of polynomials (R a multiple of M, segment-major) whose roots are candidates.

    Returns
    -------
    times : ndarray, shape (M * C,)
        Candidate times, s (padding rows at the segment start).
    values : ndarray, shape (M * C, D)
        ``table`` at those times.
    pad : ndarray of bool, shape (M * C,)
        True where a candidate is padding (fewer real roots than the row width).
    """
    M = durations.size
    roots = real_roots_unit_interval(roots_of).reshape(M, -1)
    s = np.concatenate([np.zeros((M, 1)), np.ones((M, 1)), roots], axis=1)
    s_safe = np.nan_to_num(s, nan=0.0)
    vals = table[:, -1:, :] * np.ones((1, s.shape[1], 1))
    for j in range(table.shape[1] - 2, -1, -1):
        vals = vals * s_safe[:, :, None] + table[:, j : j + 1, :]
    times = breaks[:-1, None] + s_safe * durations[:, None]
    return times.ravel(), vals.reshape(-1, vals.shape[-1]), np.isnan(s).ravel()


def extrema(
    k: int,
    table: np.ndarray,
    next_table: np.ndarray,
    breaks: np.ndarray,
    durations: np.ndarray,
    *,
    per_segment: bool,
) -> Extrema:
    """Per-axis extrema of derivative ``k`` from its normalised table and the next one's.

    Parameters
    ----------
    k : int
        The derivative, recorded in the result.
    table, next_table : ndarray, shape (M, n, D) and (M, n - 1, D)
        Derivatives ``k`` and ``k + 1`` in normalised time.
    breaks, durations : ndarray, shape (M + 1,) and (M,)
        Break times and segment durations, s.
    per_segment : bool
        The extremes of every segment, (M, D), instead of the whole range, (D,).

    Returns
    -------
    Extrema
    """
    M, n, D = next_table.shape
    rows = next_table.transpose(0, 2, 1).reshape(M * D, n)
    times, vals, pad = local_candidates(breaks, durations, table, rows)
    lo = np.where(pad[:, None], np.inf, vals)
    hi = np.where(pad[:, None], -np.inf, vals)
    if per_segment:
        C = times.size // M
        lo, hi, times = lo.reshape(M, C, D), hi.reshape(M, C, D), times.reshape(M, C)
        i_min, i_max = np.argmin(lo, axis=1), np.argmax(hi, axis=1)
        rows_m = np.arange(M)[:, None]
        cols = np.arange(D)[None, :]
        return Extrema(
            k,
            lo[rows_m, i_min, cols],
            times[rows_m, i_min],
            hi[rows_m, i_max, cols],
            times[rows_m, i_max],
        )
    i_min, i_max = np.argmin(lo, axis=0), np.argmax(hi, axis=0)
    cols = np.arange(D)
    return Extrema(k, lo[i_min, cols], times[i_min], hi[i_max, cols], times[i_max])


def max_norm(
    k: int, table: np.ndarray, next_table: np.ndarray, breaks: np.ndarray, durations: np.ndarray
) -> NormMaximum:
    """The maximum over time of the Euclidean norm of derivative ``k`` (tables as in
    :func:`extrema`).

    Returns
    -------
    NormMaximum
    """
    ny, nyp = table.shape[1], next_table.shape[1]
    # d/ds of ||y||^2 / 2 = sum_d y_d * y_d' (normalised time), a product polynomial
    prod = np.zeros((durations.size, ny + nyp - 1))
    for j in range(nyp):
        prod[:, j : j + ny] += np.einsum("md,mid->mi", next_table[:, j, :], table)
    times, vals, pad = local_candidates(breaks, durations, table, prod)
    norms = scaled_norm(vals, axis=1)
    norms[pad] = -np.inf
    i = int(np.argmax(norms))
    return NormMaximum(k, float(norms[i]), float(times[i]))


def segment_costs(table: np.ndarray, durations: np.ndarray, k: int) -> np.ndarray:
    """``integral (x^(k))**2 dt`` per segment and axis, (M, D), from derivative ``k``'s
    normalised table (M, n, D) and the durations (M,), s."""
    n = table.shape[1]
    hilbert = 1.0 / (np.arange(n)[:, None] + np.arange(n)[None, :] + 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.einsum("mjd,jl,mld->md", table, hilbert, table) * durations[:, None]
    return require_finite_values(out, f"the cost of derivative {k}")
