"""The planning entry points: ``plan`` and ``plan_batch``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import cast

from .. import _core
from .._checks import MAX_ARRAY_SIZE, as_float_array
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from .problem import (
    MAX_DURATION,
    MAX_DURATION_RATIO,
    MIN_DURATION,
    ORDER_NAMES,
    EndCondition,
    MinimumDerivativeProblem,
    Order,
)
from .result import BatchPlanResult, PlanResult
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
    if derivatives is None:  # the common form, solved and returned by one compiled call
        fast = _core.plan_result(order, times, waypoints, start, end)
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


# plan's compiled fast path (cpp/bindings/planning.cpp, plan_result) takes float64 arrays
# with rest or free ends and nothing else, and declines (None) whatever the validated path
# would refuse or check further, so both paths accept the same problems and return the
# same numbers. It makes the PiecewisePolynomial itself as construct_fast does, and the
# PlanResult with its fields written into the instance's __dict__ (a frozen dataclass's
# __init__ sets them one by one through object.__setattr__), from these classes and limits.
_core.register_plan_result(
    PiecewisePolynomial,
    PlanResult,
    dict(ORDER_NAMES),
    MIN_DURATION,
    MAX_DURATION,
    [MAX_DURATION_RATIO[r] for r in range(1, 9)],
    RESIDUAL_TOLERANCE,
    MAX_ARRAY_SIZE,
)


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
