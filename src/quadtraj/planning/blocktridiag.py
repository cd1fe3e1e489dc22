"""Batched solves of symmetric positive definite block-tridiagonal systems.

One system has ``n`` blocks of size ``m``::

    A_0 x_0 + C_0 x_1                         = b_0
    C_{i-1}^T x_{i-1} + A_i x_i + C_i x_{i+1} = b_i
    C_{n-2}^T x_{n-2} + A_{n-1} x_{n-1}       = b_{n-1}

It is solved by block cyclic reduction: the odd blocks are eliminated with small
Cholesky solves, which leaves a system of the same form in the even blocks, half the
size; at the end the odd blocks are recovered by back substitution. For SPD systems this
is Cholesky in the odd-even ordering, and as stable.

Arrays are *component-major*: block entries first, blocks last, e.g. ``a`` has shape
``(m, m, n)`` (any batch axes may stand between, ``(m, m, B, n)``). Every operation is
then a numpy call on contiguous vectors over all blocks of a level, O(m^3 log n) calls
and O(n m^3) arithmetic in all, with no per-block Python or LAPACK overhead.
"""

from __future__ import annotations

import numpy as np

from ..errors import NumericalError

__all__ = ["cholesky_solve", "solve_block_tridiagonal"]


def _cholesky(a: np.ndarray) -> tuple[dict, list]:
    """Lower Cholesky factors of stacked SPD blocks ``a`` (m, m, ...), entry by entry."""
    m = a.shape[0]
    low: dict[tuple[int, int], np.ndarray] = {}
    inv_diag = []
    for j in range(m):
        s = a[j, j].copy()
        for l in range(j):
            s -= low[j, l] * low[j, l]
        if not np.all(s > 0):
            raise NumericalError(
                "the minimum-derivative Hessian is not positive definite; the constraints "
                "may leave the trajectory undetermined"
            )
        inv = 1.0 / np.sqrt(s)
        inv_diag.append(inv)
        for i in range(j + 1, m):
            s = a[i, j].copy()
            for l in range(j):
                s -= low[i, l] * low[j, l]
            low[i, j] = s * inv
    return low, inv_diag


def _substitute(factor: tuple[dict, list], b: np.ndarray) -> np.ndarray:
    """Solve ``L L^T x = b`` for ``b`` (m, w, ...) with a factor from :func:`_cholesky`."""
    low, inv_diag = factor
    m = len(inv_diag)
    y = b.copy()
    for j in range(m):
        for l in range(j):
            y[j] -= low[j, l] * y[l]
        y[j] *= inv_diag[j]
    for j in range(m - 1, -1, -1):
        for l in range(j + 1, m):
            y[j] -= low[l, j] * y[l]
        y[j] *= inv_diag[j]
    return y


def cholesky_solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``a x = b`` for stacked small SPD matrices, component-major.

    Parameters
    ----------
    a : ndarray, shape (m, m, ...)
        Symmetric positive definite blocks (the lower triangle is read).
    b : ndarray, shape (m, w, ...)

    Raises
    ------
    NumericalError
        If a block is not positive definite.
    """
    return _substitute(_cholesky(a), b)


def _product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Blockwise ``p @ q`` for component-major stacks (i, l, ...) and (l, j, ...)."""
    return np.einsum("il...,lj...->ij...", p, q)


def _transpose(p: np.ndarray) -> np.ndarray:
    return np.swapaxes(p, 0, 1)


def solve_block_tridiagonal(a: np.ndarray, c: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve SPD block-tridiagonal systems by block cyclic reduction.

    Parameters
    ----------
    a : ndarray, shape (m, m, ..., n)
        Symmetric diagonal blocks.
    c : ndarray, shape (m, m, ..., n - 1)
        ``c[..., i]`` couples block row ``i`` to block column ``i + 1``.
    b : ndarray, shape (m, w, ..., n)
        Right-hand sides.

    Returns
    -------
    ndarray, shape (m, w, ..., n)
    """
    levels = []
    n = a.shape[-1]
    while n > 1:
        k, ke = n // 2, (n + 1) // 2  # odd and even block counts
        factor = _cholesky(np.ascontiguousarray(a[..., 1::2]))
        c_left = np.ascontiguousarray(c[..., 0::2][..., :k])  # C_{i-1}, odd i; = C_j, even j
        c_right = np.zeros_like(c_left)  # C_i for odd i (zero past the end)
        c_right[..., : (n - 1) // 2] = c[..., 1::2]
        xl = _substitute(factor, _transpose(c_left))
        xr = _substitute(factor, c_right)
        xb = _substitute(factor, np.ascontiguousarray(b[..., 1::2]))
        a_even = a[..., 0::2].copy()  # copies: updated in place below
        b_even = b[..., 0::2].copy()
        a_even[..., :k] -= _product(c_left, xl)
        b_even[..., :k] -= _product(c_left, xb)
        c_prev = _transpose(c_right[..., : ke - 1])  # C_{j-1}^T for even j >= 2
        a_even[..., 1:] -= _product(c_prev, xr[..., : ke - 1])
        b_even[..., 1:] -= _product(c_prev, xb[..., : ke - 1])
        c = -_product(c_left[..., : ke - 1], xr[..., : ke - 1])
        levels.append((xl, xr, xb))
        a, b, n = a_even, b_even, ke
    x = cholesky_solve(a, b)
    for xl, xr, xb in reversed(levels):
        k = xb.shape[-1]
        x_odd = xb - _product(xl, x[..., :k])
        nr = x.shape[-1] - 1  # odd blocks with an even right neighbour
        x_odd[..., :nr] -= _product(xr[..., :nr], x[..., 1 : nr + 1])
        full = np.empty((*x.shape[:-1], x.shape[-1] + k))
        full[..., 0::2] = x
        full[..., 1::2] = x_odd
        x = full
    return x
