"""Heuristic segment durations: the usual first guesses for time allocation.

Each function maps waypoints to one duration per segment from the straight-line distance
between consecutive waypoints (Euclidean norm over every column given; pass only the
position columns if the waypoints also hold yaw). They ignore the curvature the
polynomial will have and are meant as starting points for
:func:`quadtraj.planning.allocation.allocate_times`, or as quick allocations on their own.

* :func:`constant_speed_durations`: distance / speed, the rule RotorPy's minimum-snap
  trajectory uses (average speed).
* :func:`trapezoidal_durations`: the time of a rest-to-rest trapezoidal (or, for short
  segments, triangular) velocity profile under a speed and an acceleration limit, the
  "velocity ramp" estimate of mav_trajectory_generation.
* :func:`nfabian_durations`: the empirical estimate that mav_trajectory_generation
  (ETH Zurich ASL; Burri, Oleynikova, Achtelik and Siegwart, and the polynomial
  planning of Richter, Bry and Roy, ISRR 2013) calls "Nfabian": twice the cruise time
  ``d / v_max``, inflated by a factor that is large for short segments and decays
  exponentially with the cruise time, with the tuning constant 6.5 found there by
  experiment. The multiplier is ``1 + c * (v_max / a_max) * exp(-2 d / v_max)``.

:func:`starting_durations` turns one of them (or the user's durations) into the start of
:func:`~quadtraj.planning.allocation.allocate_times`: within the planner's duration-ratio
limit (:func:`limit_ratio`), inside the bounds and rescaled to the optimum of the time
trade-off (or to a fixed total).

Zero-length segments (a waypoint repeated to hover) have no distance-based duration;
each function raises unless ``min_duration`` gives them a floor, and never changes a
duration silently otherwise.
"""

from __future__ import annotations

import math

import numpy as np

from .._checks import as_float_array, describe, require_positive, scaled_norm
from ..errors import InvalidInputError
from .allocation_solver import Bounds, Course, fit_total

__all__ = ["constant_speed_durations", "nfabian_durations", "trapezoidal_durations"]

#: The tuning constant of mav_trajectory_generation's Nfabian estimate.
NFABIAN_CONSTANT = 6.5


def segment_lengths(waypoints) -> np.ndarray:
    """Straight-line distance between consecutive waypoints.

    Parameters
    ----------
    waypoints : array_like, shape (n, D)
        Waypoints, one row per node (metres for positions).

    Returns
    -------
    ndarray, shape (n - 1,)
        Euclidean distances, metres.
    """
    w = as_float_array("waypoints", waypoints, ndim=2)
    if w.shape[0] < 2:
        raise InvalidInputError(f"`waypoints` must hold at least 2 points; got {w.shape[0]}")
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(w, axis=0)
    if not np.isfinite(steps).all():
        i = int(np.argmax(~np.isfinite(steps).all(axis=1)))
        raise InvalidInputError(
            f"`waypoints`: the step from waypoints[{i}] to waypoints[{i + 1}] overflows float64"
        )
    out = scaled_norm(steps, axis=1)
    if not np.isfinite(out).all():
        i = int(np.argmax(~np.isfinite(out)))
        raise InvalidInputError(
            f"`waypoints`: the distance from waypoints[{i}] to waypoints[{i + 1}] overflows float64"
        )
    return out


def _floored(durations: np.ndarray, lengths: np.ndarray, min_duration, rates: str) -> np.ndarray:
    if not np.isfinite(durations).all():
        i = int(np.argmax(~np.isfinite(durations)))
        raise InvalidInputError(
            f"`{rates}`: segment {i} ({float(lengths[i]):.6g} m) would last longer than float64 "
            "holds; give larger rates or shorter segments"
        )
    min_duration = float(as_float_array("min_duration", min_duration, ndim=0))
    if min_duration < 0:
        raise InvalidInputError(
            f"`min_duration` must be finite and >= 0; got {describe(min_duration)}"
        )
    out = np.maximum(durations, min_duration)
    if np.any(out <= 0):
        i = int(np.argmax(out <= 0))
        raise InvalidInputError(
            f"`waypoints`: segment {i} has length {describe(float(lengths[i]))} m, so its duration would be "
            "0 s; remove the repeated waypoint or pass `min_duration` > 0"
        )
    return out


def constant_speed_durations(waypoints, speed: float, *, min_duration: float = 0.0) -> np.ndarray:
    """Durations at a constant speed: ``max(distance / speed, min_duration)``.

    Parameters
    ----------
    waypoints : array_like, shape (n, D)
        Waypoints, metres.
    speed : float
        Average speed, m/s (> 0).
    min_duration : float, optional
        Floor on every duration, seconds (default 0: zero-length segments raise).

    Returns
    -------
    ndarray, shape (n - 1,)
        Segment durations, seconds.

    Examples
    --------
    >>> constant_speed_durations([[0, 0, 0], [3, 4, 0]], speed=2.0).tolist()
    [2.5]
    """
    v = require_positive("speed", speed)
    d = segment_lengths(waypoints)
    with np.errstate(over="ignore"):
        t = d / v
    return _floored(t, d, min_duration, "speed")


def trapezoidal_durations(
    waypoints, v_max: float, a_max: float, *, min_duration: float = 0.0
) -> np.ndarray:
    """Durations of rest-to-rest trapezoidal velocity profiles.

    A segment of length ``d`` accelerates at ``a_max`` to ``v_max``, cruises and brakes
    at ``a_max``: ``T = d / v_max + v_max / a_max`` when ``d >= v_max**2 / a_max``,
    otherwise the triangular profile ``T = 2 sqrt(d / a_max)`` (never reaches v_max).

    Parameters
    ----------
    waypoints : array_like, shape (n, D)
        Waypoints, metres.
    v_max : float
        Speed limit, m/s (> 0).
    a_max : float
        Acceleration limit, m/s**2 (> 0).
    min_duration : float, optional
        Floor on every duration, seconds.

    Returns
    -------
    ndarray, shape (n - 1,)
        Segment durations, seconds.

    Examples
    --------
    >>> trapezoidal_durations([[0.0], [1.0], [5.0]], v_max=2.0, a_max=1.0).tolist()
    [2.0, 4.0]
    """
    v = require_positive("v_max", v_max)
    a = require_positive("a_max", a_max)
    d = segment_lengths(waypoints)
    with np.errstate(over="ignore", invalid="ignore"):
        t = np.where(d >= v * v / a, d / v + v / a, 2.0 * np.sqrt(d / a))
    return _floored(t, d, min_duration, "v_max` and `a_max")


def nfabian_durations(
    waypoints,
    v_max: float,
    a_max: float,
    *,
    constant: float = NFABIAN_CONSTANT,
    min_duration: float = 0.0,
) -> np.ndarray:
    """The Nfabian estimate of mav_trajectory_generation (see the module notes).

    ``T = 2 (d / v_max) (1 + constant * (v_max / a_max) * exp(-2 d / v_max))``.

    Parameters
    ----------
    waypoints : array_like, shape (n, D)
        Waypoints, metres.
    v_max : float
        Speed limit, m/s (> 0).
    a_max : float
        Acceleration limit, m/s**2 (> 0).
    constant : float, optional
        The empirical constant, 6.5 in mav_trajectory_generation (>= 0).
    min_duration : float, optional
        Floor on every duration, seconds.

    Returns
    -------
    ndarray, shape (n - 1,)
        Segment durations, seconds.
    """
    v = require_positive("v_max", v_max)
    a = require_positive("a_max", a_max)
    c = float(as_float_array("constant", constant, ndim=0))
    if c < 0:
        raise InvalidInputError(f"`constant` must be >= 0; got {describe(constant)}")
    d = segment_lengths(waypoints)
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        cruise = d / v
        t = 2.0 * cruise * (1.0 + c * (v / a) * np.exp(-2.0 * cruise))
    return _floored(t, d, min_duration, "v_max` and `a_max")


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


_INITIAL_NAMES = ("nfabian", "trapezoid", "constant_speed")


def _given_durations(initial, bounds: Bounds, course: Course) -> np.ndarray:
    """The user's starting durations (M,), s, checked against the bounds and the ratio."""
    lo, hi = bounds.lo, bounds.hi
    t0 = as_float_array("initial", initial, shape=lo.shape)
    if np.any(t0 < lo) or np.any(t0 > hi):
        i = int(np.argmax((t0 < lo) | (t0 > hi)))
        raise InvalidInputError(
            f"`initial[{i}]`={describe(float(t0[i]))} s lies outside its bounds [{describe(float(lo[i]))}, {describe(float(hi[i]))}] s"
        )
    if not course.admissible(t0):
        ratio = np.maximum(t0[1:] / t0[:-1], t0[:-1] / t0[1:])
        i = int(np.argmax(ratio))
        raise InvalidInputError(
            f"`initial`: adjacent durations initial[{i}]={describe(float(t0[i]))} s and "
            f"initial[{i + 1}]={describe(float(t0[i + 1]))} s differ by more than the planner's "
            f"limit factor {course.ratio_limit:g} for order {course.order}"
        )
    return t0


def _heuristic_shape(name: str, waypoints: np.ndarray, ratio_limit: float) -> np.ndarray:
    """The named heuristic's durations (M,) at unit speed and acceleration, ratio-limited."""
    # lengths in the position axes only: a heading column (radians) is not a distance
    d = segment_lengths(np.asarray(waypoints, dtype=float)[:, :3])
    floor = 1e-3 * d.max() if d.max() > 0 else 1.0
    pts = np.concatenate([[0.0], np.cumsum(np.maximum(d, floor))])[:, None]
    if name == "nfabian":
        shape = nfabian_durations(pts, 1.0, 1.0)
    elif name == "trapezoid":
        shape = trapezoidal_durations(pts, 1.0, 1.0)
    else:
        shape = constant_speed_durations(pts, 1.0)
    return limit_ratio(shape, ratio_limit)


def _scaled_to_trade_off(shape, bounds: Bounds, course: Course, weight: float) -> np.ndarray:
    """The shape scaled to the time trade-off's optimum (exact when E is homogeneous)."""
    lo, hi = bounds.lo, bounds.hi
    total = np.inf if bounds.total is None else bounds.total
    t0 = fit_total(shape, lo, hi, float(np.clip(shape.sum(), lo.sum(), hi.sum())))
    e0 = course.plan(t0).cost
    if weight > 0 and e0 > 0:
        # the scale minimising a**(1-2r) E + w a S when E is homogeneous (zero fixed derivatives)
        r = course.order
        # in logarithms: weights and energies near the ends of float64 overflow the product
        log_total = (math.log(2 * r - 1) + math.log(e0) - math.log(weight)) / (2 * r) + (
            1.0 - 1.0 / (2 * r)
        ) * math.log(t0.sum())
        target = math.exp(min(max(log_total, math.log(lo.sum())), math.log(hi.sum())))
        if bounds.kind == "upper":
            target = min(target, total)
        t0 = fit_total(shape, lo, hi, target)
    elif bounds.kind == "upper":
        t0 = fit_total(shape, lo, hi, min(total, t0.sum()))
    return t0


def starting_durations(initial, bounds: Bounds, course: Course, weight: float) -> np.ndarray:
    """The start of an allocation: the user's durations as given, or a heuristic rescaled.

    Parameters
    ----------
    initial : array_like of shape (M,), str or None
        Durations, s, or a name in ``("nfabian", "trapezoid", "constant_speed")`` (None:
        "nfabian").
    bounds : Bounds
        The allocation's validated bounds and total.
    course : Course
        The allocation's problem (its waypoints, order and duration-ratio limit).
    weight : float
        The time weight ``K_tau``.

    Returns
    -------
    ndarray, shape (M,)
        Durations, s, inside the bounds, within the planner's ratio limit and on a fixed
        total.
    """
    if initial is not None and not isinstance(initial, str):
        return _given_durations(initial, bounds, course)
    name = "nfabian" if initial is None else initial
    if name not in _INITIAL_NAMES:
        raise InvalidInputError(
            f"`initial` must be durations of shape {bounds.lo.shape} or one of {_INITIAL_NAMES}; "
            f"got {describe(initial)}"
        )
    shape = _heuristic_shape(name, course.waypoints, course.ratio_limit)
    if bounds.kind == "equal" and bounds.total is not None:
        return fit_total(shape, bounds.lo, bounds.hi, bounds.total)
    return _scaled_to_trade_off(shape, bounds, course, weight)
