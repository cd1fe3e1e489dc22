"""Result types of the minimum-derivative solve."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError, NumericalError
from ..polynomial import PiecewisePolynomial

__all__ = ["BatchPlanResult", "PlanResult"]


@dataclass(frozen=True)
class PlanResult:
    """A planned trajectory with its diagnostics.

    Attributes
    ----------
    trajectory : PiecewisePolynomial
        The optimal piecewise polynomial (degree 2r - 1, one axis per waypoint column).
    order : int
        The minimised derivative r (3 jerk, 4 snap).
    cost : float
        ``sum_d integral (x_d^(r))**2 dt``, the paper's ``p^T Q p`` (units**2 / s**(2r-1)).
    cost_per_axis : ndarray, shape (D,)
        The same integral for each axis.
    residual : float
        The solve's estimate of its relative error, dimensionless: the largest relative
        jump at the nodes of the derivatives ``r .. 2r - 2`` that optimality makes
        continuous, or the last refinement correction, depending on the formulation (see
        :mod:`quadtraj.planning.solver`). Waypoints and derivatives ``0 .. r - 1`` are
        shared node data and hold by construction.
    node_derivatives : ndarray, shape (n, r, D)
        Derivatives 0 .. r-1 of the trajectory at every node.
    """

    trajectory: PiecewisePolynomial
    order: int
    cost: float
    cost_per_axis: np.ndarray
    residual: float
    node_derivatives: np.ndarray


@dataclass(frozen=True)
class BatchPlanResult:
    """Many planned trajectories of one size, as arrays.

    Attributes
    ----------
    order : int
        The minimised derivative r.
    breaks : ndarray, shape (B, M + 1)
        Node times per problem, seconds.
    coefficients : ndarray, shape (B, M, 2r, D)
        Ascending local-time coefficients, as in :class:`PiecewisePolynomial`.
    cost_per_axis : ndarray, shape (B, D)
        Cost of each problem and axis.
    residual : ndarray, shape (B,)
        Relative residual of each problem (see :class:`PlanResult`).
    node_derivatives : ndarray, shape (B, n, r, D)
        Derivatives 0 .. r-1 at the nodes.
    """

    order: int
    breaks: np.ndarray
    coefficients: np.ndarray
    cost_per_axis: np.ndarray
    residual: np.ndarray
    node_derivatives: np.ndarray

    @property
    def cost(self) -> np.ndarray:
        """Cost of each problem summed over axes, shape (B,)."""
        return self.cost_per_axis.sum(axis=1)

    def __len__(self) -> int:
        return self.coefficients.shape[0]

    def __getitem__(self, b: int) -> PlanResult:
        """The ``b``-th problem's result as a :class:`PlanResult`."""
        B = len(self)
        if isinstance(b, bool) or not isinstance(b, int | np.integer) or not -B <= b < B:
            raise InvalidInputError(
                f"batch index must be an integer in [-{B}, {B}); got {describe(b)}"
            )
        traj = PiecewisePolynomial.construct_fast(
            np.array(self.breaks[b], dtype=float),
            np.array(self.coefficients[b], dtype=float),
            verify=True,
        )
        return PlanResult(
            trajectory=traj,
            order=self.order,
            cost=float(self.cost_per_axis[b].sum()),
            cost_per_axis=self.cost_per_axis[b],
            residual=float(self.residual[b]),
            node_derivatives=self.node_derivatives[b],
        )


def scale_error(times: np.ndarray, waypoints: np.ndarray, what: str) -> NumericalError:
    """The error for a solve whose outputs overflow: the waypoints are too large for the
    durations (or the durations too short for the waypoints)."""
    dur = np.diff(times, axis=-1)
    span = float(np.abs(waypoints).max())
    return NumericalError(
        f"the planned {what} is not finite in float64: the waypoint scale (largest "
        f"|waypoint| {span:.3g}) does not fit the durations ({float(dur.min()):.3g}.."
        f"{float(dur.max()):.3g} s); rescale the waypoints or lengthen the durations"
    )
