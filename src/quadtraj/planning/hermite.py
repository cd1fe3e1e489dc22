"""Constant matrices of the minimum-derivative problem in normalised time.

A segment of order ``r`` (degree ``2r - 1``) on ``[0, T]`` is written in normalised time
``s = tau / T`` as ``y(s) = sum_j c_j s**j``. Its Hermite data are the scaled end
derivatives ``h = [T**k x^(k)(0) for k < r] + [T**k x^(k)(T) for k < r]``, and

* ``c = V^{-1} h`` (Hermite interpolation),
* ``integral_0^T (x^(r))**2 dtau = T**(1 - 2r) * h^T G h`` with ``G = V^{-T} Q0 V^{-1}``,
  ``Q0[j, l] = j!/(j-r)! * l!/(l-r)! / (j + l - 2r + 1)``.

Every matrix depends on ``r`` alone; they are computed once in exact rational
arithmetic and rounded to float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import cache

import numpy as np

__all__: list[str] = []  # nothing here is user API (the names stay importable)


def _exact_inverse(a: list[list[Fraction]]) -> list[list[Fraction]]:
    n = len(a)
    aug = [row[:] + [Fraction(int(i == j)) for j in range(n)] for i, row in enumerate(a)]
    for col in range(n):
        pivot = next(r for r in range(col, n) if aug[r][col] != 0)
        aug[col], aug[pivot] = aug[pivot], aug[col]
        p = aug[col][col]
        aug[col] = [v / p for v in aug[col]]
        for r in range(n):
            if r != col and aug[r][col] != 0:
                f = aug[r][col]
                aug[r] = [v - f * w for v, w in zip(aug[r], aug[col], strict=True)]
    return [row[n:] for row in aug]


def _matmul(a, b):
    return [
        [sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))]
        for i in range(len(a))
    ]


@dataclass(frozen=True)
class HermiteTables:
    """Constant matrices for order ``r``; see the module notes. All float64."""

    order: int
    hermite_inverse: np.ndarray  # (2r, 2r): c = hermite_inverse @ h
    gram: np.ndarray  # (2r, 2r): G
    q0: np.ndarray  # (2r, 2r): cost of normalised coefficients
    end_derivative: np.ndarray  # (2r-1, 2r): y^(q)(1) = end_derivative[q] @ c


def _hermite_matrix(r: int) -> list[list[Fraction]]:
    """``V`` (2r, 2r), exact: Hermite data ``h = V c`` of normalised coefficients ``c``."""
    n = 2 * r
    v = [[Fraction(0)] * n for _ in range(n)]
    for k in range(r):
        v[k][k] = Fraction(math.factorial(k))
        for j in range(k, n):
            v[r + k][j] = Fraction(math.perm(j, k))
    return v


@cache
def hermite_tables(r: int) -> HermiteTables:
    """The constant matrices of order ``r`` (cached)."""
    n = 2 * r
    v = _hermite_matrix(r)
    vinv = _exact_inverse(v)
    q0 = [[Fraction(0)] * n for _ in range(n)]
    for j in range(r, n):
        for l in range(r, n):
            q0[j][l] = Fraction(math.perm(j, r) * math.perm(l, r), j + l - 2 * r + 1)
    vinv_t = [list(col) for col in zip(*vinv, strict=True)]
    gram = _matmul(_matmul(vinv_t, q0), vinv)
    end = np.array([[math.perm(j, q) for j in range(n)] for q in range(n - 1)], dtype=float)
    as_float = lambda m: np.array([[float(x) for x in row] for row in m])  # noqa: E731
    tables = HermiteTables(r, as_float(vinv), as_float(gram), as_float(q0), end)
    for arr in (tables.hermite_inverse, tables.gram, tables.q0, tables.end_derivative):
        arr.flags.writeable = False  # shared by every solve through the cache
    return tables


@cache
def duration_table(r: int) -> np.ndarray:
    """``N = V^{-1} diag(k) V`` (2r, 2r), exact then rounded: the rate of change of the
    normalised coefficients, ``T da/dT = N a``, when the duration changes at fixed
    physical end derivatives (``k`` the derivative order of each Hermite datum)."""
    v = _hermite_matrix(r)
    kv = [[Fraction(i % r) * x for x in row] for i, row in enumerate(v)]
    table = np.array([[float(x) for x in row] for row in _matmul(_exact_inverse(v), kv)])
    table.flags.writeable = False
    return table
