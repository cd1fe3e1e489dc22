"""The numerical core of time allocation: its constraints, the KKT residual and the optimiser.

The optimiser runs in the compiled core (``cpp/include/quadtraj/allocation.hpp``), one call
per allocation with the GIL released: a projected (active-set) Newton method in the log
durations ``u = log T`` (the cost behaves like ``T**(1-2r)``, so steps in ``u`` are better
scaled), the same at every course length.

- Each evaluation solves the minimum-derivative problem (the planner's compiled solve, one
  reused workspace, no re-validation: the problem is validated once here) and takes the
  exact gradient ``dE/dT`` by the envelope theorem
  (:func:`quadtraj.planning.sensitivity.duration_gradient`).
- With no fixed total, a secant search on the common time scale comes first, started at
  the optimum of the homogeneous model ``E ~ a**(1-2r)`` (exact rest to rest): a few
  solves that bring a poor start to the right scale.
- The Hessian is approximated by coloured forward differences of that gradient (Curtis,
  Powell and Reid, 1974): columns ``2b + 1`` apart share one perturbation, so ``2b + 1``
  solves give every entry within ``b`` of the diagonal; on courses of up to ``2b + 1``
  segments every column is perturbed alone and the Hessian is dense. The true Hessian is
  dense, its entries decaying by about half per step away from the diagonal (measured at
  minimum snap): ``b = HESSIAN_BAND`` near the optimum, and a tridiagonal one (3 solves)
  while the KKT residual is above 0.3, until six of its steps on the total in a row fail
  to halve the residual (on courses pressed against their total it crawls). It is
  symmetrised, takes the curvature of the total in ``u`` (its multiplier on the diagonal),
  is scaled to a unit diagonal and is shifted when not positive definite.
- Segments on a bound whose multiplier pushes outwards stay there; the others take the
  Newton step, bordered by the linearised total when it is fixed or when its upper bound
  is reached (released when the border's multiplier is negative). A segment on a bound
  whose Newton step points out of the box is held there too, and the step is solved again
  without it (Bertsekas, 1982): clipped by the projection instead, such a step can turn
  the arc away from descent.
- The step is searched along the projection arc (the box, then a common factor of the free
  durations for the total) from the full step (shortened so that no duration changes by
  more than a factor ``e**3``: where the energy is nearly flat along a segment its Newton
  step is huge) down by halves, accepted on sufficient
  decrease of the objective, or, where the objective changes only at rounding level, when
  the KKT residual decreases. The Hessian is kept for the next step while a full step at
  least halves the KKT residual (or, with the tridiagonal one, lowers the objective by a
  percent).

The loop stops when the KKT residual (:func:`kkt_residual`) drops to a tenth of the
tolerance, when no step along the arc is accepted, or at the iteration limit. The
result's residual is then computed again here from a validated solve.

The planner refuses adjacent durations whose ratio exceeds its accuracy limit
(``MAX_DURATION_RATIO``, 1e4 for minimum snap). That limit is not modelled as a
constraint: a trial point beyond it is refused (the search halves its step), and so is a
trial point whose solve fails its checks; a course whose optimum lies beyond the limit
ends "not_converged" near it, with a logged warning, rather than with an error.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, cast

import numpy as np

from .. import _core
from .._checks import as_float_array, describe
from ..errors import InfeasibleError, InvalidInputError, NumericalError
from .hermite import duration_table
from .problem import (
    MAX_DURATION,
    MAX_DURATION_RATIO,
    MIN_DURATION,
    MinimumDerivativeProblem,
    parse_order,
)
from .result import PlanResult
from .solver import RESIDUAL_TOLERANCE, solve

__all__: list[str] = []

ConvergenceStatus = Literal["converged", "not_converged"]
"""The status of an optimised result: its KKT residual met the tolerance, or not."""

#: Half-bandwidth of the finite-difference Hessian near the optimum (dense up to
#: ``2 HESSIAN_BAND + 1`` segments). Measured (solves at 10 / 100 / 1000 random-walk
#: segments): b = 3: 43 / 258 / 616, 4: 38 / 126 / 311, 6: 39 / 88 / 116, 8: 39 / 95 / 120.
HESSIAN_BAND = 6

#: Default limit on the Newton steps of an allocation (long courses held by many bounds or
#: by their total can need more than 100: measured 116 and 131 at 60 segments).
MAX_ITERATIONS = 300

#: Scaled objective returned by the Python optimisers (limits, hoops) for a trial point
#: the planner would refuse: a large value makes their line search step back.
REFUSED = 1e10

_TOTAL_KINDS = {"none": 0, "equal": 1, "upper": 2}
_STOPS = (
    "the KKT residual met the target",
    "no step along the search arc lowered the objective",
    "a difference step would cross the planner's duration-ratio limit",
    "iteration limit reached",
    "every segment is held by an active bound",
    "the solve at the starting durations failed its checks",
)


def kkt_residual(
    energy_gradient,
    time_weight: float,
    durations,
    lower,
    upper,
    total: float | None = None,
    total_kind: str = "none",
    *,
    active_tol: float = 1e-9,
) -> tuple[float, float]:
    """Relative KKT residual of a point of the box-and-sum constrained problem.

    With ``g = dE/dT + time_weight`` and the constraints ``lower <= T <= upper`` and
    ``sum T = total`` (``total_kind="equal"``), ``sum T <= total`` ("upper") or none
    ("none"), the KKT conditions read ``g + nu = mu_lower - mu_upper`` with
    ``mu >= 0`` zero off the active bounds (a bound is active within the relative
    tolerance ``active_tol``). The residual is the largest violation, minimised over the
    total's multiplier ``nu`` (free for "equal", ``nu >= 0`` when "upper" is active,
    0 otherwise), divided by ``max |dE/dT| + time_weight``: a dimensionless number, 0
    at an exact KKT point.

    Parameters
    ----------
    energy_gradient : array_like, shape (M,)
        ``dE/dT``, e.g. from :func:`duration_gradient`.
    time_weight : float
        ``K_tau``, units of E per second.
    durations, lower, upper : array_like, shape (M,)
        The point and its bounds, seconds.
    total : float, optional
        The total-duration constraint's value, seconds.
    total_kind : {"none", "equal", "upper"}
        The kind of total-duration constraint.

    Returns
    -------
    residual : float
        The relative residual.
    nu : float
        The minimising multiplier of the total constraint (units of E per second).
    """
    de = np.asarray(energy_gradient, dtype=float)
    g = de + time_weight
    t = np.asarray(durations, dtype=float)
    at_lo = t <= np.asarray(lower) * (1.0 + active_tol)
    at_hi = t >= np.asarray(upper) * (1.0 - active_tol)

    # every violation is one of max(0, -(g_i + nu)) (lower side: free or at a lower
    # bound) and max(0, g_i + nu) (upper side: free or at an upper bound), so the worst
    # is max(0, A - nu, B + nu), minimised exactly at nu = (A - B) / 2
    # a segment with lo == hi is at both bounds and on neither side
    lower_side = ~at_hi
    upper_side = ~at_lo
    a = float((-g[lower_side]).max(initial=-np.inf))
    b = float(g[upper_side].max(initial=-np.inf))

    def violation(nu: float) -> float:
        return max(0.0, a - nu, b + nu)

    scale = float(np.abs(de).max(initial=0.0)) + float(time_weight)
    scale = scale if scale > 0 else 1.0
    active = total_kind == "equal" or (
        total_kind == "upper" and total is not None and t.sum() >= total * (1.0 - active_tol)
    )
    nu = 0.0
    if active and np.isfinite(a) and np.isfinite(b):
        nu = 0.5 * (a - b)
    elif active:  # one side empty: any nu far enough removes its violations
        nu = a if np.isfinite(a) else (-b if np.isfinite(b) else 0.0)
    if total_kind == "upper":
        nu = max(nu, 0.0)
    return violation(nu) / scale, nu


def duration_ratio_limit(order: int) -> float:
    """The planner's largest accepted ratio of adjacent durations for order ``r``."""
    limit = MAX_DURATION_RATIO
    return float(limit[order]) if isinstance(limit, Mapping) else float(limit)


def within_ratio_limit(durations: np.ndarray, limit: float) -> bool:
    """Whether adjacent ``durations`` differ by at most the factor ``limit`` (the planner's)."""
    if durations.size < 2:
        return True
    ratio = np.maximum(durations[1:] / durations[:-1], durations[:-1] / durations[1:])
    return bool(ratio.max() <= limit * (1.0 - 1e-12))


def fit_total(shape: np.ndarray, lo, hi, total: float) -> np.ndarray:
    """``clip(a * shape, lo, hi)`` with the scale ``a`` that makes the sum ``total``.

    All bounds (or all upper bounds) when even they miss ``total``; computed in the
    compiled core (bisection on ``log a``, then ``a`` solved exactly on the clipped set).
    """
    f = np.ascontiguousarray
    return _core.fit_total(f(shape, dtype=float), f(lo, dtype=float), f(hi, dtype=float), total)


def duration_bounds(m: int, min_duration, max_duration) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment bounds (M,), validated; defaults are the planner's supported range."""

    def resolve(name: str, value, default: float) -> np.ndarray:
        if value is None:
            return np.full(m, default)
        if type(value) is float and MIN_DURATION <= value <= MAX_DURATION:  # the common case
            return np.full(m, value)
        arr = as_float_array(name, value, ndim=(0, 1))
        if arr.ndim == 1 and arr.shape != (m,):
            raise InvalidInputError(
                f"`{name}` must be a number or have shape ({m},); got {arr.shape}"
            )
        arr = np.broadcast_to(arr, (m,)).astype(float)
        if np.any(arr <= 0):
            i = int(np.argmax(arr <= 0))
            raise InvalidInputError(
                f"`{name}` must be positive; {name}[{i}]={describe(float(arr[i]))} s"
            )
        bad = (arr < MIN_DURATION) | (arr > MAX_DURATION)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InvalidInputError(
                f"`{name}[{i}]`={describe(float(arr[i]))} s is outside the planner's supported range "
                f"[{MIN_DURATION:g}, {MAX_DURATION:g}] s"
            )
        return arr

    lo = resolve("min_duration", min_duration, MIN_DURATION)
    hi = resolve("max_duration", max_duration, MAX_DURATION)
    if np.any(lo > hi):
        i = int(np.argmax(lo > hi))
        raise InvalidInputError(
            f"`min_duration` exceeds `max_duration` for segment {i}: {describe(float(lo[i]))} s > {describe(float(hi[i]))} s"
        )
    return lo, hi


def total_constraint(lo, hi, total_duration, max_total_duration) -> tuple[float | None, str]:
    """The validated total and its kind ("none", "equal" or "upper"), as gates use it too."""
    if total_duration is not None and max_total_duration is not None:
        raise InvalidInputError(
            "give at most one of `total_duration` and `max_total_duration`; got "
            f"{describe(total_duration)} and {describe(max_total_duration)}"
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
            f"the sum of the minimum durations, {describe(float(lo.sum()))} s, exceeds `{name}`={describe(s)} s"
        )
    if total_duration is not None and hi.sum() < s * (1.0 - 1e-12):
        raise InfeasibleError(
            f"the sum of the maximum durations, {describe(float(hi.sum()))} s, is below `total_duration`={describe(s)} s"
        )
    return s, "equal" if total_duration is not None else "upper"


@dataclass(frozen=True)
class OptimiserRun:
    """What one optimisation did.

    Attributes
    ----------
    iterations : int
        Newton steps taken.
    evaluations : int
        Trajectory solves in the compiled loop.
    hessians : int
        Finite-difference Hessians formed.
    message : str
        Why the loop stopped.
    """

    iterations: int
    evaluations: int
    hessians: int
    message: str


@dataclass(frozen=True)
class Bounds:
    """The constraints of one allocation, validated.

    Attributes
    ----------
    lo, hi : ndarray, shape (M,)
        Per-segment bounds, s.
    total : float or None
        The total's value, s.
    kind : {"none", "equal", "upper"}
        The kind of total constraint.
    """

    lo: np.ndarray
    hi: np.ndarray
    total: float | None
    kind: str


class Course:
    """The minimum-derivative problem of one allocation, validated once and re-timed.

    Parameters
    ----------
    waypoints : ndarray, shape (n, D)
        The waypoints (validated float array).
    order, start, end, derivatives
        As in :func:`quadtraj.plan`.
    start_time : float
        Time of the first node, s.
    """

    def __init__(self, waypoints, order, start, end, derivatives, start_time: float) -> None:
        self.waypoints = waypoints
        self.order_arg = order
        self.order = parse_order(order)
        self.conditions = {"start": start, "end": end, "derivatives": derivatives}
        self.start_time = start_time
        self.ratio_limit = duration_ratio_limit(self.order)
        self.count = 0  # validated solves made here
        self._problem: MinimumDerivativeProblem | None = None

    def times(self, durations: np.ndarray) -> np.ndarray:
        """Node times (n,) of these durations, s."""
        return self.start_time + np.concatenate([[0.0], np.cumsum(durations)])

    def admissible(self, durations: np.ndarray) -> bool:
        """Whether the planner accepts these durations (its adjacent-ratio limit)."""
        return within_ratio_limit(durations, self.ratio_limit)

    def plan(self, durations: np.ndarray) -> PlanResult:
        """The validated, checked solve at these durations (the first one parses the problem)."""
        if self._problem is None:
            self._problem = MinimumDerivativeProblem(
                self.waypoints, self.times(durations), self.order_arg, **self.conditions
            )
            problem = self._problem
        else:
            problem = self._problem.with_durations(durations)
        self.count += 1
        return cast(PlanResult, solve(problem))  # a single problem, never a batch

    def optimise(
        self, weight: float, bounds: Bounds, t0: np.ndarray, *, tol: float, maxiter: int
    ) -> tuple[np.ndarray, OptimiserRun]:
        """The compiled Newton loop from ``t0`` (admissible, in the box, on a fixed total).

        Returns the durations (M,), s, and the run's bookkeeping; raises
        :class:`~quadtraj.errors.NumericalError` when the solve at ``t0`` fails its checks.
        """
        if self._problem is None:
            self._problem = MinimumDerivativeProblem(
                self.waypoints, self.times(t0), self.order_arg, **self.conditions
            )
        data = self._problem.solver_arrays()
        t, stop, iterations, evaluations, hessians, _ = _core.allocate_durations(
            self.order,
            data.waypoints[0],
            data.fixed,
            data.values[0],
            duration_table(self.order),
            self.start_time,
            weight,
            np.ascontiguousarray(bounds.lo, dtype=float),
            np.ascontiguousarray(bounds.hi, dtype=float),
            np.ascontiguousarray(t0, dtype=float),
            _TOTAL_KINDS[bounds.kind],
            0.0 if bounds.total is None else float(bounds.total),
            self.ratio_limit,
            RESIDUAL_TOLERANCE,
            0.1 * tol,
            maxiter,
            HESSIAN_BAND,
        )
        if stop == 5:
            self.plan(t0)  # raises the planner's own error when it fails here too
            raise NumericalError(
                "allocate_times: the solve at the starting durations failed its checks"
            )
        return t, OptimiserRun(iterations, evaluations, hessians, _STOPS[stop])
