"""The planning entry points: ``plan`` and ``plan_batch``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import cast

import numpy as np

from .. import _core
from .._checks import MAX_ARRAY_SIZE, as_float_array
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from .problem import (
    MAX_DURATION,
    MAX_DURATION_RATIO,
    MIN_DURATION,
    EndCondition,
    MinimumDerivativeProblem,
    Order,
    order_number,
)
from .result import BatchPlanResult, PlanResult, new_plan_result
from .solver import RESIDUAL_TOLERANCE, solve

__all__ = ["plan", "plan_batch"]


def plan(
    waypoints,
    times,
    order: Order = "snap",
    *,
    start: EndCondition = "rest",
    end: EndCondition = "rest",
    derivatives: Mapping | None = None,
) -> PlanResult:
    """Plan the minimum-jerk or minimum-snap trajectory through waypoints.

    Parameters
    ----------
    waypoints : array_like, shape (n, D) or (n,)
        Points to pass, one row per node (x, y, z in metres and yaw in radians is
        typical; any D works, each axis independent). A flat list such as the
        paper's ``[0, 2, 3, 1]`` is one axis, shape (n, 1).
    times : array_like, shape (n,)
        Strictly increasing node times, seconds (the paper's ``[0, 1, 3, 5]``).
    order : {"jerk", "snap"} or int, optional
        Minimised derivative r: "jerk" (3, quintic segments), "snap" (4, septic segments,
        the default) or an integer 1..8 (degree 2r - 1).
    start, end : "rest", "free" or mapping, optional
        End conditions; see :class:`MinimumDerivativeProblem`. Default rest to rest.
        ``start={1: [1, 0, 0]}`` starts at 1 m/s along x with every higher derivative zero.
    derivatives : mapping, optional
        Interior constraints ``{node: {k: value}}``, e.g. ``{2: {1: [0, 1, 0]}}`` passes
        node 2 at 1 m/s along y.

    Returns
    -------
    PlanResult
        ``.trajectory`` (a :class:`~quadtraj.PiecewisePolynomial`), ``.cost``,
        ``.residual`` and the node derivatives.

    Raises
    ------
    InvalidInputError
        Malformed input (see :class:`MinimumDerivativeProblem`); complex, boolean,
        masked or text arrays included.
    NumericalError
        The solve lost accuracy, or its coefficients or cost overflow float64 (the
        waypoint scale does not fit the durations).

    Examples
    --------
    The paper's first case (Eqs. 9-10), minimum snap:

    >>> import numpy as np
    >>> import quadtraj
    >>> nodes = np.array([0.0, 2.0, 3.0, 1.0])
    >>> result = quadtraj.plan(np.tile(nodes[:, None], 4), [0, 1, 3, 5], order="snap")
    >>> result.trajectory(1.0).round(12).tolist()
    [2.0, 2.0, 2.0, 2.0]

    One axis from a flat list:

    >>> quadtraj.plan([0, 2, 3, 1], [0, 1, 3, 5]).trajectory.dimension
    1
    """
    fast = _plan_fast(waypoints, times, order, start, end, derivatives)
    if fast is not None:
        return fast
    waypoints = _one_axis_as_column(waypoints)
    problem = MinimumDerivativeProblem(
        waypoints, times, order, start=start, end=end, derivatives=derivatives
    )
    if problem.batched:
        raise InvalidInputError(
            f"`waypoints` must have shape (n, D) for `plan`; got {problem.waypoints.shape} "
            "(use `plan_batch` for a batch)"
        )
    return cast(PlanResult, solve(problem))  # not batched (checked above)


_ENDS = {"rest": False, "free": True}  # end condition -> every derivative free


def _plan_fast(waypoints, times, order, start, end, derivatives) -> PlanResult | None:
    """The common form of ``plan`` (float64 arrays, rest or free ends, nothing else) in
    one compiled call, or None: then the validated path solves it or names the problem.

    The compiled call declines (None) whatever the validated path would refuse or check
    further, so both paths accept the same problems and return the same numbers.
    """
    r = order_number(order)
    if (
        r is None
        or derivatives is not None
        or type(waypoints) is not np.ndarray
        or type(times) is not np.ndarray
        or type(start) is not str
        or type(end) is not str
        or start not in _ENDS
        or end not in _ENDS
        or waypoints.dtype != np.float64
        or times.dtype != np.float64
        or waypoints.ndim != 2
        or times.ndim != 1
        or waypoints.size > MAX_ARRAY_SIZE
    ):
        return None
    out = _core.plan_one(
        r,
        times,
        waypoints,
        _ENDS[start],
        _ENDS[end],
        MIN_DURATION,
        MAX_DURATION,
        MAX_DURATION_RATIO[r],
        RESIDUAL_TOLERANCE,
    )
    if out is None:
        return None
    breaks, coef, cost_axes, cost, residual, nodes = out
    trajectory = PiecewisePolynomial.construct_fast(breaks, coef)
    return new_plan_result(trajectory, r, cost, cost_axes, residual, nodes)


def _one_axis_as_column(waypoints):
    """A flat sequence of numbers (n,) as one axis (n, 1), read with the strict check."""
    arr = as_float_array("waypoints", waypoints)
    return arr[:, None] if arr.ndim == 1 else arr


def plan_batch(
    waypoints,
    times,
    order: Order = "snap",
    *,
    start: EndCondition = "rest",
    end: EndCondition = "rest",
    derivatives: Mapping | None = None,
) -> BatchPlanResult:
    """Plan many problems of one size in one vectorised solve.

    Parameters
    ----------
    waypoints : array_like, shape (B, n, D)
        ``B`` problems of ``n`` waypoints each.
    times : array_like, shape (n,) or (B, n)
        Node times shared by all problems, or per problem, seconds.
    order, start, end, derivatives
        As in :func:`plan`; fixed derivative values may have shape (D,) or (B, D).

    Returns
    -------
    BatchPlanResult
        Arrays of coefficients, costs and residuals; ``result[b]`` is one PlanResult.
    """
    w = as_float_array("waypoints", waypoints, ndim=(2, 3))
    if w.ndim != 3:
        raise InvalidInputError(
            f"`waypoints` must have shape (B, n, D) for `plan_batch`; got {w.shape}"
        )
    if w.shape[0] == 0:
        raise InvalidInputError(f"`waypoints` must hold at least one problem; got shape {w.shape}")
    problem = MinimumDerivativeProblem(
        w, times, order, start=start, end=end, derivatives=derivatives
    )
    return cast(BatchPlanResult, solve(problem))  # batched: waypoints are (B, n, D)
