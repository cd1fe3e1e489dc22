"""Uniform time scaling: the smallest stretch of a trajectory that meets its limits.

Flying the same path ``k`` times slower (:meth:`PiecewisePolynomial.scale_time`)
divides derivative ``n`` by ``k**n``. The limits on speed, acceleration, jerk (norms and
boxes) and yaw rate are therefore met exactly from ``k_n = (peak_n / bound_n)**(1/n)``
on, in closed form. Thrust, tilt and body rate involve gravity and are not homogeneous in
``k``: with ``u = 1 / k**2`` the thrust vector is ``g e3 + u r''``, a point moving along a
straight line from ``g e3``, so

* its tilt from vertical grows monotonically with ``u`` (a tilt bound holds for every
  ``k`` above a threshold), and
* its length is convex in ``u`` with value ``g`` at ``u = 0`` (so does an upper thrust
  bound above ``g``);

the lower thrust bound and the body rate have no such guarantee. Above the closed-form
``k_h`` the smallest stretch is found on the exact margin ``f(k)`` of those limits (the
exact check of :mod:`quadtraj.planning.limit_check` at each trial): doubling from ``k_h``
until ``f >= 0``, then on the last bracket the root, to ``1e-13`` relative, of the margin
at the worst points the exact checks have found (Brent's method on a few polynomial
values), checked exactly and found again with the new worst points until the check holds
(Brent's method on the exact margin if that does not settle); the returned factor is the
first one above the root that the exact check accepts. For the
monotone limits this is the smallest feasible stretch; for the others it is the
smallest one within the bracket that doubling found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from .._checks import describe
from ..errors import InfeasibleError, InvalidInputError
from ..polynomial import PiecewisePolynomial
from ..vehicle.params import VehicleParams
from .limit_check import (
    RELATIVE_TOLERANCE,
    LimitCheck,
    LimitsReport,
    check_limits,
    limit_kinds,
    resolve_limits,
    run_check,
)
from .limit_tables import SegmentTables
from .limits import Limits

__all__ = ["ScaledTrajectory", "scale_to_limits"]

#: The derivative each homogeneous limit bounds (yaw rate: the first).
_ORDERS = {
    "speed": 1,
    "acceleration": 2,
    "jerk": 3,
    "velocity_box": 1,
    "acceleration_box": 2,
    "jerk_box": 3,
    "yaw_rate": 1,
}
_GRAVITY_LIMITS = ("tilt", "thrust", "body_rate")
#: Doublings (or halvings) of the stretch tried before giving up: a factor of 2**60.
MAX_DOUBLINGS = 60


@dataclass(frozen=True)
class ScaledTrajectory:
    """The result of :func:`scale_to_limits`.

    Attributes
    ----------
    factor : float
        The stretch ``k``: the new trajectory is ``traj.scale_time(k)`` (``k > 1`` slower,
        ``k < 1`` faster).
    trajectory : PiecewisePolynomial
        The stretched trajectory.
    report : LimitsReport
        The exact check of the stretched trajectory (``report.ok`` is true): the
        gravity-dependent limits as checked at the factor by the search, the homogeneous
        ones from their unstretched peaks (divided by ``factor**n``); :func:`check_limits`
        of the stretched trajectory when either would not hold.
    binding : str
        The limit that sets the factor.
    evaluations : int
        Exact checks of the gravity-dependent limits made by the 1-D search.
    """

    factor: float
    trajectory: PiecewisePolynomial
    report: LimitsReport
    binding: str
    evaluations: int


def _homogeneous(tables: SegmentTables, limits: Limits) -> tuple[float, str, dict]:
    """The closed-form smallest stretch of the homogeneous limits, which one sets it, and
    their checks of the unstretched trajectory."""
    best, name, checks = 0.0, "", {}
    for kind in limit_kinds(limits, [n for n in limits.names if n in _ORDERS]):
        checks[kind.name] = run_check(kind, tables, intervals=False)
        peak = checks[kind.name].peak
        k = (peak / kind.bound) ** (1.0 / _ORDERS[kind.name]) if peak > 0 else 0.0
        if k > best:
            best, name = k, kind.name
    return best, name, checks


def _stretched(check: LimitCheck, k: float, t0: float) -> LimitCheck | None:
    """A homogeneous limit's check of the trajectory stretched by ``k``, from the
    unstretched one: derivative ``n`` divides by ``k**n`` and time ``t - t0`` multiplies by
    ``k``. None when the stretched peak would violate (its intervals are not known)."""
    peak = check.peak / k ** _ORDERS[check.name]
    if peak - check.limit > RELATIVE_TOLERANCE * check.limit:
        return None
    return replace(
        check,
        peak=peak,
        peak_time=t0 + (check.peak_time - t0) * k,
        margin=check.limit - peak,
        violations=_NO_INTERVALS,
    )


_NO_INTERVALS = np.zeros((0, 2))
_NO_INTERVALS.flags.writeable = False


class _Margin:
    """The smallest relative margin of the gravity-dependent limits at a stretch."""

    def __init__(self, tables: SegmentTables, limits: Limits) -> None:
        self.tables = tables
        self.kinds = limit_kinds(limits, [n for n in limits.names if n in _GRAVITY_LIMITS])
        self.count = 0
        self.worst = ""

    def __call__(self, k: float) -> float:
        self.count += 1
        scaled = self.tables.scaled(k)
        worst = math.inf
        self.checks = {}
        for kind in self.kinds:
            c = self.checks[kind.name] = run_check(kind, scaled, intervals=False)
            if c.margin / kind.bound < worst:
                worst, self.worst = c.margin / kind.bound, kind.name
        self.last = k
        return worst

    def report_at(self, k: float, homogeneous: dict, t0: float, names) -> LimitsReport | None:
        """The full report of the stretch ``k`` from the checks already made, when every
        limit holds there (then no violation interval is needed); else None."""
        if self.kinds and (self.last != k or any(not c.ok for c in self.checks.values())):
            return None
        checks = dict(self.checks) if self.kinds else {}
        for name, c in homogeneous.items():
            stretched = _stretched(c, k, t0)
            if stretched is None:
                return None
            checks[name] = stretched
        return LimitsReport(MappingProxyType({n: checks[n] for n in names}), True)


def _bracket(margin: _Margin, k_h: float) -> tuple[float, float]:
    """``(a, b)``: margin(a) < 0 <= margin(b), b <= 2 a, a >= k_h (a = b when k_h works)."""
    if k_h > 0:
        if margin(k_h) >= 0:
            return k_h, k_h
        a = k_h
    else:
        a = 1.0
        if margin(a) >= 0:
            for _ in range(MAX_DOUBLINGS):
                if margin(a / 2) < 0:
                    return a / 2, a
                a /= 2
            raise InvalidInputError(
                "the limits allow any speed-up of this trajectory: no smallest stretch exists"
            )
    for _ in range(MAX_DOUBLINGS):
        if margin(2 * a) >= 0:
            return a, 2 * a
        a *= 2
    raise InfeasibleError(
        f"no time stretch up to {a:.3g} meets the `{margin.worst}` limit (a thrust range that "
        "excludes g cannot be met by slowing down)"
    )


def scale_to_limits(
    traj: PiecewisePolynomial, limits: Limits | None, vehicle: VehicleParams | None = None
) -> ScaledTrajectory:
    """The smallest uniform time stretch of a trajectory that meets every limit.

    Parameters
    ----------
    traj : PiecewisePolynomial
        The trajectory (x, y, z in axes 0..2, m; yaw in axis 3, rad).
    limits, vehicle
        As in :func:`quadtraj.check_limits`.

    Returns
    -------
    ScaledTrajectory
        ``.factor`` and the stretched ``.trajectory`` with its limit report. See the
        module notes for the method; the factor is exact to about 1e-12 relative.

    Raises
    ------
    InfeasibleError
        When no stretch meets the limits: a thrust range that does not contain ``g``,
        or a bound no stretch within a factor ``2**60`` reaches.
    InvalidInputError
        Bad arguments, or limits that bound nothing that depends on the stretch.

    Examples
    --------
    >>> import numpy as np
    >>> from quadtraj import Limits, PiecewisePolynomial, scale_to_limits
    >>> line = PiecewisePolynomial([0.0, 1.0], np.array([[[0.0, 0, 0], [2.0, 0, 0]]]))
    >>> round(scale_to_limits(line, Limits(max_speed=0.5)).factor, 12)
    4.0
    """
    limits, g = _scalable_limits(traj, limits, vehicle)
    tables = SegmentTables.from_trajectory(traj, g)
    k_h, binding, homogeneous = _homogeneous(tables, limits)
    margin = _Margin(tables, limits)
    k = k_h
    if margin.kinds:
        a, b = _bracket(margin, k_h)
        k = b if a == b else _solve(margin, a, b)
        if k > k_h:
            binding = margin.worst or binding
    if k <= 0:
        raise InvalidInputError(
            "the limits bound no derivative of this trajectory: no stretch is needed"
        )
    report = margin.report_at(k, homogeneous, traj.start_time, limits.names)
    k, scaled, report = _first_accepted(traj, limits, k, report)
    return ScaledTrajectory(k, scaled, report, binding, margin.count)


def _scalable_limits(traj, limits, vehicle) -> tuple[Limits, float]:
    """The checked limits and gravity, refusing what no uniform stretch can search on."""
    limits, g = resolve_limits(traj, limits, vehicle)
    if limits.rotor_thrust:
        raise InvalidInputError(
            "`limits.rotor_thrust`: scale_to_limits does not search on the per-rotor thrust; "
            "scale to the other limits, then check the result with check_limits(..., vehicle)"
        )
    if not limits.names:
        raise InvalidInputError("`limits` bounds nothing: give at least one limit")
    if limits.thrust_range is not None and not limits.thrust_range[0] < g < limits.thrust_range[1]:
        raise InfeasibleError(
            f"`thrust_range`={list(limits.thrust_range)} m/s^2 does not contain g={describe(g)}: "
            "no time stretch meets it"
        )
    return limits, g


def _first_accepted(traj, limits, k: float, report: LimitsReport | None):
    """``(k, traj.scale_time(k), report)`` at the first factor from ``k`` on (in steps of
    1e-12, for rounding) that the exact check accepts; ``report`` is the search's own,
    or None when the full check of the stretched trajectory must decide."""
    scaled = traj.scale_time(k)
    if report is None:
        report = check_limits(scaled, limits)
    for _ in range(8):
        if report.ok:
            return k, scaled, report
        k *= 1.0 + 1e-12
        scaled = traj.scale_time(k)
        report = check_limits(scaled, limits)
    if not report.ok:
        raise InfeasibleError(
            f"no stretch near {describe(k)} meets the limits {list(report.violated)}"
        )
    return k, scaled, report


def _solve(margin: _Margin, a: float, b: float) -> float:
    """The root of the margin in ``[a, b]`` (margin(a) < 0 <= margin(b)), feasible side.

    The margin is the smallest over the segments' worst points, which move little with the
    stretch. So the root is first found on the margin at the worst points seen so far
    (:class:`_PointMargin`, a few polynomial values per trial), then checked exactly; a
    check that fails adds its worst points and the root is found again (it can only move
    up: the margin at fewer points is never below the exact one). Where that does not
    settle, Brent's method on the exact margin decides.
    """
    from scipy.optimize import brentq

    points = _PointMargin(margin)
    points.add(a)
    lo = a
    for _ in range(MAX_POINT_ROUNDS):
        if not points.value(lo) < 0 <= points.value(b):
            break  # not a bracket of the point margin (rounding): the exact one decides
        k = brentq(points.value, lo, b, xtol=1e-14 * b, rtol=1e-13, maxiter=200)
        for _ in range(8):
            if margin(k) >= 0:
                return k
            if points.add(k):
                break  # new worst points: solve again from k
            k *= 1.0 + 1e-13  # rounding at the root: step past it
        lo = k
    root = brentq(margin, a, b, xtol=1e-14 * b, rtol=1e-13, maxiter=200)
    k = root
    for _ in range(8):
        if margin(k) >= 0:
            return k
        k *= 1.0 + 1e-13
    return b


#: Rounds of (root on the worst points, exact check) before Brent's method on the exact margin.
MAX_POINT_ROUNDS = 12


class _PointMargin:
    """The relative margin of the gravity-dependent limits at a set of (segment, s) points,
    as a function of the stretch: a lower-cost model of :class:`_Margin` that is never
    below it. The derivatives at the points are kept as constant polynomials, so a trial
    stretch only rescales them and evaluates each quantity once per point."""

    def __init__(self, margin: _Margin) -> None:
        self.margin = margin
        self.points: dict = {kind.name: [] for kind in margin.kinds}
        self.values: dict = {}

    def add(self, k: float) -> bool:
        """Add the worst points of the exact check at ``k`` (made now if it was not the
        last one); whether any was new."""
        if self.margin.last != k:
            self.margin(k)
        tables, new = self.margin.tables, False
        t0 = tables.starts[0]
        for kind in self.margin.kinds:
            check = self.margin.checks[kind.name]
            pts = self.points[kind.name]
            for t in (check.peak_time, check.trough_time):
                if not np.isfinite(t):
                    continue
                local = t0 + (t - t0) / k  # the unstretched time
                i = int(np.clip(np.searchsorted(tables.starts, local, "right") - 1, 0, None))
                s = float(np.clip((local - tables.starts[i]) / tables.durations[i], 0.0, 1.0))
                if (i, s) not in pts:
                    pts.append((i, s))
                    new = True
            rows = np.array([i for i, _ in pts], dtype=int)
            at = np.array([[s] for _, s in pts])
            sub = tables.take(rows)
            constants: dict[int | str, np.ndarray] = {d: sub.values(d, at) for d in (1, 2, 3)}
            constants["yaw"] = sub.yaw_values(at)
            self.values[kind.name] = SegmentTables(
                sub.starts, sub.durations, constants, tables.gravity, tables.span
            )
        return new

    def value(self, k: float) -> float:
        worst = math.inf
        for kind in self.margin.kinds:
            consts = self.values[kind.name].scaled(k)
            with np.errstate(invalid="ignore", divide="ignore"):
                v = kind.measure(consts, np.zeros((consts.num_segments, 1)))
            m = float(np.min(kind.bound - v))
            if kind.lower is not None:
                m = min(m, float(np.min(v - kind.lower)))
            worst = min(worst, m / kind.bound)
        return worst
