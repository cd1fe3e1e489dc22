"""Batched algebra of short polynomials: many segments at once, ascending coefficients.

The exact limit checks work on one polynomial (or polynomial 3-vector) per segment of a
trajectory, in normalised time ``s in [0, 1]``. This module holds the operations they
need on stacks of them: products, sums over components and cross products (in the
compiled core, ``cpp/include/quadtraj/limit_products.hpp``, row by row), derivatives,
values, Bernstein bounds on ``[0, 1]`` and the change of variable to sub-intervals.
Arrays are ``(M, n)`` for ``M`` scalar polynomials of ``n`` coefficients and
``(M, n, A)`` for ``M`` polynomial ``A``-vectors.
"""

from __future__ import annotations

import math

import numpy as np

__all__: list[str] = []  # nothing here is user API (the names stay importable)


def poly_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Products of ``M`` pairs of polynomials, (M, na) * (M, nb) -> (M, na + nb - 1)."""
    from .. import _core

    return _core.poly_products(_contiguous(a), _contiguous(b))


def poly_dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Sum over the last axis of products: (M, n, A) . (M, m, A) -> (M, n + m - 1)."""
    from .. import _core

    return _core.poly_dots(_contiguous(x), _contiguous(y))


def poly_cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Cross products of polynomial 3-vectors (M, n, 3) x (M, m, 3) -> (M, n + m - 1, 3)."""
    from .. import _core

    return _core.poly_crosses(_contiguous(x), _contiguous(y))


def _contiguous(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def poly_add(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a + b`` for ``M`` pairs of polynomials of any lengths -> (M, max(na, nb))."""
    n = max(a.shape[1], b.shape[1])
    out = np.zeros((a.shape[0], n))
    out[:, : a.shape[1]] += a
    out[:, : b.shape[1]] += b
    return out


def poly_derivative(a: np.ndarray) -> np.ndarray:
    """d/ds of ``M`` polynomials (M, n) -> (M, max(n - 1, 1))."""
    if a.shape[1] == 1:
        return np.zeros_like(a)
    return a[:, 1:] * np.arange(1, a.shape[1], dtype=float)


def poly_add_constant(a: np.ndarray, c: float) -> np.ndarray:
    """``a + c`` for ``M`` polynomials."""
    out = a.copy()
    out[:, 0] += c
    return out


_BERNSTEIN: dict[int, np.ndarray] = {}


def bernstein_range(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of ``M`` polynomials (M, n) on ``s in [0, 1]``, shape (M,) each.

    The smallest and largest Bernstein coefficients bound a polynomial on the unit
    interval (the convex-hull property): ``b_k = sum_{j <= k} C(k, j) / C(n, j) a_j``.
    """
    b = bernstein_matrix(a.shape[1]) @ a.T  # (n, M): reduced along its long rows (fast)
    return b.min(axis=0), b.max(axis=0)


def bernstein_matrix(n: int) -> np.ndarray:
    """(n, n): Bernstein coefficients on [0, 1] = this @ ascending power coefficients."""
    if n not in _BERNSTEIN:
        w = np.zeros((n, n))
        for k in range(n):
            for j in range(k + 1):
                w[k, j] = math.comb(k, j) / math.comb(n - 1, j)
        _BERNSTEIN[n] = w
    return _BERNSTEIN[n]


def poly_values(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Values of (M, n) or (M, n, A) polynomials at (M, C) points -> (M, C) or (M, C, A).

    Horner's rule in the compiled core; at ``s = 1`` the same additions as summing the
    coefficients from the highest down.
    """
    from .. import _core

    if c.ndim == 2:
        return _core.poly_values(_contiguous(c[:, :, None]), _contiguous(s))[:, :, 0]
    return _core.poly_values(_contiguous(c), _contiguous(s))


def sum_last(x: np.ndarray) -> np.ndarray:
    """Sum over a short last axis (numpy's own reduction is slow along it)."""
    out = x[..., 0].copy()
    for d in range(1, x.shape[-1]):
        out += x[..., d]
    return out


_SPLIT: dict[tuple[int, int], np.ndarray] = {}


def split_matrices(n: int, parts: int) -> np.ndarray:
    """(parts, n, n): coefficients of ``p((i + u) / parts)`` in ``u`` from those of ``p(s)``."""
    key = (n, parts)
    if key not in _SPLIT:
        out = np.zeros((parts, n, n))
        h = 1.0 / parts
        for i in range(parts):
            a = i * h
            for j in range(n):
                for k in range(j, n):
                    out[i, j, k] = math.comb(k, j) * a ** (k - j) * h**j
        _SPLIT[key] = out
    return _SPLIT[key]
