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
in log coordinates, by SLSQP on courses of up to five segments and by L-BFGS-B on
longer ones (one augmented-Lagrangian round for a fixed total), and then polished by
projected Newton steps with a banded finite-difference Hessian; see
:mod:`quadtraj.planning.allocation_solver`. The returned KKT residual is computed
independently of the optimiser from the exact gradient (:func:`kkt_residual`), and the
total is met exactly.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, describe, readonly, require_positive_int
from ..errors import InfeasibleError, InvalidInputError
from ..polynomial import PiecewisePolynomial
from .allocation_solver import (
    ConvergenceStatus,
    Energy,
    fit_total,
    kkt_residual,
    optimise,
)
from .initial_guess import segment_lengths
from .problem import MAX_DURATION, MIN_DURATION
from .result import PlanResult

__all__ = ["KKT_TOLERANCE", "AllocationResult", "allocate_times", "kkt_residual"]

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
        Iterations of the first stage (SLSQP or L-BFGS-B) plus Newton polish steps.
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


def duration_bounds(m: int, min_duration, max_duration) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment bounds (M,), validated; defaults are the planner's supported range."""

    def resolve(name: str, value, default: float) -> np.ndarray:
        if value is None:
            return np.full(m, default)
        arr = as_float_array(name, value, ndim=(0, 1))
        if arr.ndim == 1 and arr.shape != (m,):
            raise InvalidInputError(
                f"`{name}` must be a number or have shape ({m},); got {arr.shape}"
            )
        arr = np.broadcast_to(arr, (m,)).astype(float)
        if np.any(arr <= 0):
            i = int(np.argmax(arr <= 0))
            raise InvalidInputError(f"`{name}` must be positive; {name}[{i}]={float(arr[i])!r} s")
        bad = (arr < MIN_DURATION) | (arr > MAX_DURATION)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InvalidInputError(
                f"`{name}[{i}]`={float(arr[i])!r} s is outside the planner's supported range "
                f"[{MIN_DURATION:g}, {MAX_DURATION:g}] s"
            )
        return arr

    lo = resolve("min_duration", min_duration, MIN_DURATION)
    hi = resolve("max_duration", max_duration, MAX_DURATION)
    if np.any(lo > hi):
        i = int(np.argmax(lo > hi))
        raise InvalidInputError(
            f"`min_duration` exceeds `max_duration` for segment {i}: {float(lo[i])!r} s > {float(hi[i])!r} s"
        )
    return lo, hi


def total_constraint(lo, hi, total_duration, max_total_duration) -> tuple[float | None, str]:
    """The validated total and its kind ("none", "equal" or "upper"), as gates use it too."""
    if total_duration is not None and max_total_duration is not None:
        raise InvalidInputError(
            "give at most one of `total_duration` and `max_total_duration`; got "
            f"{total_duration!r} and {max_total_duration!r}"
        )
    if total_duration is None and max_total_duration is None:
        return None, "none"
    name = "total_duration" if total_duration is not None else "max_total_duration"
    value = total_duration if total_duration is not None else max_total_duration
    s = float(as_float_array(name, value, ndim=0))
    if s <= 0:
        raise InvalidInputError(f"`{name}` must be positive; got {describe(value)} s")
    if lo.sum() > s * (1.0 + 1e-12):
        raise InfeasibleError(
            f"the sum of the minimum durations, {float(lo.sum())!r} s, exceeds `{name}`={s!r} s"
        )
    if total_duration is not None and hi.sum() < s * (1.0 - 1e-12):
        raise InfeasibleError(
            f"the sum of the maximum durations, {float(hi.sum())!r} s, is below `total_duration`={s!r} s"
        )
    return s, "equal" if total_duration is not None else "upper"


_INITIAL_NAMES = ("nfabian", "trapezoid", "constant_speed")


def limit_ratio(shape: np.ndarray, limit: float) -> np.ndarray:
    """Raise short durations so adjacent ones differ by at most ``sqrt(limit)``.

    Keeps a heuristic starting point well inside the planner's accepted ratio; the
    optimiser is then free to move up to the limit itself.
    """
    step = np.sqrt(limit)
    out = shape.copy()
    for i in range(1, out.size):
        out[i] = max(out[i], out[i - 1] / step)
    for i in range(out.size - 2, -1, -1):
        out[i] = max(out[i], out[i + 1] / step)
    return out


def _initial_durations(initial, waypoints, lo, hi, total, kind, energy, weight) -> np.ndarray:
    """The starting durations: a user array as given, or a named heuristic rescaled."""
    from . import initial_guess

    m = lo.size
    if initial is not None and not isinstance(initial, str):
        t0 = as_float_array("initial", initial, shape=(m,))
        if np.any(t0 < lo) or np.any(t0 > hi):
            i = int(np.argmax((t0 < lo) | (t0 > hi)))
            raise InvalidInputError(
                f"`initial[{i}]`={float(t0[i])!r} s lies outside its bounds [{float(lo[i])!r}, {float(hi[i])!r}] s"
            )
        if not energy.admissible(t0):
            ratio = np.maximum(t0[1:] / t0[:-1], t0[:-1] / t0[1:])
            i = int(np.argmax(ratio))
            raise InvalidInputError(
                f"`initial`: adjacent durations initial[{i}]={float(t0[i])!r} s and "
                f"initial[{i + 1}]={float(t0[i + 1])!r} s differ by more than the planner's "
                f"limit factor {energy.ratio_limit:g} for order {energy.order}"
            )
        return t0
    name = "nfabian" if initial is None else initial
    if name not in _INITIAL_NAMES:
        raise InvalidInputError(
            f"`initial` must be durations of shape ({m},) or one of {_INITIAL_NAMES}; "
            f"got {describe(initial)}"
        )
    # lengths in the position axes only: a heading column (radians) is not a distance
    d = segment_lengths(np.asarray(waypoints, dtype=float)[:, :3])
    floor = 1e-3 * d.max() if d.max() > 0 else 1.0
    pts = np.concatenate([[0.0], np.cumsum(np.maximum(d, floor))])[:, None]
    if name == "nfabian":
        shape = initial_guess.nfabian_durations(pts, 1.0, 1.0)
    elif name == "trapezoid":
        shape = initial_guess.trapezoidal_durations(pts, 1.0, 1.0)
    else:
        shape = initial_guess.constant_speed_durations(pts, 1.0)
    shape = limit_ratio(shape, energy.ratio_limit)
    if kind == "equal":
        return fit_total(shape, lo, hi, total)
    # the scale minimising a**(1-2r) E + w a S when E is homogeneous (zero fixed derivatives)
    t0 = fit_total(shape, lo, hi, float(np.clip(shape.sum(), lo.sum(), hi.sum())))
    _, e0, _ = energy(t0)
    if weight > 0 and e0 > 0:
        r = energy.order
        scale = ((2 * r - 1) * e0 / (weight * t0.sum())) ** (1.0 / (2 * r))
        target = float(np.clip(scale * t0.sum(), lo.sum(), hi.sum()))
        if kind == "upper":
            target = min(target, total)
        t0 = fit_total(shape, lo, hi, target)
    elif kind == "upper":
        t0 = fit_total(shape, lo, hi, min(total, t0.sum()))
    return t0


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
        Iteration limit of the first stage's SLSQP or of each L-BFGS-B round, a positive
        integer (default ``max(200, 5 (n - 1))``).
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
    (30 for minimum snap); the optimiser does not cross that limit, so a course whose
    optimum lies beyond it (a very short segment next to a very long one) ends
    "not_converged" next to the limit. Minimum jerk allows ratios up to 300.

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
            min_duration,
            max_duration,
            total_duration,
            max_total_duration,
            initial,
            start,
            end,
            derivatives,
            start_time,
            tol,
            max_iterations,
            limits,
        )
    w = as_float_array("waypoints", waypoints, ndim=2)
    if w.shape[0] < 2:
        raise InvalidInputError(f"`waypoints` must hold at least 2 points; got {w.shape[0]}")
    weight = float(as_float_array("time_weight", time_weight, ndim=0))
    if weight < 0:
        raise InvalidInputError(f"`time_weight` must be >= 0; got {describe(time_weight)}")
    m = w.shape[0] - 1
    lo, hi = duration_bounds(m, min_duration, max_duration)
    total, kind = total_constraint(lo, hi, total_duration, max_total_duration)
    if weight == 0 and kind == "none" and max_duration is None:
        raise InvalidInputError(
            "`time_weight`=0 with no total and no `max_duration` has no minimiser: "
            "the energy decreases as the durations grow"
        )
    tol = float(as_float_array("tol", tol, ndim=0))
    if not tol > 0:
        raise InvalidInputError(f"`tol` must be positive; got {describe(tol)}")
    t_start = float(as_float_array("start_time", start_time, ndim=0))
    energy = Energy(w, order, start, end, derivatives, t_start)
    t0 = _initial_durations(initial, w, lo, hi, total, kind, energy, weight)
    maxiter = (
        max(200, 5 * m)
        if max_iterations is None
        else require_positive_int("max_iterations", max_iterations)
    )
    t, run = optimise(energy, weight, lo, hi, t0, total, kind, tol=tol, maxiter=maxiter)
    return _finish(energy, weight, t, lo, hi, total, kind, run, tol)


def _under_limits(
    waypoints,
    order,
    weight,
    lo,
    hi,
    total,
    max_total,
    initial,
    start,
    end,
    derivatives,
    start_time,
    tol,
    max_iterations,
    limits,
):
    """``allocate_times(..., limits=...)``: the limited problem of :mod:`.min_time`."""
    from .min_time import allocate_times_under_limits

    if total is not None or max_total is not None:
        raise InvalidInputError(
            "`limits` cannot be combined with `total_duration` or `max_total_duration`; got "
            f"{total!r} and {max_total!r}"
        )
    if isinstance(initial, str) and initial != "nfabian":
        raise InvalidInputError(
            f"with `limits`, `initial` must be durations or 'nfabian'; got {initial!r}"
        )
    return allocate_times_under_limits(
        waypoints,
        limits,
        order,
        time_weight=weight,
        min_duration=lo,
        max_duration=hi,
        initial=None if isinstance(initial, str) else initial,
        start=start,
        end=end,
        derivatives=derivatives,
        start_time=start_time,
        tol=tol,
        max_iterations=100
        if max_iterations is None
        else require_positive_int("max_iterations", max_iterations),
    )


def _finish(energy, weight, t, lo, hi, total, kind, run, tol) -> AllocationResult:
    result, e, de = energy(t)
    residual, _ = kkt_residual(de, weight, t, lo, hi, total, kind)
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
        times=readonly(energy.times(t)),
        durations=readonly(np.array(t, dtype=float)),
        trajectory=result.trajectory,
        energy=float(e),
        objective=float(e + weight * t.sum()),
        kkt_residual=float(residual),
        iterations=run.iterations,
        evaluations=energy.count,
        status=status,
        message=run.message,
        plan=result,
    )
