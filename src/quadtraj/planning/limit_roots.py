"""Real roots on [0, 1] of the limit polynomials, skipping those that provably have none.

The exact checks of :mod:`quadtraj.planning.limit_check` need every real root in
``[0, 1]`` of many polynomials in normalised time: the critical polynomials (extrema)
and the crossing polynomials (ends of violation intervals). A polynomial whose
Bernstein coefficients share one sign has none (the compiled Bernstein subdivision of
``cpp/include/quadtraj/unit_roots.hpp`` tests that first).
"""

from __future__ import annotations

import numpy as np

from ..errors import NumericalError
from ..roots import real_roots_unit_interval

__all__: list[str] = []  # nothing here is user API (the names stay importable)


def roots_on_segments(p: np.ndarray) -> np.ndarray:
    """Real roots in [0, 1] of ``M`` polynomials (M, n), NaN-padded, shape (M, C).

    One call to :func:`unit_roots`, whose first test on each row is the signs of its
    Bernstein coefficients on [0, 1]: a row whose coefficients share one sign is a
    positive combination of non-negative basis functions, has no root there, and costs
    that conversion only.
    """
    n = p.shape[1]
    if n < 2 or p.shape[0] == 0:
        return np.full((p.shape[0], max(n - 1, 1)), np.nan)
    return unit_roots(p)


def unit_roots(p: np.ndarray) -> np.ndarray:
    """Every real root in [0, 1] of the polynomials ``p`` (M, n), ascending coefficients.

    Bernstein subdivision in the compiled core (``cpp/include/quadtraj/unit_roots.hpp``):
    intervals are halved until the sign changes of the Bernstein coefficients prove one
    root (then refined to full precision) or none; an interval where the polynomial is
    zero up to rounding gives its midpoint as a candidate. Every odd number of sign changes
    on an interval is found, so no crossing and no extremum is missed (two roots closer
    than rounding can resolve, where ``p`` stays below its rounding level, may be reported
    as one or none: the quantity is flat there to that level).

    Returns
    -------
    ndarray, shape (M, C)
        Ascending, NaN-padded, ``C >= n - 1``.
    """
    from .. import _core

    if not np.all(np.isfinite(p)):
        raise NumericalError("a limit polynomial has a non-finite coefficient")
    width = 2 * p.shape[1]
    out = _core.unit_interval_roots(np.ascontiguousarray(p, dtype=float), width)
    full = ~np.isnan(out[:, -1])
    if full.any():  # more candidates than room (clusters): add the eigenvalue roots too
        extra = np.full((p.shape[0], p.shape[1] - 1), np.nan)
        extra[full] = real_roots_unit_interval(p[full])
        out = np.sort(np.concatenate([out, extra], axis=1), axis=1)
    used = int((~np.isnan(out)).sum(axis=1).max(initial=0))
    return out[:, : max(used, p.shape[1] - 1, 1)]
