"""Time allocation under limits: the fastest (or cheapest) durations the vehicle can fly.

Over the segment durations ``T`` (in ``u = log T``) this solves

    minimise  sum_i T_i                      (time_weight=None: minimum time), or
              E(T) + K_tau * sum_i T_i       (energy plus weighted time)
    subject to  peak_{l,i}(T) <= bound_l      for every limit l and segment i
                (and trough_{thrust,i}(T) >= the lower thrust bound),
                lo_i <= T_i <= hi_i, adjacent durations within the planner's ratio limit,

where ``peak_{l,i}`` is the exact largest value of limit ``l`` on segment ``i`` of the
minimum-derivative trajectory at durations ``T`` (the critical-root evaluation of
:mod:`quadtraj.planning.limit_check`, every segment solved). The optimiser is scipy's
SLSQP (a sequential quadratic programme with the inequality constraints handled
natively). The objective's gradient is exact (``dE/dT`` from
:func:`quadtraj.planning.sensitivity.duration_gradient`). The constraint Jacobian uses
the envelope theorem: each extreme is found once per point (roots of its critical
polynomial) and, where the quantity's derivative along the segment vanishes, moves to
first order with the durations as the quantity at that fixed normalised time does; that
is differenced over one batch of plans (every duration stretched by ``exp(1e-7)``),
because the planner exposes no derivative of the trajectory itself. The start is ``initial``, the unconstrained
energy-time optimum of :func:`quadtraj.allocate_times` (with a time weight) or the
nfabian heuristic (minimum time), uniformly stretched to the limits by
:func:`scale_to_limits`, so every run starts feasible; the result is checked again exactly with :func:`check_limits` and, if
SLSQP's tolerance left a violation, stretched by the (tiny) factor that removes it.

The KKT report: the residual ``min_{lambda >= 0} |grad f - sum lambda_j grad c_j|_inf /
max_i T_i (|dE/dT_i| + K_tau)`` (``max_i T_i`` for minimum time; gradients in ``u``) over the active constraints (limits within 1e-6 of their bound, duration
bounds at their value), by non-negative least squares, with the multipliers.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, describe, readonly
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from .allocation_solver import (
    MAX_ITERATIONS,
    REFUSED,
    Bounds,
    ConvergenceStatus,
    Course,
    duration_bounds,
    duration_ratio_limit,
    within_ratio_limit,
)
from .initial_guess import limit_ratio, nfabian_durations, starting_durations
from .limit_check import LimitsReport, check_limits, limit_kinds, segment_extremes
from .limit_polynomials import SegmentTables
from .limits import Limits
from .plan import plan
from .problem import parse_order
from .result import PlanResult
from .sensitivity import duration_gradient
from .time_scaling import scale_to_limits

__all__ = ["LimitedAllocationResult", "allocate_times_under_limits"]

logger = logging.getLogger(__name__)

#: A limit constraint within this relative distance of its bound counts as active.
ACTIVE_TOLERANCE = 1e-6
_FD_STEP = 1e-7


@dataclass(frozen=True)
class LimitedAllocationResult:
    """Durations that meet the limits, their trajectory and the optimality report.

    Attributes
    ----------
    times, durations : ndarray
        Node times (n,) and segment durations (n - 1,), seconds.
    trajectory : PiecewisePolynomial
        The minimum-derivative trajectory at these durations.
    total_time : float
        ``sum(durations)``, s.
    energy : float
        Its minimum-derivative cost.
    objective : float
        ``total_time`` (minimum time) or ``energy + time_weight * total_time``.
    uniform_time : float
        The total time of the starting durations stretched uniformly to the limits
        (:func:`scale_to_limits`): what a single time scaling achieves, s.
    report : LimitsReport
        The exact check of the result (``report.ok``).
    active : tuple of str
        The active constraints, as ``"speed[2]"`` (limit and segment), ``"thrust_low[0]"``
        or ``"min_duration[1]"``.
    multipliers : ndarray
        Their non-negative multipliers (objective units, log-duration coordinates).
    kkt_residual : float
        Relative first-order residual (module notes).
    iterations, evaluations : int
        SLSQP iterations and trajectory solves.
    status, message : str
        ``"converged"`` when ``kkt_residual <= tol`` and the optimiser succeeded, else
        ``"not_converged"``; the optimiser's message.
    plan : PlanResult
        The planner's result at the returned durations.
    """

    times: np.ndarray
    durations: np.ndarray
    trajectory: PiecewisePolynomial
    total_time: float
    energy: float
    objective: float
    uniform_time: float
    report: LimitsReport
    active: tuple[str, ...]
    multipliers: np.ndarray
    kkt_residual: float
    iterations: int
    evaluations: int
    status: ConvergenceStatus
    message: str
    plan: PlanResult


class _Problem:
    """Objective and constraints at durations, cached per point."""

    def __init__(self, waypoints, order, kwargs, limits: Limits, weight, start_time) -> None:
        self.waypoints, self.order, self.kwargs = waypoints, order, kwargs
        self.kinds = limit_kinds(limits)
        m = waypoints.shape[0] - 1
        self.labels = [
            f"{k.name}{suffix}[{i}]"
            for k in self.kinds
            for suffix in ("", "_low")
            if suffix == "" or k.lower
            for i in range(m)
        ]
        self.gravity = limits.gravity
        self.weight = weight
        self.start_time = start_time
        self.count = 0
        self._cache: dict[bytes, tuple] = {}
        self.ratio_limit = duration_ratio_limit(parse_order(order))

    def times(self, t: np.ndarray) -> np.ndarray:
        return self.start_time + np.concatenate([[0.0], np.cumsum(t)])

    def at(self, t: np.ndarray):
        """``(PlanResult, constraints)``; ``(None, -1)`` where the planner refuses the ratio."""
        key = t.tobytes()
        if key not in self._cache:
            if len(self._cache) > 256:
                self._cache.clear()
            if not within_ratio_limit(t, self.ratio_limit):  # a trial step of the optimiser
                return None, np.full(len(self.labels), -1.0)
            result = plan(self.waypoints, self.times(t), self.order, **self.kwargs)
            self.count += 1
            tables = SegmentTables.from_trajectory(result.trajectory, self.gravity)
            cons, where = [], []
            for kind in self.kinds:
                hi, lo, s_hi, s_lo = segment_extremes(kind, tables, where=True)
                cons.append(1.0 - hi / kind.bound)
                where.append((kind, 1.0, s_hi))
                if kind.lower:
                    cons.append((lo - kind.lower) / kind.bound)
                    where.append((kind, -1.0, s_lo))
            self._cache[key] = (result, np.concatenate(cons), where)
        return self._cache[key][:2]

    def _at_points(self, coef: np.ndarray, dur: np.ndarray, where) -> np.ndarray:
        """The constraints of a batch of plans (B, M, n, D) at fixed points, (B, C)."""
        b, m = coef.shape[:2]
        starts = np.zeros(b * m)
        tables = SegmentTables.from_coefficients(
            coef.reshape(b * m, *coef.shape[2:]), starts, dur.ravel(), self.gravity, 1.0
        )
        out = []
        for kind, sign, s in where:
            with np.errstate(invalid="ignore", divide="ignore"):
                v = kind.measure(tables, np.tile(s, b)[:, None]).reshape(b, m)
            out.append(1.0 - v / kind.bound if sign > 0 else (v - kind.lower) / kind.bound)
        return np.concatenate(out, axis=1)

    def objective(self, t: np.ndarray) -> tuple[float, np.ndarray]:
        """``f`` and ``df/du`` (u = log T)."""
        if self.weight is None:
            return float(t.sum()), t.copy()
        result, _ = self.at(t)
        if result is None:  # refused trial point: a large value makes the line search step back
            return REFUSED, np.zeros_like(t)
        return float(result.cost + self.weight * t.sum()), t * (
            duration_gradient(result) + self.weight
        )

    def gradient_scale(self, t: np.ndarray) -> float:
        """``max_i T_i (|dE/dT_i| + K_tau)`` (or ``max T_i``): the KKT residual's unit."""
        if self.weight is None:
            return float(t.max())
        result, _ = self.at(t)
        return float((t * (np.abs(duration_gradient(result)) + self.weight)).max())

    def jacobian(self, t: np.ndarray) -> np.ndarray:
        """``dc/du``, shape (constraints, M), by the envelope theorem.

        Each constraint is an extreme of a limited quantity on a segment, attained at a
        segment end or an interior critical point, where its derivative along the segment
        vanishes: to first order it moves with the durations as the quantity *at that
        fixed normalised time* does. So the extremes are found once, at ``t``, and the
        derivative is the forward difference of the quantity at those points over one
        batch of plans (``t`` and each duration stretched by ``exp(1e-7)``), with no
        further root finding.
        """
        from .plan import plan_batch

        if not within_ratio_limit(t, self.ratio_limit):
            return np.zeros((len(self.labels), t.size))
        self.at(t)
        where = self._cache[t.tobytes()][2]
        m = t.size
        durations = np.vstack([t, t * np.exp(_FD_STEP * np.eye(m))])  # (m + 1, m)
        times = self.start_time + np.concatenate(
            [np.zeros((m + 1, 1)), np.cumsum(durations, axis=1)], axis=1
        )
        w = np.broadcast_to(self.waypoints, (m + 1, *self.waypoints.shape))
        batch = plan_batch(w, times, self.order, **self.kwargs)
        self.count += 1
        c = self._at_points(np.asarray(batch.coefficients), durations, where)
        return ((c[1:] - c[0]) / _FD_STEP).T


def _start(waypoints, limits, order, kwargs, initial, lo, hi, start_time, weight):
    """Feasible starting durations and the uniform-stretch total time.

    The shape (``initial``, else the unconstrained energy-time optimum when weighting the
    energy, else the nfabian heuristic) is stretched uniformly to the limits; with an
    energy objective a feasible shape is not sped up.
    """
    m = waypoints.shape[0] - 1
    if initial is None and weight is not None:
        shape = _energy_time_optimum(
            waypoints, order, kwargs, weight, Bounds(lo, hi, None, "none"), start_time
        )
    elif initial is None:  # kept within the planner's ratio limit, as allocate_times does
        shape = limit_ratio(
            nfabian_durations(waypoints[:, :3], 1.0, 1.0), duration_ratio_limit(parse_order(order))
        )
    else:
        shape = as_float_array("initial", initial, shape=(m,))
        if np.any(shape <= 0):
            raise InvalidInputError(f"`initial` must hold positive durations; got {shape.tolist()}")
    times = start_time + np.concatenate([[0.0], np.cumsum(shape)])
    traj = plan(waypoints, times, order, **kwargs).trajectory
    factor = scale_to_limits(traj, limits).factor
    uniform = float((shape * factor).sum())
    if weight is not None:
        factor = max(factor, 1.0)
    return np.clip(shape * factor, lo, hi), uniform


def _energy_time_optimum(waypoints, order, kwargs, weight, bounds, start_time) -> np.ndarray:
    """The durations (M,) minimising ``E + weight sum T`` in the bounds, without limits."""
    course = Course(waypoints, order, start_time=start_time, **kwargs)
    t0 = starting_durations(None, bounds, course, weight)
    t, run = course.optimise(weight, bounds, t0, tol=1e-6, maxiter=MAX_ITERATIONS)
    logger.debug(
        "allocate_times_under_limits: start from the energy-time optimum (%s)", run.message
    )
    return t


def allocate_times_under_limits(
    waypoints,
    limits: Limits,
    order="snap",
    *,
    time_weight: float | None = None,
    min_duration=None,
    max_duration=None,
    initial=None,
    start="rest",
    end="rest",
    derivatives: Mapping | None = None,
    start_time: float = 0.0,
    tol: float = 1e-6,
    max_iterations: int = 100,
) -> LimitedAllocationResult:
    """Segment durations of minimum total time (or energy + K_tau time) within the limits.

    Parameters
    ----------
    waypoints : array_like, shape (n, D)
        Waypoints (x, y, z in metres; a fourth column is the yaw, radians).
    limits : Limits
        The bounds every segment must meet for all time.
    order : {"jerk", "snap"} or int, optional
        The minimised derivative, as in :func:`quadtraj.plan`.
    time_weight : float, optional
        ``None`` (default) minimises the total time; a number ``K_tau >= 0`` minimises
        ``E + K_tau * sum T`` instead.
    min_duration, max_duration : float or array_like (n - 1,), optional
        Per-segment bounds, seconds (default the planner's supported range).
    initial : array_like (n - 1,), optional
        The shape of the starting durations (default the nfabian heuristic); it is
        stretched uniformly to the limits first.
    start, end, derivatives, start_time
        As in :func:`quadtraj.allocate_times`.
    tol : float, optional
        KKT residual for "converged".
    max_iterations : int, optional
        SLSQP iterations.

    Returns
    -------
    LimitedAllocationResult
        Feasible durations (checked exactly), the KKT report and the uniform-stretch time
        for comparison. See the module notes for the method.
    """
    from scipy.optimize import minimize

    w, time_weight = _checked_arguments(waypoints, limits, time_weight)
    m = w.shape[0] - 1
    lo, hi = duration_bounds(m, min_duration, max_duration)
    kwargs = {"start": start, "end": end, "derivatives": derivatives}
    t0, uniform = _start(w, limits, order, kwargs, initial, lo, hi, start_time, time_weight)
    prob = _Problem(w, order, kwargs, limits, time_weight, start_time)
    f0 = max(prob.objective(t0)[0], 1e-300)
    ratio = np.log(duration_ratio_limit(parse_order(order))) * (1 - 1e-9)
    diff = np.diff(np.eye(m), axis=0)
    cons = [_limit_constraints(prob)]
    if m > 1:  # |u_i - u_{i+1}| <= log(ratio limit), linear in u
        cons += [
            {"type": "ineq", "fun": lambda u: ratio - diff @ u, "jac": lambda u: -diff},
            {"type": "ineq", "fun": lambda u: ratio + diff @ u, "jac": lambda u: diff},
        ]

    def fun(u):
        f, g = prob.objective(np.exp(u))
        return f / f0, g / f0

    res = minimize(
        fun,
        np.log(t0),
        jac=True,
        method="SLSQP",
        constraints=cons,
        bounds=list(zip(np.log(lo), np.log(hi), strict=True)),
        options={"maxiter": max_iterations, "ftol": 1e-12},
    )
    t = np.clip(np.exp(res.x), lo, hi)
    return _finish(prob, t, lo, hi, uniform, res, tol, limits)


def _checked_arguments(waypoints, limits, time_weight) -> tuple[np.ndarray, float | None]:
    """The waypoints (n, D) and the time weight, checked, and the limits refused when
    the allocation cannot meet them."""
    w = as_float_array("waypoints", waypoints, ndim=2)
    if w.shape[0] < 2:
        raise InvalidInputError(f"`waypoints` must hold at least 2 points; got {w.shape[0]}")
    if not isinstance(limits, Limits) or not limits.names:
        raise InvalidInputError(
            f"`limits` must be a Limits with at least one bound; got {describe(limits)}"
        )
    if limits.rotor_thrust:
        raise InvalidInputError(
            "`limits.rotor_thrust`: the allocation does not constrain the per-rotor thrust; "
            "check its result with check_limits(..., vehicle)"
        )
    if time_weight is not None:
        time_weight = float(as_float_array("time_weight", time_weight, ndim=0))
        if time_weight < 0:
            raise InvalidInputError(f"`time_weight` must be >= 0; got {describe(time_weight)}")
    return w, time_weight


def _limit_constraints(prob: _Problem) -> dict:
    """The limit constraints ``c(u) >= 0`` with their finite-difference Jacobian."""
    return {
        "type": "ineq",
        "fun": lambda u: prob.at(np.exp(u))[1],
        "jac": lambda u: prob.jacobian(np.exp(u)),
    }


def _kkt(prob: _Problem, t, lo, hi) -> tuple[float, tuple[str, ...], np.ndarray]:
    from scipy.optimize import nnls

    _, g = prob.objective(t)
    _, c = prob.at(t)
    jac = prob.jacobian(t)
    act = np.nonzero(c <= ACTIVE_TOLERANCE)[0]
    cols = [jac[j] for j in act]
    names = [prob.labels[j] for j in act]
    for i in range(t.size):  # active duration bounds: +e_i (lower) or -e_i (upper)
        if t[i] <= lo[i] * (1 + 1e-9):
            cols.append(np.eye(t.size)[i])
            names.append(f"min_duration[{i}]")
        if t[i] >= hi[i] * (1 - 1e-9):
            cols.append(-np.eye(t.size)[i])
            names.append(f"max_duration[{i}]")
    scale = max(prob.gradient_scale(t), 1e-300)
    if not cols:
        return float(np.abs(g).max()) / scale, (), np.zeros(0)
    a = np.column_stack(cols)
    lam, _ = nnls(a, g)
    return float(np.abs(g - a @ lam).max()) / scale, tuple(names), lam


def _finish(prob, t, lo, hi, uniform, res, tol, limits) -> LimitedAllocationResult:
    result, _ = prob.at(t)
    report = check_limits(result.trajectory, limits)
    if not report.ok:  # SLSQP's tolerance: stretch by the tiny factor that removes it
        factor = scale_to_limits(result.trajectory, limits).factor
        t = np.clip(t * max(factor, 1.0), lo, hi)
        result, _ = prob.at(t)
        report = check_limits(result.trajectory, limits)
    residual, active, lam = _kkt(prob, t, lo, hi)
    status: ConvergenceStatus = (
        "converged" if residual <= tol and res.success and report.ok else "not_converged"
    )
    if status != "converged":
        logger.warning("allocate_times_under_limits: KKT residual %.3g (%s)", residual, res.message)
    f, _ = prob.objective(t)
    return LimitedAllocationResult(
        times=readonly(prob.times(t)),
        durations=readonly(t.copy()),
        trajectory=result.trajectory,
        total_time=float(t.sum()),
        energy=float(result.cost),
        objective=float(f),
        uniform_time=uniform,
        report=report,
        active=active,
        multipliers=readonly(lam),
        kkt_residual=residual,
        iterations=int(res.nit),
        evaluations=prob.count,
        status=status,
        message=str(res.message),
        plan=result,
    )
