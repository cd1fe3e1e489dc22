"""Real roots of many polynomials at once, on the unit interval.

Used wherever an exact extremum or crossing time is needed (extrema and norms of a
trajectory, hoop-plane crossings): the polynomials are written in normalised time
``s in [0, 1]`` so the companion matrices stay well scaled.
"""

from __future__ import annotations

import numpy as np

__all__: list[str] = []  # nothing here is user API (the names stay importable)


def real_roots_unit_interval(c: np.ndarray) -> np.ndarray:
    """Real roots in ``[0, 1]`` of many polynomials at once.

    Parameters
    ----------
    c : ndarray, shape (N, m + 1)
        Ascending coefficients of ``N`` polynomials in ``s``.

    Returns
    -------
    ndarray, shape (N, m)
        The real roots that lie in ``[0, 1]``, NaN-padded. Roots are eigenvalues of the
        companion matrices (batched by effective degree); a root whose imaginary part is
        within 1e-7 of zero counts as real, which can only add harmless candidates.
    """
    n, width = c.shape
    m = width - 1
    out = np.full((n, max(m, 1)), np.nan)
    if m < 1 or n == 0:
        return out
    mag = np.ascontiguousarray(np.abs(c).T)  # (m + 1, N): reduced along its long rows (fast)
    scale = mag.max(axis=0)
    significant = mag > 1e-12 * scale
    # effective degree: index of the highest significant coefficient (-1: zero polynomial)
    eff = np.full(n, -1)
    for j in range(width):
        eff[significant[j]] = j
    for d in range(1, m + 1):
        rows = np.nonzero(eff == d)[0]
        if rows.size == 0:
            continue
        monic = c[rows, :d] / c[rows, d : d + 1]
        comp = np.zeros((rows.size, d, d))
        if d > 1:
            comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
        comp[:, :, -1] = -monic
        roots = np.linalg.eigvals(comp)
        real = np.abs(roots.imag) <= 1e-7 * (1.0 + np.abs(roots.real))
        vals = roots.real
        keep = real & (vals >= -1e-12) & (vals <= 1.0 + 1e-12)
        out[rows, :d] = np.where(keep, np.clip(vals, 0.0, 1.0), np.nan)
    return out
