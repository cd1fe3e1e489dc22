"""Gate-aware planning: fly from a start through an ordered list of hoops to a goal.

Beyond the paper, whose nodes were picked by hand in a GUI: the crossing point of every
hoop and the segment durations are chosen automatically. The trajectory has one node
per hoop, lying in the hoop's plane at in-plane coordinates ``q_j`` (metres, in the
hoop's :attr:`~quadtraj.planning.hoops.Hoop.basis`), and solves

    min_{T, q}  E(T, q) + time_weight * sum(T)
    s.t.        |q_j| <= rho_j = radius_j - vehicle_radius - margin,
                lo <= T <= hi,  and optionally sum(T) = S or sum(T) <= S,

where ``E`` is the minimum-derivative cost through ``first, c_j + B_j^T q_j, last``.
The exact gradients with respect to ``T`` and ``q`` come from the envelope theorem
(:mod:`quadtraj.planning.sensitivity`), and the problem is solved jointly by scipy's
SLSQP (sized for courses of up to a few dozen hoops), starting from the hoop centres
with durations from :func:`~quadtraj.planning.allocation.allocate_times`. The durations
are then polished by ``allocate_times`` at the chosen crossing points, the KKT
residuals of both blocks are reported, and the result is verified with
:func:`~quadtraj.planning.hoops.check_hoops`: every hoop is passed, in order, with at
least the requested margin.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import cast

import numpy as np

from .._checks import as_float_array, describe, renamed_keyword, require_positive_int
from ..errors import InfeasibleError, InvalidInputError
from ..polynomial import PiecewisePolynomial
from .allocation import AllocationResult, allocate_times
from .allocation_solver import (
    REFUSED,
    ConvergenceStatus,
    duration_bounds,
    duration_ratio_limit,
    total_constraint,
    within_ratio_limit,
)
from .hoops import MAX_COORDINATE, Hoop, HoopCheck, check_hoops
from .plan import plan
from .problem import MinimumDerivativeProblem, parse_order
from .result import PlanResult
from .sensitivity import duration_gradient, waypoint_gradient
from .solver import solve

__all__ = ["GatePlan", "plan_through_hoops"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class GatePlan:
    """A trajectory through an ordered course of hoops.

    Attributes
    ----------
    trajectory : PiecewisePolynomial
        The optimal trajectory, one node per hoop (x, y, z, metres).
    waypoints : ndarray, shape (H + 2, 3)
        Start, the chosen crossing point of every hoop, goal; metres.
    times : ndarray, shape (H + 2,)
        Node times, seconds.
    durations : ndarray, shape (H + 1,)
        Segment durations, seconds.
    energy : float
        The minimum-derivative cost ``E``, m**2 / s**(2r-1).
    objective : float
        ``E + time_weight * sum(durations)``, units of ``E``.
    margins : ndarray, shape (H,)
        Clearance at every hoop, ``radius - offset - vehicle_radius``, metres; each is at
        least the requested margin.
    check : HoopCheck
        The exact verification of the passages.
    kkt_residual : float
        The larger of the durations' KKT residual (see
        :func:`~quadtraj.planning.allocation.kkt_residual`) and the crossing points'
        (stationarity on the discs, relative to the largest waypoint gradient).
    iterations : int
        SLSQP iterations of the joint solve.
    status : str
        "converged" when ``kkt_residual`` meets the tolerance, else "not_converged".
    allocation : AllocationResult
        The final time allocation at the chosen crossing points.
    """

    trajectory: PiecewisePolynomial
    waypoints: np.ndarray
    times: np.ndarray
    durations: np.ndarray
    energy: float
    objective: float
    margins: np.ndarray
    check: HoopCheck
    kkt_residual: float
    iterations: int
    status: ConvergenceStatus
    allocation: AllocationResult


def _check_course(ends: np.ndarray, hoops: tuple[Hoop, ...]) -> None:
    """Refuse positions beyond MAX_COORDINATE, naming the first, last or hoop."""
    named = [("first", ends[0]), ("last", ends[1])]
    named += [(f"hoops[{j}].center", h.center) for j, h in enumerate(hoops)]
    for name, point in named:
        big = float(np.abs(point).max())
        if big > MAX_COORDINATE:
            raise InvalidInputError(
                f"`{name}` has a coordinate of {big:.6g} m; at most {MAX_COORDINATE:g} m "
                "is supported"
            )


def _course(first, last, hoops) -> tuple[np.ndarray, tuple[Hoop, ...]]:
    """The checked ends (2, 3), m, and hoops of a course."""
    ends = np.stack(
        [as_float_array(n, v, shape=(3,)) for n, v in (("first", first), ("last", last))]
    )
    if not isinstance(hoops, Sequence) or not hoops or not all(isinstance(h, Hoop) for h in hoops):
        raise InvalidInputError(
            f"`hoops` must be a non-empty sequence of Hoop; got {describe(hoops)}"
        )
    hoops = tuple(hoops)
    _check_course(ends, hoops)
    return ends, hoops


def _clearances(hoops, vehicle_radius, margin) -> tuple[float, float, np.ndarray]:
    """The checked vehicle radius and margin, m, and each hoop's usable radius (H,), m."""
    vr = float(as_float_array("vehicle_radius", vehicle_radius, ndim=0))
    mg = float(as_float_array("margin", margin, ndim=0))
    if vr < 0 or mg < 0:
        raise InvalidInputError(
            f"`vehicle_radius` and `margin` must be >= 0; got {describe(vr)}, {describe(mg)} m"
        )
    return vr, mg, _usable_radii(hoops, vr, mg)


def _usable_radii(hoops: tuple[Hoop, ...], vehicle_radius: float, margin: float) -> np.ndarray:
    rho = np.array([h.radius for h in hoops]) - vehicle_radius - margin
    if np.any(rho <= 0):
        j = int(np.argmin(rho))
        raise InfeasibleError(
            f"hoop {j} cannot be passed: its radius {describe(hoops[j].radius)} m does not exceed "
            f"vehicle_radius + margin = {describe(vehicle_radius + margin)} m"
        )
    return rho


class _JointObjective:
    """``E + w sum T`` and its exact gradient in the joint variables ``[T, q]``.

    Durations the planner refuses (adjacent ratio beyond its accuracy limit) get a
    large objective, as in :mod:`quadtraj.planning.allocation_solver`, so the line
    search steps back; :attr:`best` keeps the best accepted point.
    """

    def __init__(self, ends, hoops, order, conditions, weight, scale) -> None:
        self.ends = ends
        self.centers = np.array([h.center for h in hoops])
        self.bases = np.array([h.basis for h in hoops])  # (H, 2, 3)
        self.order, self.conditions, self.weight, self.scale = order, conditions, weight, scale
        self.m = len(hoops) + 1
        self.ratio_limit = duration_ratio_limit(parse_order(order))
        self.best: tuple[float, np.ndarray] | None = None
        # rest or free ends take plan()'s compiled path, which validates nothing in
        # Python; other conditions are parsed once and the problem re-timed and moved
        self.compiled = all(
            isinstance(v, str) and v in ("rest", "free") for v in conditions.values()
        )
        self.problem: MinimumDerivativeProblem | None = None

    def admissible(self, z: np.ndarray) -> bool:
        return within_ratio_limit(z[: self.m], self.ratio_limit)

    def waypoints(self, q: np.ndarray) -> np.ndarray:
        pts = self.centers + np.einsum("hk,hkd->hd", q.reshape(-1, 2), self.bases)
        return np.vstack([self.ends[0], pts, self.ends[1]])

    def __call__(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        if not self.admissible(z):
            return REFUSED, np.zeros_like(z)
        t, q = z[: self.m], z[self.m :]
        times = np.concatenate([[0.0], np.cumsum(t)])
        res = self.solve_at(self.waypoints(q), times)
        g_w = waypoint_gradient(res)[1:-1]
        g_q = np.einsum("hkd,hd->hk", self.bases, g_w).ravel()
        g_t = duration_gradient(res) + self.weight
        f = (res.cost + self.weight * t.sum()) / self.scale
        if self.best is None or f < self.best[0]:
            self.best = (f, np.array(z, dtype=float))
        return f, np.concatenate([g_t, g_q]) / self.scale

    def solve_at(self, waypoints: np.ndarray, times: np.ndarray) -> PlanResult:
        """The plan through ``waypoints`` at ``times`` (the first call validates the conditions)."""
        if self.compiled:
            return plan(waypoints, times, self.order, **self.conditions)
        if self.problem is None:
            self.problem = MinimumDerivativeProblem(waypoints, times, self.order, **self.conditions)
            problem = self.problem
        else:
            problem = self.problem.with_times(times).with_waypoints(waypoints)
        return cast(PlanResult, solve(problem))  # a single problem, never a batch


def _disc_residual(objective: _JointObjective, plan_result, q: np.ndarray, rho) -> float:
    """Stationarity of the crossing points on their discs, relative."""
    g_w = waypoint_gradient(plan_result)
    g = np.einsum("hkd,hd->hk", objective.bases, g_w[1:-1])
    q = q.reshape(-1, 2)
    scale = float(np.linalg.norm(g_w, axis=1).max()) or 1.0
    out = 0.0
    for j in range(q.shape[0]):
        r = float(np.linalg.norm(q[j]))
        if r < rho[j] * (1.0 - 1e-7):
            out = max(out, float(np.linalg.norm(g[j])))
        else:  # on the rim: the gradient must point inwards along the radius
            u = q[j] / r
            radial = float(g[j] @ u)
            out = max(out, max(radial, 0.0) + float(np.linalg.norm(g[j] - radial * u)))
    return out / scale


def plan_through_hoops(
    first,
    last,
    hoops: Sequence[Hoop],
    *,
    order="snap",
    time_weight: float = 1.0,
    margin: float = 0.05,
    vehicle_radius: float = 0.0,
    min_duration=None,
    max_duration=None,
    total_duration: float | None = None,
    max_total_duration: float | None = None,
    start="rest",
    end="rest",
    tol: float = 1e-6,
    max_iterations: int = 200,
    start_derivatives=None,
    goal_derivatives=None,
) -> GatePlan:
    """Plan through hoops with the crossing points and the durations optimised.

    Parameters
    ----------
    first, last : array_like, shape (3,)
        The first and the last waypoint (where the flight starts and ends), metres
        (world frame ENU).
    hoops : sequence of Hoop
        The course, in flying order (at least one).
    order : {"jerk", "snap"} or int, optional
        The minimised derivative. Default "snap".
    time_weight : float, optional
        ``K_tau``, the price of one second in units of the energy (>= 0).
    margin : float, optional
        Clearance required at every hoop beyond the vehicle's radius, metres (>= 0).
    vehicle_radius : float, optional
        Radius of the vehicle's bounding sphere, metres (>= 0).
    min_duration, max_duration, total_duration, max_total_duration
        Bounds on the ``H + 1`` segment durations and their sum, seconds, as in
        :func:`~quadtraj.planning.allocation.allocate_times`.
    start, end : "rest", "free" or mapping, optional
        The end conditions at the first and the last waypoint, as ``start``/``end`` of
        :func:`quadtraj.plan`. Default rest to rest.
    tol : float, optional
        KKT tolerance for the "converged" status.
    max_iterations : int, optional
        SLSQP iteration limit.
    start_derivatives, goal_derivatives : optional
        The deprecated names of ``start`` and ``end`` (they warn).

    Returns
    -------
    GatePlan
        The trajectory, the crossing points, times, margins and diagnostics.

    Raises
    ------
    InvalidInputError
        Malformed positions, hoops, bounds or conditions.
    InfeasibleError
        A hoop whose radius does not exceed ``vehicle_radius + margin`` (no point of it
        can be crossed with the margin), bounds that cannot meet the total, or a result
        that fails the exact passage check.
    """
    start = renamed_keyword(
        "plan_through_hoops", "start_derivatives", "start", start_derivatives, start, "rest"
    )
    end = renamed_keyword(
        "plan_through_hoops", "goal_derivatives", "end", goal_derivatives, end, "rest"
    )
    ends, hoops = _course(first, last, hoops)
    maxiter = require_positive_int("max_iterations", max_iterations)
    vr, mg, rho = _clearances(hoops, vehicle_radius, margin)
    m = len(hoops) + 1
    lo, hi = duration_bounds(m, min_duration, max_duration)
    total, kind = total_constraint(lo, hi, total_duration, max_total_duration)
    allocate = partial(
        allocate_times,
        order=order,
        time_weight=time_weight,
        min_duration=min_duration,
        max_duration=max_duration,
        total_duration=total_duration,
        max_total_duration=max_total_duration,
        start=start,
        end=end,
        tol=tol,
    )
    first = allocate(np.vstack([ends[0], [h.center for h in hoops], ends[1]]))
    conditions = {"start": start, "end": end}
    scale = max(first.objective, np.finfo(float).tiny)
    objective = _JointObjective(ends, hoops, order, conditions, float(time_weight), scale)
    z, res = _joint_solve(objective, first, (lo, hi), rho, (total, kind), maxiter)
    q = _onto_discs(z[m:], rho)
    waypoints = objective.waypoints(q)
    final = allocate(waypoints, initial=np.clip(z[:m], lo, hi))
    residual = max(final.kkt_residual, _disc_residual(objective, final.plan, q, rho))
    return _gate_plan(
        final, waypoints, _verify(final.trajectory, hoops, vr, mg), residual, tol, res
    )


def _joint_solve(objective: _JointObjective, first: AllocationResult, box, rho, totals, maxiter):
    """SLSQP over the durations and crossing points from the hoop centres.

    Returns the point ``[T, q]`` (the best admissible one seen when SLSQP ends on a refused
    point) and scipy's result.
    """
    from scipy.optimize import minimize  # imported here: scipy.optimize is slow to import

    lo, hi = box
    res = minimize(
        objective,
        np.concatenate([first.durations, np.zeros(2 * rho.size)]),
        jac=True,
        method="SLSQP",
        bounds=[*zip(lo, hi, strict=True)] + [(-r, r) for r in np.repeat(rho, 2)],
        constraints=_constraints(objective.m, rho, *totals),
        options={"maxiter": maxiter, "ftol": 1e-14},
    )
    z = res.x if objective.admissible(res.x) or objective.best is None else objective.best[1]
    return z, res


def _gate_plan(
    final: AllocationResult, waypoints, check: HoopCheck, residual, tol, res
) -> GatePlan:
    """The GatePlan of the final allocation, with its status (a warning when not converged)."""
    status: ConvergenceStatus = "converged" if residual <= tol else "not_converged"
    if status != "converged":
        logger.warning(
            "plan_through_hoops: KKT residual %.3g > tol %.3g (%s)", residual, tol, res.message
        )
    return GatePlan(
        trajectory=final.trajectory,
        waypoints=waypoints,
        times=final.times,
        durations=final.durations,
        energy=final.energy,
        objective=final.objective,
        margins=check.margins,
        check=check,
        kkt_residual=float(residual),
        iterations=int(res.nit),
        status=status,
        allocation=final,
    )


def _verify(trajectory, hoops, vehicle_radius: float, margin: float) -> HoopCheck:
    """The exact passage check; raises unless every hoop passes with ``margin``."""
    check = check_hoops(trajectory, hoops, vehicle_radius=vehicle_radius)
    if not check.passed or np.any(check.margins < margin - 1e-9):
        j = int(np.argmin(check.margins))
        raise InfeasibleError(
            f"the optimised trajectory misses hoop {j}: margin "
            f"{describe(float(check.margins[j]))} m < {describe(margin)} m"
        )
    return check


def _constraints(m: int, rho: np.ndarray, total, kind) -> list[dict]:
    """SLSQP constraints: the discs ``1 - |q_j|^2 / rho_j^2 >= 0`` and the total."""
    inv = 1.0 / rho**2

    def disc(z):
        q = z[m:].reshape(-1, 2)
        return 1.0 - (q**2).sum(axis=1) * inv

    def disc_jac(z):
        q = z[m:].reshape(-1, 2)
        jac = np.zeros((q.shape[0], z.size))
        for j in range(q.shape[0]):
            jac[j, m + 2 * j : m + 2 * j + 2] = -2.0 * q[j] * inv[j]
        return jac

    cons = [{"type": "ineq", "fun": disc, "jac": disc_jac}]
    if kind != "none":
        row = np.concatenate([np.full(m, -1.0 / total), np.zeros(2 * rho.size)])
        cons.append(
            {
                "type": "eq" if kind == "equal" else "ineq",
                "fun": lambda z: 1.0 - z[:m].sum() / total,
                "jac": lambda z: row,
            }
        )
    return cons


def _onto_discs(q: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Pull crossing points that SLSQP left a rounding error outside back onto the rim."""
    q = q.reshape(-1, 2).copy()
    r = np.linalg.norm(q, axis=1)
    over = r > rho
    q[over] *= (rho[over] / r[over])[:, None]
    return q.ravel()
