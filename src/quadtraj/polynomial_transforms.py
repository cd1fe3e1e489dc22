"""Coefficient transforms behind :class:`~quadtraj.polynomial.PiecewisePolynomial`.

Array operations on coefficients ``(M, degree + 1, D)`` in ascending powers of local
time: the derivative table, the re-expansion about a new origin (Taylor shift), joining
trajectories end to start, and the layout of scipy's ``PPoly`` (descending powers,
``c`` of shape ``(degree + 1, M, D)``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ._checks import as_float_array, describe, require_increasing, require_nonnegative
from .errors import InvalidInputError

__all__: list[str] = []  # nothing here is user API (the names stay importable)


def falling_factorials(degree: int, k: int) -> np.ndarray:
    """``j! / (j - k)!`` for ``j = k .. degree`` (the factor of the k-th derivative)."""
    return np.array([math.perm(j, k) for j in range(k, degree + 1)], dtype=float)


def derive_coefficients(coef: np.ndarray, k: int) -> np.ndarray:
    """Coefficients ``(..., K+1, D)`` of the k-th derivative, ascending powers."""
    degree = coef.shape[-2] - 1
    if k == 0:
        return coef
    if k > degree:
        return np.zeros((*coef.shape[:-2], 1, coef.shape[-1]))
    return coef[..., k:, :] * falling_factorials(degree, k)[:, None]


def taylor_shift(coef: np.ndarray, a: float) -> np.ndarray:
    """Re-expand ``sum_j c_j tau**j`` about ``tau = a``: coefficients of ``p(a + s)``."""
    degree = coef.shape[0] - 1
    out = np.zeros_like(coef)
    for j in range(degree + 1):
        for k in range(j, degree + 1):
            out[j] += coef[k] * (math.comb(k, j) * a ** (k - j))
    return out


def sliced_arrays(breaks: np.ndarray, coef: np.ndarray, a: float, z: float):
    """Breaks and coefficients of the part on ``[a, z]`` (``breaks[0] <= a < z <= breaks[-1]``);
    a segment cut by ``a`` is re-expanded about it."""
    i0 = int(np.searchsorted(breaks, a, side="right") - 1)
    i1 = max(int(np.searchsorted(breaks, z, side="left") - 1), i0)
    new_b = np.concatenate([[a], breaks[i0 + 1 : i1 + 1], [z]])
    out = coef[i0 : i1 + 1].copy()
    if a > breaks[i0]:
        out[0] = taylor_shift(out[0], a - breaks[i0])
    return new_b, out


def scaled_arrays(breaks: np.ndarray, coef: np.ndarray, f: float):
    """Breaks ``t_0 + f (breaks - t_0)`` and coefficients with derivative k divided by
    ``f**k``; may hold inf or NaN (unchecked: the caller names the overflow)."""
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        new_b = breaks[0] + (breaks - breaks[0]) * f
        scale = f ** -np.arange(coef.shape[1], dtype=float)
        return new_b, coef * scale[None, :, None]


def joined_arrays(trajectories, tolerance, kind: type) -> tuple[np.ndarray, np.ndarray]:
    """Breaks (N + 1,) and coefficients (N, degree + 1, D) of ``trajectories`` joined end to start.

    Parameters
    ----------
    trajectories : sequence of PiecewisePolynomial
        Each starting where the previous one ends, within ``tolerance`` seconds; one
        dimension for all. Lower degrees are zero-padded.
    tolerance : float
        Largest gap or overlap between consecutive trajectories, s.
    kind : type
        The class of the trajectories (:class:`~quadtraj.polynomial.PiecewisePolynomial`).

    Returns
    -------
    breaks, coefficients : ndarray
        Fresh arrays; a later trajectory's breaks after its first are kept, so its first
        segment lasts longer or shorter by the gap.
    """
    tolerance = require_nonnegative("tolerance", tolerance)
    if isinstance(trajectories, kind) or not isinstance(trajectories, Sequence):
        raise InvalidInputError(
            f"`trajectories` must be a sequence of PiecewisePolynomial; got {type(trajectories).__name__}"
        )
    trajectories = list(trajectories)
    if not trajectories:
        raise InvalidInputError("`trajectories` must hold at least one PiecewisePolynomial; got []")
    for i, p in enumerate(trajectories):
        if not isinstance(p, kind):
            raise InvalidInputError(
                f"`trajectories[{i}]` must be a PiecewisePolynomial; got {type(p).__name__}"
            )
    dims = {p.dimension for p in trajectories}
    if len(dims) > 1:
        raise InvalidInputError(
            f"`trajectories` must share one dimension; got {[p.dimension for p in trajectories]}"
        )
    for i in range(1, len(trajectories)):
        gap = trajectories[i].start_time - trajectories[i - 1].end_time
        if abs(gap) > tolerance:
            raise InvalidInputError(
                f"`trajectories[{i}]` starts at {describe(trajectories[i].start_time)} but trajectories[{i - 1}] ends at "
                f"{describe(trajectories[i - 1].end_time)}; shift it first"
            )
    degree = max(p.degree for p in trajectories)
    D = dims.pop()
    coef = np.concatenate(
        [np.pad(p.coefficients, ((0, 0), (0, degree - p.degree), (0, 0))) for p in trajectories]
    )
    breaks = np.concatenate([trajectories[0].breaks] + [p.breaks[1:] for p in trajectories[1:]])
    require_increasing("breaks", breaks)
    return breaks, coef.reshape(-1, degree + 1, D)


def ppoly_coefficients(coefficients: np.ndarray, axis) -> np.ndarray:
    """scipy ``PPoly.c`` of (M, degree + 1, D) ascending coefficients: (degree + 1, M, D),
    or (degree + 1, M) for one ``axis`` (an integer in [-D, D)), C-contiguous."""
    c = coefficients[:, ::-1, :].transpose(1, 0, 2)
    if axis is not None:
        D = coefficients.shape[2]
        if (
            isinstance(axis, bool | np.bool_)
            or not isinstance(axis, int | np.integer)
            or not (-D <= axis < D)
        ):
            raise InvalidInputError(
                f"`axis` must be an integer in [-{D}, {D}) for a trajectory with {D} axes; "
                f"got {describe(axis)}"
            )
        c = c[:, :, int(axis)]
    return np.ascontiguousarray(c)


def from_ppoly_arrays(ppoly) -> tuple[np.ndarray, np.ndarray]:
    """Breaks ``ppoly.x`` and ascending coefficients (M, k + 1, D) of a scipy ``PPoly``
    (``c`` of shape (k + 1, M) gives D = 1), checked finite; not yet validated further."""
    if not (hasattr(ppoly, "c") and hasattr(ppoly, "x")):
        raise InvalidInputError(
            f"`ppoly` must be a scipy.interpolate.PPoly; got {type(ppoly).__name__}"
        )
    c = as_float_array("ppoly.c", ppoly.c)
    x = as_float_array("ppoly.x", ppoly.x)
    if c.ndim == 2:
        c = c[:, :, None]
    if c.ndim != 3:
        raise InvalidInputError(f"`ppoly.c` must have 2 or 3 dimensions; got shape {c.shape}")
    return x, c[::-1].transpose(1, 0, 2)
