"""Exact checks of a trajectory against :class:`~quadtraj.Limits`, over continuous time.

Nothing is sampled. For every limited quantity the peak over a segment is attained at an
end of the segment or at a real root of a *critical* polynomial, and the quantity equals
its bound only at roots of a *crossing* polynomial
(:mod:`quadtraj.planning.limit_polynomials` lists both for each check). Speed,
acceleration and jerk (norms and boxes), thrust, tilt, roll/pitch body rate and yaw
rate are all polynomial or algebraic in the trajectory's polynomials, so every check is
exact up to the accuracy of polynomial roots (Bernstein subdivision in normalised
time, :mod:`quadtraj.planning.limit_roots`, then two Newton steps on the crossing
roots); the peaks are values of the quantity itself at the candidate times, so a root
error ``e`` changes a peak by ``O(e^2)`` only. The per-rotor thrust (``Limits.rotor_thrust``) is the exception: the yaw
enters it through its sine and cosine, and it is checked by a certified branch and bound
instead (:mod:`quadtraj.planning.limit_rotors`).

Polynomials whose Bernstein coefficients on ``[0, 1]`` all share one sign have no root
there and skip the root finder; segments are ruled out by cheap per-axis bounds first,
then by the products' Bernstein bounds.

A bound counts as violated where the quantity exceeds it by more than
:data:`RELATIVE_TOLERANCE` times the bound (rounding); the violation intervals are the
maximal time intervals between consecutive crossing roots on which it does. At a break
each segment's own polynomial is used, so for a trajectory whose derivative jumps there
the one-sided limits count too (the supremum).
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from ..vehicle.params import VehicleParams
from .limit_algebra import poly_derivative
from .limit_polynomials import KINDS, LimitKind
from .limit_report import LimitCheck, LimitsReport
from .limit_roots import roots_on_segments as _roots
from .limit_tables import SegmentTables
from .limits import Limits

__all__ = ["LimitCheck", "LimitsReport", "check_limits"]

#: Excess over a bound, relative to it, below which a bound still counts as met.
RELATIVE_TOLERANCE = 1e-12
# LimitCheck and LimitsReport live in limit_report (the rotor check builds them too) and
# are part of this module's API


def limit_kinds(limits: Limits, names=None) -> list[LimitKind]:
    """The checks that ``limits`` asks for (optionally only ``names``), as LimitKinds."""
    out = []
    for name in limits.names if names is None else names:
        if name not in KINDS:  # rotor_thrust: not polynomial (limit_rotors)
            continue
        cls, k = KINDS[name]
        if name in ("speed", "acceleration", "jerk"):
            bound = getattr(limits, f"max_{name}")
            out.append(cls(name, bound, param=k))
        elif name.endswith("_box"):
            out.append(cls(name, 1.0, param=(k, getattr(limits, name))))
        elif name == "thrust":
            lo, hi = limits.thrust_range  # type: ignore[misc]  # set: "thrust" is bounded
            out.append(cls(name, hi, lo))
        else:
            out.append(cls(name, getattr(limits, f"max_{name}")))
    return out


def resolve_limits(traj, limits, vehicle) -> tuple[Limits, float]:
    if not isinstance(traj, PiecewisePolynomial):
        raise InvalidInputError(f"`traj` must be a PiecewisePolynomial; got {type(traj).__name__}")
    if vehicle is not None and not isinstance(vehicle, VehicleParams):
        raise InvalidInputError(f"`vehicle` must be a VehicleParams; got {type(vehicle).__name__}")
    if limits is None:
        if vehicle is None:
            raise InvalidInputError("`limits` is None and no `vehicle` gives them")
        limits = Limits.from_vehicle(vehicle)
    if not isinstance(limits, Limits):
        raise InvalidInputError(f"`limits` must be a quadtraj.Limits; got {type(limits).__name__}")
    g = limits.gravity
    if vehicle is not None:
        if abs(vehicle.gravity - g) > 1e-12 * g:
            raise InvalidInputError(
                f"`limits.gravity`={describe(g)} differs from `vehicle.gravity`={describe(vehicle.gravity)}"
            )
        if limits.thrust_range is None:
            limits = limits.replace(thrust_range=Limits.from_vehicle(vehicle).thrust_range)
    if limits.rotor_thrust and vehicle is None:
        raise InvalidInputError(
            "`limits.rotor_thrust` is set: pass the `vehicle` whose rotors are checked"
        )
    needs_3d = {"tilt", "thrust", "body_rate", "rotor_thrust"} & set(limits.names)
    if needs_3d and traj.dimension < 3:
        raise InvalidInputError(
            f"the {sorted(needs_3d)} limits need x, y, z axes; the trajectory has {traj.dimension}"
        )
    return limits, g


def _candidates(polys: list[np.ndarray], m: int) -> np.ndarray:
    """``s`` in {0, 1, roots of each polynomial in [0, 1]}, NaN-padded, shape (M, C).

    Polynomials of one length (a box's axes) go to the root finder in one stack.
    """
    cols = [np.zeros((m, 1)), np.ones((m, 1))]
    if len(polys) > 1 and len({p.shape[1] for p in polys}) == 1:
        found = _roots(np.concatenate(polys))
        cols += [found[i * m : (i + 1) * m] for i in range(len(polys))]
    else:
        cols += [_roots(p) for p in polys]
    return np.concatenate(cols, axis=1)


def _polish(poly: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Two Newton steps on the roots ``s`` (M, C) of ``poly`` (M, n), kept in [0, 1]."""
    dpoly = poly_derivative(poly)
    out = s.copy()
    for _ in range(2):
        f = _eval(poly, out)
        df = _eval(dpoly, out)
        # a near-zero derivative gives a huge step whose trial value overflows: rejected
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            step = np.where(np.abs(df) > 0, f / df, 0.0)
            trial = out - step
            # keep a step only if it stays near and lowers |f| (a double root may not)
            better = np.isfinite(trial) & (np.abs(_eval(poly, trial)) < np.abs(f))
        out = np.where(better & (np.abs(step) < 1e-3), np.clip(trial, 0.0, 1.0), out)
    return out


def _eval(poly: np.ndarray, s: np.ndarray) -> np.ndarray:
    out = np.broadcast_to(poly[:, -1:], s.shape).copy()
    for j in range(poly.shape[1] - 2, -1, -1):
        out = out * s + poly[:, j : j + 1]
    return out


def _excess(kind: LimitKind, values: np.ndarray) -> np.ndarray:
    """How far values exceed the bound(s), in the quantity's units."""
    out = values - kind.bound
    if kind.lower is not None:
        out = np.maximum(out, kind.lower - values)
    return out


def _segment_intervals(kind, tables, segments, s_crit, v_crit) -> np.ndarray:
    """Violation intervals (times, shape (K, 2), sorted) on the given segments.

    Between consecutive crossing roots the excess keeps its sign, so a sub-interval
    violates when its midpoint exceeds the bound; it is kept when its largest excess (the
    midpoint or a critical point inside) is above the rounding tolerance.
    """
    sub = tables.take(segments)
    roots = []
    for p in kind.crossing(sub):
        raw = _roots(p)
        roots.append(np.where(np.isnan(raw), np.nan, _polish(p, np.nan_to_num(raw, nan=0.5))))
    r = len(segments)
    bounds = np.concatenate([np.zeros((r, 1)), np.ones((r, 1)), *roots], axis=1)
    bounds = np.sort(np.where(np.isnan(bounds), 1.0, bounds), axis=1)
    mids = 0.5 * (bounds[:, :-1] + bounds[:, 1:])
    worst = _excess(kind, kind.measure(sub, mids))
    sc = np.where(np.isnan(s_crit[segments]), -1.0, s_crit[segments])
    ex_c = np.where(np.isnan(s_crit[segments]), -np.inf, _excess(kind, v_crit[segments]))
    # the sub-interval of each critical point: bounds[k] <= s <= bounds[k + 1]
    k = np.clip((bounds[:, None, :] <= sc[:, :, None]).sum(axis=2) - 1, 0, bounds.shape[1] - 2)
    rows = np.broadcast_to(np.arange(r)[:, None], k.shape)
    ok = sc >= 0
    peak_in = np.full(worst.shape, -np.inf)
    np.maximum.at(peak_in, (rows[ok], k[ok]), ex_c[ok])
    keep = (worst > 0) & (np.maximum(worst, peak_in) > RELATIVE_TOLERANCE * kind.bound)
    i, j = np.nonzero(keep)
    t0, dt = sub.starts[i], sub.durations[i]
    out = np.column_stack([t0 + bounds[i, j] * dt, t0 + bounds[i, j + 1] * dt])
    return out[np.argsort(out[:, 0], kind="stable")]


def _cover_worst(found: np.ndarray, worst: np.ndarray, span: float) -> np.ndarray:
    """Add a degenerate interval at each segment's worst point that no interval contains.

    A safety net for crossing roots too close to resolve (a violation by little more than
    the tolerance): every violating segment then has its worst point reported.
    """
    eps = 1e-12 * span
    inside = (
        (found[:, 0][None, :] - eps <= worst[:, None])
        & (worst[:, None] <= found[:, 1][None, :] + eps)
    ).any(axis=1)
    if inside.all():
        return found
    extra = np.repeat(worst[~inside], 2).reshape(-1, 2)
    both = np.concatenate([found, extra])
    return _merge(both[np.argsort(both[:, 0], kind="stable")], span)


def _merge(intervals: np.ndarray, span: float) -> np.ndarray:
    """Merge sorted intervals (K, 2) that touch or overlap (within 1e-12 of the span)."""
    if intervals.shape[0] == 0:
        return np.zeros((0, 2))
    ends = np.maximum.accumulate(intervals[:, 1])
    new = np.r_[True, intervals[1:, 0] > ends[:-1] + 1e-12 * span]
    starts = intervals[new, 0]
    last = np.r_[np.nonzero(new)[0][1:] - 1, intervals.shape[0] - 1]
    return np.column_stack([starts, ends[last]])


def _measure_checked(
    kind: LimitKind, tables: SegmentTables, s: np.ndarray, valid=None
) -> np.ndarray:
    """The measure at ``s`` (M, C) where ``valid`` (default: everywhere), checked finite."""
    with np.errstate(invalid="ignore", divide="ignore"):
        values = kind.measure(tables, s if valid is None else np.where(valid, s, 0.0))
    finite = np.isfinite(values)
    if valid is not None:
        finite |= ~valid
    if not finite.all():
        i = np.argwhere(~finite)[0]
        t = float(tables.starts[i[0]] + s[i[0], i[1]] * tables.durations[i[0]])
        raise InvalidInputError(
            f"the `{kind.name}` limit is undefined at t={describe(t)} s: the thrust r'' + g e3 vanishes there"
        )
    return values


def _thresholds(kind: LimitKind, high: float, low: float, peak_only: bool):
    """``(top, bottom)``: a segment whose bounds on the measure lie within them holds neither
    a value above ``high`` (below ``low``) nor a violation (with ``peak_only``, only the
    former matters); ``bottom`` is None for a one-sided limit."""
    tol = RELATIVE_TOLERANCE * kind.bound
    top = high if peak_only else min(high, kind.bound + tol)
    if kind.lower is None:
        return top, None
    return top, (low if peak_only else max(low, kind.lower - tol))


def _outside(bounds, top: float, bottom) -> np.ndarray:
    """Segments (bool, (M,)) whose ``(upper, lower)`` bounds leave ``[bottom, top]``."""
    need = bounds[0] > top
    if bottom is not None:
        need |= bounds[1] < bottom
    return need


def solve_segments(kind: LimitKind, tables: SegmentTables):
    """The measure at every candidate point of every segment (ends and critical roots).

    Returns ``(s, valid, values, times)``, each (M, C): the normalised times (NaN-padded),
    where they are defined, the measure there and the times (s).
    """
    s = _candidates(kind.critical(tables), tables.num_segments)
    valid = ~np.isnan(s)
    values = _measure_checked(kind, tables, s, valid)
    times = tables.starts[:, None] + np.where(valid, s, 0.0) * tables.durations[:, None]
    return s, valid, values, times


def _prune(kind: LimitKind, tables: SegmentTables, peak_only: bool):
    """The segments left to solve, and the (value, time) arrays evaluated on the way.

    A segment whose bound on the measure lies below both the largest value seen so far and
    the limit can neither hold the peak nor violate the limit (likewise for the trough of
    a two-sided limit): first the cheap per-axis bounds, then, on the segments they leave,
    the products' Bernstein bounds. Segments are not cut to tighten the bounds, nor are the
    segments with the largest bounds solved first to raise the bar (measured: neither pays
    with the compiled root finder).
    """
    s = tables.ends
    values = _measure_checked(kind, tables, s)
    seen_v = [values.ravel()]
    seen_t = [(tables.starts[:, None] + s * tables.durations[:, None]).ravel()]
    high, low = float(seen_v[0].max()), float(seen_v[0].min())
    index = np.arange(tables.num_segments)
    crude = kind.crude_bounds(tables)
    if crude is not None:
        index = index[_outside(crude, *_thresholds(kind, high, low, peak_only))]
    sub = tables.take(index)
    top, bottom = _thresholds(kind, high, low, peak_only)
    lower = kind.lower_bound(sub) if bottom is not None else None
    need = _outside((kind.upper_bound(sub), lower), top, bottom)
    return sub.take(np.flatnonzero(need)), seen_v, seen_t


def run_check(kind: LimitKind, tables: SegmentTables, *, intervals: bool = True) -> LimitCheck:
    """Check one limit on prepared tables (see :func:`check_limits`).

    Segments that provably hold neither the peak nor a violation (Bernstein bounds) are
    skipped; the rest are solved exactly. With ``intervals=False`` only the peak, trough
    and margin are exact: a violation is marked by one degenerate interval at the worst
    point.
    """
    sub, seen_v, seen_t = _prune(kind, tables, not intervals)
    s, valid, values, times = solve_segments(kind, sub)
    all_v = np.concatenate([*seen_v, values[valid]])
    all_t = np.concatenate([*seen_t, times[valid]])
    i_hi = int(np.argmax(all_v))
    peak, peak_time = float(all_v[i_hi]), float(all_t[i_hi])
    margin = kind.bound - peak
    extra = {}
    if kind.lower is not None:
        i_lo = int(np.argmin(all_v))
        extra = {
            "lower_limit": kind.lower,
            "trough": float(all_v[i_lo]),
            "trough_time": float(all_t[i_lo]),
        }
        margin = min(margin, extra["trough"] - kind.lower)
    tol = RELATIVE_TOLERANCE * kind.bound
    excess = np.where(valid, _excess(kind, values), -np.inf)
    bad = np.nonzero(excess.max(axis=1, initial=-np.inf) > tol)[0]
    found = np.zeros((0, 2))
    if bad.size and intervals:
        found = _merge(_segment_intervals(kind, sub, bad, s, values), tables.span)
        found = _cover_worst(found, times[bad, np.argmax(excess[bad], axis=1)], tables.span)
    if -margin > tol and found.shape[0] == 0:  # unresolved, or not asked for: the worst point
        t = peak_time if kind.bound - peak <= margin else extra["trough_time"]
        found = np.array([[t, t]])
    found.flags.writeable = False
    return LimitCheck(
        kind.name, kind.unit, kind.bound, peak, peak_time, float(margin), found, **extra
    )


def segment_extremes(kind: LimitKind, tables: SegmentTables, *, where: bool = False):
    """Exact largest and smallest value of one limited quantity on every segment, (M,) each.

    With ``where=True`` also the normalised times ``s`` (M,) each of both.
    """
    s, valid, values, _ = solve_segments(kind, tables)
    top, low = np.where(valid, values, -np.inf), np.where(valid, values, np.inf)
    i_hi, i_lo = np.argmax(top, axis=1), np.argmin(low, axis=1)
    rows = np.arange(tables.num_segments)
    out = (top[rows, i_hi], low[rows, i_lo])
    return (*out, s[rows, i_hi], s[rows, i_lo]) if where else out


def limit_profiles(
    traj: PiecewisePolynomial,
    limits: Limits | None,
    vehicle=None,
    *,
    samples_per_segment: int = 64,
    samples_per_piece: int | None = None,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each limited quantity sampled on every segment, for display (not for checking).

    Parameters
    ----------
    traj : PiecewisePolynomial
        The trajectory, as for :func:`check_limits`.
    limits : Limits or None
        The bounds, as for :func:`check_limits`.
    vehicle : VehicleParams, optional
        As for :func:`check_limits`.
    samples_per_segment : int, optional
        Points per segment (1 .. 4096), both ends included. Default 64.
    samples_per_piece : int, optional
        The deprecated name of ``samples_per_segment`` (it warns).

    Returns
    -------
    dict
        ``{name: (times, values)}``, times in seconds and values in the units of
        :class:`LimitCheck`.
    """
    from .._checks import renamed_keyword, require_positive_int

    samples_per_segment = renamed_keyword(
        "limit_profiles",
        "samples_per_piece",
        "samples_per_segment",
        samples_per_piece,
        samples_per_segment,
        64,
    )
    limits, g = resolve_limits(traj, limits, vehicle)
    k = require_positive_int("samples_per_segment", samples_per_segment)
    if k > 4096:
        raise InvalidInputError(f"`samples_per_segment` must be at most 4096; got {k}")
    tables = SegmentTables.from_trajectory(traj, g)
    s = np.tile(np.linspace(0.0, 1.0, max(k, 2)), (tables.num_segments, 1))
    t = (tables.starts[:, None] + s * tables.durations[:, None]).ravel()
    out = {}
    for kind in limit_kinds(limits):
        with np.errstate(invalid="ignore", divide="ignore"):
            out[kind.name] = (t, kind.measure(tables, s).ravel())
    return out


def check_limits(
    traj: PiecewisePolynomial, limits: Limits | None, vehicle: VehicleParams | None = None
) -> LimitsReport:
    """Check a trajectory against limits, exactly, over its whole time range.

    Parameters
    ----------
    traj : PiecewisePolynomial
        The trajectory: axes 0..2 are x, y, z (m, world ENU), axis 3 (if any) the yaw
        (rad). A trajectory with fewer than 3 axes can be checked for its speed,
        acceleration, jerk and boxes only.
    limits : Limits or None
        The bounds. ``None`` takes :meth:`Limits.from_vehicle` of ``vehicle``.
    vehicle : VehicleParams, optional
        Supplies the gravity (it must equal ``limits.gravity``) and, when ``limits``
        has no ``thrust_range``, the collective thrust range from its rotor forces;
        required with ``limits.rotor_thrust`` (every rotor's force within its range,
        a certified check: :mod:`quadtraj.planning.limit_rotors`).

    Returns
    -------
    LimitsReport
        ``.ok`` and, per limit name, its peak, peak time, margin and violation
        intervals. See the module notes for how each is found (exactly, not sampled).

    Raises
    ------
    InvalidInputError
        Bad arguments, or a tilt or body-rate limit where the thrust vanishes (free
        fall, where the attitude is undefined).

    Examples
    --------
    >>> import numpy as np
    >>> from quadtraj import Limits, PiecewisePolynomial, check_limits
    >>> line = PiecewisePolynomial([0.0, 1.0], np.array([[[0.0, 0, 0], [2.0, 0, 0]]]))
    >>> report = check_limits(line, Limits(max_speed=1.5))
    >>> report.ok, report["speed"].peak
    (False, 2.0)
    """
    limits, g = resolve_limits(traj, limits, vehicle)
    tables = SegmentTables.from_trajectory(traj, g)
    checks = {kind.name: run_check(kind, tables) for kind in limit_kinds(limits)}
    if limits.rotor_thrust:
        from .limit_rotors import check_rotor_thrust

        assert vehicle is not None  # resolve_limits refuses rotor_thrust without a vehicle
        checks["rotor_thrust"] = check_rotor_thrust(traj, vehicle)
        checks = {name: checks[name] for name in limits.names}
    return LimitsReport(MappingProxyType(checks), all(c.ok for c in checks.values()))
