"""Time allocation: choosing the segment durations of a minimum-derivative trajectory.

The problem (the paper's Section IV, Eq. 4): over the durations ``T_i`` of the ``M``
segments, minimise

    J(T) = E(T) + K_tau * sum_i T_i,

where ``E(T)`` is the optimal minimum-derivative cost (``plan(...).cost``) at those
durations, subject to ``lo_i <= T_i <= hi_i`` and, optionally, ``sum_i T_i = S`` (the
paper's fixed ``t_f``) or ``sum_i T_i <= S``.

Method
------
The exact gradient ``dE/dT`` comes from the envelope theorem in O(M)
(:func:`quadtraj.planning.sensitivity.duration_gradient`). The durations are optimised
by projected Newton steps with a finite-difference Hessian of that gradient (dense on
short courses, banded on long ones), in one call of the compiled core; see
:mod:`quadtraj.planning.allocation_solver`. The returned KKT residual is computed
independently of the optimiser from the exact gradient of a validated solve
(:func:`kkt_residual`), and a fixed total is met exactly.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, describe, readonly, require_positive_int
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from .allocation_solver import (
    MAX_ITERATIONS,
    Bounds,
    ConvergenceStatus,
    Course,
    OptimiserRun,
    duration_bounds,
    kkt_residual,
    total_constraint,
)
from .initial_guess import starting_durations
from .min_time import allocate_times_under_limits
from .result import PlanResult
from .sensitivity import duration_gradient

__all__ = ["AllocationResult", "allocate_times"]

logger = logging.getLogger(__name__)

#: Relative KKT residual below which :func:`allocate_times` reports "converged".
KKT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class AllocationResult:
    """Optimal segment durations and the trajectory they give.

    Attributes
    ----------
    times : ndarray, shape (n,)
        Node times, seconds, starting at ``start_time``.
    durations : ndarray, shape (n - 1,)
        Segment durations, seconds.
    trajectory : PiecewisePolynomial
        The minimum-derivative trajectory at these durations.
    energy : float
        ``E``, the minimum-derivative cost (units**2 / s**(2r-1)).
    objective : float
        ``E + time_weight * sum(durations)``, units of ``E``.
    kkt_residual : float
        Relative first-order optimality residual (see :func:`kkt_residual`).
    iterations : int
        Newton steps of the optimiser.
    evaluations : int
        Trajectory solves (cost and gradient evaluations).
    status : str
        ``"converged"`` when ``kkt_residual <= tol`` (default :data:`KKT_TOLERANCE`),
        else ``"not_converged"``.
    message : str
        The optimiser's last message.
    plan : PlanResult
        The planner's full result at the returned durations.
    """

    times: np.ndarray
    durations: np.ndarray
    trajectory: PiecewisePolynomial
    energy: float
    objective: float
    kkt_residual: float
    iterations: int
    evaluations: int
    status: ConvergenceStatus
    message: str
    plan: PlanResult


def allocate_times(
    waypoints,
    order="snap",
    time_weight: float = 1.0,
    min_duration=None,
    max_duration=None,
    total_duration: float | None = None,
    max_total_duration: float | None = None,
    *,
    initial=None,
    start="rest",
    end="rest",
    derivatives: Mapping | None = None,
    start_time: float = 0.0,
    tol: float = KKT_TOLERANCE,
    max_iterations: int | None = None,
    limits=None,
) -> AllocationResult:
    """Minimise energy plus weighted total time over the segment durations.

    Solves ``min_T E(T) + time_weight * sum(T)`` subject to per-segment bounds and an
    optional fixed total or upper bound on it, where ``E(T)`` is the optimal
    minimum-derivative cost of :func:`quadtraj.plan` at the node times ``T`` define
    (the paper's Eq. 4 with ``K_tau = time_weight``). See the module notes for the
    gradient and the optimiser.

    Parameters
    ----------
    waypoints : array_like, shape (n, D)
        Waypoints, one row per node (metres; radians for a yaw column).
    order : {"jerk", "snap"} or int, optional
        The minimised derivative, as in :func:`quadtraj.plan`. Default "snap".
    time_weight : float, optional
        ``K_tau >= 0``, the price of one second in units of the energy. Default 1.
    min_duration, max_duration : float or array_like of shape (n - 1,), optional
        Bounds on every segment's duration, seconds. Default: the planner's supported
        range ``[MIN_DURATION, MAX_DURATION]`` of :mod:`quadtraj.planning.problem`.
    total_duration : float, optional
        Fix ``sum(T)``, seconds (the paper's ``t_f - t_0``). The time term is then
        constant and only the energy is minimised.
    max_total_duration : float, optional
        An upper bound on ``sum(T)``, seconds.
    initial : array_like of shape (n - 1,) or {"nfabian", "trapezoid", "constant_speed"}, optional
        Starting durations (inside the bounds), or a heuristic from
        :mod:`quadtraj.planning.initial_guess` whose overall scale is then set to the
        optimum of the time trade-off (or to the fixed total). Default "nfabian".
    start, end, derivatives
        Boundary and interior derivative constraints, as in :func:`quadtraj.plan`.
    start_time : float, optional
        Time of the first node, seconds. Default 0.
    tol : float, optional
        KKT residual below which the result is "converged". Default 1e-6.
    max_iterations : int, optional
        Limit on the optimiser's Newton steps, a positive integer (default
        :data:`MAX_ITERATIONS`).
    limits : quadtraj.Limits, optional
        Bounds every segment must meet for all time. The problem is then solved by
        :func:`quadtraj.planning.min_time.allocate_times_under_limits` (``time_weight=None``
        minimises the total time) and its :class:`LimitedAllocationResult` is returned;
        a total or its bound cannot be combined with limits.

    Returns
    -------
    AllocationResult
        Node times, durations, trajectory, energy, objective, KKT residual, iterations
        and status. A result that misses ``tol`` is returned with status
        "not_converged" and a logged warning.

    Raises
    ------
    InvalidInputError
        Bad waypoints or boundary conditions (as :func:`quadtraj.plan`), non-positive or
        out-of-range bounds, a minimum above its maximum, a negative time weight, or no
        time price, no total and no upper bound (the energy then falls forever).
    InfeasibleError
        The bounds cannot meet the total: ``sum(min_duration) > total`` or
        ``sum(max_duration) < total_duration``.

    Notes
    -----
    The planner accepts adjacent durations whose ratio is at most its accuracy limit
    (``MAX_DURATION_RATIO`` of :mod:`quadtraj.planning.problem`: 1e4 for minimum snap,
    1e5 for minimum jerk, 10 for orders 7 and 8); the optimiser does not cross that
    limit, so a course whose optimum lies beyond it (a very short segment next to a very
    long one) ends "not_converged" next to the limit.

    Examples
    --------
    >>> res = allocate_times([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], time_weight=1.0)
    >>> res.status, bool(res.kkt_residual < 1e-6)
    ('converged', True)
    """
    if limits is not None:
        return _under_limits(
            waypoints,
            order,
            time_weight,
            (min_duration, max_duration, total_duration, max_total_duration),
            initial,
            {"start": start, "end": end, "derivatives": derivatives},
            start_time,
            tol,
            max_iterations,
            limits,
        )
    w, weight, bounds = _validated_problem(
        waypoints, time_weight, min_duration, max_duration, total_duration, max_total_duration
    )
    tol = float(as_float_array("tol", tol, ndim=0))
    if not tol > 0:
        raise InvalidInputError(f"`tol` must be positive; got {describe(tol)}")
    t_start = float(as_float_array("start_time", start_time, ndim=0))
    course = Course(w, order, start, end, derivatives, t_start)
    t0 = starting_durations(initial, bounds, course, weight)
    maxiter = (
        MAX_ITERATIONS
        if max_iterations is None
        else require_positive_int("max_iterations", max_iterations)
    )
    t, run = course.optimise(weight, bounds, t0, tol=tol, maxiter=maxiter)
    return _finish(course, weight, t, bounds, run, tol)


def _validated_problem(
    waypoints, time_weight, min_duration, max_duration, total_duration, max_total_duration
) -> tuple[np.ndarray, float, Bounds]:
    """The waypoints (n, D), the time weight and the bounds, checked."""
    w = as_float_array("waypoints", waypoints, ndim=2)
    if w.shape[0] < 2:
        raise InvalidInputError(f"`waypoints` must hold at least 2 points; got {w.shape[0]}")
    weight = float(as_float_array("time_weight", time_weight, ndim=0))
    if weight < 0:
        raise InvalidInputError(f"`time_weight` must be >= 0; got {describe(time_weight)}")
    lo, hi = duration_bounds(w.shape[0] - 1, min_duration, max_duration)
    total, kind = total_constraint(lo, hi, total_duration, max_total_duration)
    if weight == 0 and kind == "none" and max_duration is None:
        raise InvalidInputError(
            "`time_weight`=0 with no total and no `max_duration` has no minimiser: "
            "the energy decreases as the durations grow"
        )
    return w, weight, Bounds(lo, hi, total, kind)


def _under_limits(
    waypoints, order, weight, totals, initial, conditions, start_time, tol, max_iterations, limits
):
    """``allocate_times(..., limits=...)``: the limited problem of :mod:`.min_time`."""
    lo, hi, total, max_total = totals
    if total is not None or max_total is not None:
        raise InvalidInputError(
            "`limits` cannot be combined with `total_duration` or `max_total_duration`; got "
            f"{describe(total)} and {describe(max_total)}"
        )
    if isinstance(initial, str) and initial != "nfabian":
        raise InvalidInputError(
            f"with `limits`, `initial` must be durations or 'nfabian'; got {describe(initial)}"
        )
    return allocate_times_under_limits(
        waypoints,
        limits,
        order,
        time_weight=weight,
        min_duration=lo,
        max_duration=hi,
        initial=None if isinstance(initial, str) else initial,
        start_time=start_time,
        tol=tol,
        max_iterations=100
        if max_iterations is None
        else require_positive_int("max_iterations", max_iterations),
        **conditions,
    )


def _finish(
    course: Course, weight: float, t: np.ndarray, bounds: Bounds, run: OptimiserRun, tol: float
) -> AllocationResult:
    """The result at ``t``: a validated solve, its KKT residual and status."""
    result = course.plan(t)
    residual, _ = kkt_residual(
        duration_gradient(result), weight, t, bounds.lo, bounds.hi, bounds.total, bounds.kind
    )
    status: ConvergenceStatus = "converged" if residual <= tol else "not_converged"
    if status != "converged":
        logger.warning(
            "allocate_times stopped with KKT residual %.3g > tol %.3g after %d iterations (%s)",
            residual,
            tol,
            run.iterations,
            run.message,
        )
    return AllocationResult(
        times=readonly(course.times(t)),
        durations=readonly(np.array(t, dtype=float)),
        trajectory=result.trajectory,
        energy=float(result.cost),
        objective=float(result.cost + weight * t.sum()),
        kkt_residual=float(residual),
        iterations=run.iterations,
        evaluations=run.evaluations + course.count,
        status=status,
        message=run.message,
        plan=result,
    )
