"""Sensitivities of the minimum-derivative cost to the durations and the waypoints.

The planner parametrises segment ``i`` by its Hermite data: the physical derivatives
``0 .. r-1`` at its two nodes (``PlanResult.node_derivatives``). In these variables the
waypoints, continuity and fixed derivatives do not depend on the durations, so by the
envelope theorem the derivative of the optimal cost ``E`` with respect to any problem
parameter is the partial derivative of the cost at fixed optimal node derivatives.
For the duration of segment ``i`` (cost ``T**(1-2r) h^T G h``, ``h_k = T**k d_k``,
``G`` the Hermite Gram matrix of :mod:`quadtraj.planning.hermite`):

    dE/dT_i = T_i**(-2r) * sum_d [(1 - 2r) h^T G h + 2 (K h)^T G h],   K = diag(k),

and for the waypoint ``w_j`` (slot 0 of the segments starting at ``j`` and slot ``r`` of
the segment ending there) ``dE/dw_j = 2 T**(1-2r) (G h)[slot]`` summed over both segments.
Each costs O(M r^2) after one solve.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from .hermite import duration_table, hermite_tables
from .result import PlanResult

__all__ = ["duration_gradient", "waypoint_gradient"]


def _hermite_data(result: PlanResult) -> tuple[np.ndarray, np.ndarray]:
    """Scaled Hermite data ``h`` (M, 2r, D) and the durations (M,) of a plan."""
    r = result.order
    dur = np.diff(result.trajectory.breaks)
    nodes = result.node_derivatives
    scale = dur[:, None] ** np.arange(r)
    h = np.concatenate([nodes[:-1] * scale[..., None], nodes[1:] * scale[..., None]], axis=1)
    return h, dur


def duration_gradient(result: PlanResult) -> np.ndarray:
    """Exact gradient of the optimal cost with respect to the segment durations.

    Parameters
    ----------
    result : PlanResult
        A solved plan (its node derivatives are the optimal Hermite data).

    Returns
    -------
    ndarray, shape (M,)
        ``dE/dT_i`` in units**2 / s**(2r), holding the waypoints and the fixed
        derivatives constant. See the module notes for the formula; computed in the
        compiled core from the normalised coefficients ``a`` of each segment as
        ``T**(-2r) [(1 - 2r) a^T Q0 a + 2 a^T Q0 N a]`` with ``N`` of
        :func:`~quadtraj.planning.hermite.duration_table`.
    """
    traj = result.trajectory
    coef = np.ascontiguousarray(traj.coefficients, dtype=float)  # no copy: already C order
    return _core.duration_gradient(np.diff(traj.breaks), coef, duration_table(result.order))


def waypoint_gradient(result: PlanResult) -> np.ndarray:
    """Exact gradient of the optimal cost with respect to the waypoints.

    Parameters
    ----------
    result : PlanResult
        A solved plan.

    Returns
    -------
    ndarray, shape (n, D)
        ``dE/dw_j`` at fixed node times and fixed derivatives (units / s**(2r-1)).
    """
    r = result.order
    h, dur = _hermite_data(result)
    gh = np.matmul(hermite_tables(r).gram, h)
    w = 2.0 * dur[:, None] ** (1 - 2 * r)
    out = np.zeros(result.node_derivatives[:, 0, :].shape)
    out[:-1] += w * gh[:, 0, :]
    out[1:] += w * gh[:, r, :]
    return out
