"""The polynomials behind the exact limit checks, per segment in normalised time.

On segment ``i`` of duration ``T_i`` every derivative of the trajectory is a polynomial in
``s = (t - t_i) / T_i in [0, 1]`` (values unchanged). Each limited quantity ``m(t)`` is
either a norm of such polynomials or an algebraic function of them, and two families of
polynomials locate everything a check needs:

* *critical* polynomials, whose real roots in ``[0, 1]`` together with ``s = 0, 1``
  contain every local extremum of ``m`` on the segment (the exact peak is the largest
  value there);
* *crossing* polynomials, whose roots contain every point where ``m`` equals its
  bound (the ends of the violation intervals).

With ``t = r'' + g e3`` (the mass-normalised thrust vector), ``P = |t|^2``, ``j = r'''``
and ``N = |t x j|^2``:

============  ==============================  =============================  ======================
quantity      m(s)                            critical                       crossing
============  ==============================  =============================  ======================
speed (k=1)   ``|r^(k)|``                     ``(|r^(k)|^2)'``               ``|r^(k)|^2 - L^2``
box (k)       ``max_d |r_d^(k)| / b_d``       ``r_d^(k)'`` for each d        ``r_d^(k) -+ b_d``
thrust        ``sqrt(P)``                     ``P'``                         ``P - hi^2, P - lo^2``
tilt          ``atan2(|t_xy|, t_z)``          ``2 t_z' P - t_z P'``          ``t_z^2 - cos^2 L P, t_z``
body rate     ``sqrt(N) / P``                 ``N' P - 2 N P'``              ``N - L^2 P^2``
yaw rate      ``|psi'|``                      ``psi''``                      ``psi' -+ L``
============  ==============================  =============================  ======================

The tilt's critical polynomial is the numerator of ``d/ds cos(tilt) = d/ds (t_z /
sqrt(P))``. The roll/pitch body rate: the flatness map (Mellinger and Kumar 2011) gives
``h = (j - (z_B . j) z_B) / |t|`` and ``p = -h . y_B``, ``q = h . x_B`` with ``x_B, y_B``
an orthonormal basis of the plane normal to ``z_B``, so ``p^2 + q^2 = |h|^2 =
|t x j|^2 / |t|^4`` whatever the yaw. Its extrema are the roots of the numerator of
``d/ds (N / P^2)`` (``P`` > 0 wherever the attitude is defined). Every check is thus
exact up to the accuracy of polynomial roots; none samples.
"""

from __future__ import annotations

import math

import numpy as np

from .limit_algebra import (
    bernstein_range,
    poly_add,
    poly_add_constant,
    poly_derivative,
    poly_dot,
    poly_mul,
    sum_last,
)
from .limit_tables import SegmentTables

__all__: list[str] = []  # nothing here is user API (the names stay importable)


class LimitKind:
    """One limited quantity: its measure, critical and crossing polynomials.

    ``bound`` is the upper bound, ``lower`` the lower one (thrust only, else None).
    """

    unit = ""

    def __init__(self, name: str, bound: float, lower: float | None = None, *, param=None) -> None:
        self.name = name
        self.bound = bound
        self.lower = lower
        self.param = param

    def measure(self, tables: SegmentTables, s: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def critical(self, tables: SegmentTables) -> list[np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def upper_bound(self, tables: SegmentTables) -> np.ndarray:  # pragma: no cover
        """A bound (M,) on the measure over each segment, cheap and conservative."""
        raise NotImplementedError

    def lower_bound(self, tables: SegmentTables) -> np.ndarray:
        """A lower bound (M,) on the measure over each segment (two-sided limits)."""
        return np.zeros(tables.num_segments)

    def crude_bounds(self, tables: SegmentTables):
        """Cheaper, looser ``(upper, lower)`` bounds (M,) from per-axis ranges, or None.

        Applied before :meth:`upper_bound` so that the products it needs are built only
        on the segments the crude bounds cannot rule out.
        """
        return None

    def crossing(self, tables: SegmentTables) -> list[np.ndarray]:  # pragma: no cover
        raise NotImplementedError


def _largest_sq(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Upper bound (M,) of ``|x|^2`` over the boxes ``lo <= x <= hi`` (M, A)."""
    return sum_last(np.maximum(lo * lo, hi * hi))


def _smallest_sq(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Lower bound (M,) of ``|x|^2`` over the boxes: per axis 0 if the range holds 0."""
    gap = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    return sum_last(gap * gap)


def _norm_last(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (of 1 to 3 components)."""
    return np.sqrt(sum_last(x * x))


def _thrust_vanishes(t: np.ndarray, gravity: float) -> np.ndarray:
    """Where the thrust vector is below 1e-9 g: the attitude is undefined (free fall)."""
    return sum_last(t * t) < (1e-9 * gravity) ** 2


class _Norm(LimitKind):
    """``|r^(k)|`` with ``k = param``."""

    def measure(self, tables, s):
        return _norm_last(tables.values(self.param, s))

    def _square(self, tables):
        x = tables.derivative(self.param)
        return tables.cached(("square", self.param), lambda: poly_dot(x, x))

    def crude_bounds(self, tables):
        return np.sqrt(_largest_sq(*tables.ranges(self.param))), None

    def critical(self, tables):
        return [poly_derivative(self._square(tables))]

    def upper_bound(self, tables):
        return np.sqrt(np.maximum(bernstein_range(self._square(tables))[1], 0.0))

    def crossing(self, tables):
        return [poly_add_constant(self._square(tables), -(self.bound**2))]


class _Box(LimitKind):
    """``max_d |r_d^(k)| / box_d``: ``param = (k, box)``, bound 1."""

    def measure(self, tables, s):
        k, box = self.param
        v = tables.values(k, s)
        out = np.abs(v[..., 0]) / box[0]
        for d in range(1, v.shape[-1]):
            out = np.maximum(out, np.abs(v[..., d]) / box[d])
        return out

    def critical(self, tables):
        x = tables.derivative(self.param[0])
        return [poly_derivative(x[:, :, d]) for d in range(x.shape[2])]

    def upper_bound(self, tables):
        k, box = self.param
        lo, hi = tables.ranges(k)  # per axis, (M, A)
        out = np.maximum(-lo[:, 0], hi[:, 0]) / box[0]
        for d in range(1, lo.shape[1]):
            out = np.maximum(out, np.maximum(-lo[:, d], hi[:, d]) / box[d])
        return out

    def crossing(self, tables):
        k, box = self.param
        x = tables.derivative(k)
        return [
            poly_add_constant(x[:, :, d], sign * box[d])
            for d in range(x.shape[2])
            for sign in (-1.0, 1.0)
        ]


class _Thrust(LimitKind):
    unit = "m/s^2"

    def measure(self, tables, s):
        return _norm_last(tables.thrust_values(s))

    def critical(self, tables):
        return [poly_derivative(tables.product("P"))]

    def upper_bound(self, tables):
        return np.sqrt(np.maximum(bernstein_range(tables.product("P"))[1], 0.0))

    def lower_bound(self, tables):
        return np.sqrt(np.maximum(bernstein_range(tables.product("P"))[0], 0.0))

    def crude_bounds(self, tables):
        lo, hi = tables.ranges("thrust")
        return np.sqrt(_largest_sq(lo, hi)), np.sqrt(_smallest_sq(lo, hi))

    def crossing(self, tables):
        p = tables.product("P")
        out = [poly_add_constant(p, -(self.bound**2))]
        if self.lower:
            out.append(poly_add_constant(p, -(self.lower**2)))
        return out


class _Tilt(LimitKind):
    unit = "rad"

    def measure(self, tables, s):
        t = tables.thrust_values(s)
        tilt = np.arctan2(np.hypot(t[..., 0], t[..., 1]), t[..., 2])
        return np.where(_thrust_vanishes(t, tables.gravity), np.nan, tilt)

    def critical(self, tables):
        tz = tables.product("thrust")[:, :, 2]
        p = tables.product("P")
        return [poly_add(2.0 * poly_mul(poly_derivative(tz), p), -poly_mul(tz, poly_derivative(p)))]

    def upper_bound(self, tables):
        # tan(tilt) = |t_xy| / t_z <= sqrt(max |t_xy|^2) / min t_z when min t_z > 0
        t = tables.product("thrust")
        tz_lo = bernstein_range(t[:, :, 2])[0]
        xy_hi = bernstein_range(poly_dot(t[:, :, :2], t[:, :, :2]))[1]
        bound = np.arctan2(np.sqrt(np.maximum(xy_hi, 0.0)), tz_lo)
        return np.where(tz_lo > 0, bound, np.pi)

    def crude_bounds(self, tables):
        lo, hi = tables.ranges("thrust")
        bound = np.arctan2(np.sqrt(_largest_sq(lo[:, :2], hi[:, :2])), lo[:, 2])
        return np.where(lo[:, 2] > 0, bound, np.pi), None

    def crossing(self, tables):
        tz = tables.product("thrust")[:, :, 2]
        p = tables.product("P")
        return [poly_add(poly_mul(tz, tz), -(math.cos(self.bound) ** 2) * p), tz]


class _BodyRate(LimitKind):
    unit = "rad/s"

    def measure(self, tables, s):
        t = tables.thrust_values(s)
        j = tables.values(3, s)
        # |t x j| by components (numpy's cross moves axes around on every call)
        cx = t[..., 1] * j[..., 2] - t[..., 2] * j[..., 1]
        cy = t[..., 2] * j[..., 0] - t[..., 0] * j[..., 2]
        cz = t[..., 0] * j[..., 1] - t[..., 1] * j[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.sqrt(cx * cx + cy * cy + cz * cz) / sum_last(t * t)
        return np.where(_thrust_vanishes(t, tables.gravity), np.nan, rate)

    def critical(self, tables):
        n, p = tables.product("N"), tables.product("P")
        return [poly_add(poly_mul(poly_derivative(n), p), -2.0 * poly_mul(n, poly_derivative(p)))]

    def upper_bound(self, tables):
        n_hi = bernstein_range(tables.product("N"))[1]
        p_lo = bernstein_range(tables.product("P"))[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(p_lo > 0, np.sqrt(np.maximum(n_hi, 0.0)) / p_lo, np.inf)

    def crude_bounds(self, tables):
        # |t x j| <= |t| |j| and |t|^2 >= its smallest value on the thrust's box
        lo, hi = tables.ranges("thrust")
        p_lo = _smallest_sq(lo, hi)
        num = np.sqrt(_largest_sq(lo, hi) * _largest_sq(*tables.ranges(3)))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(p_lo > 0, num / p_lo, np.inf), None

    def crossing(self, tables):
        n, p = tables.product("N"), tables.product("P")
        return [poly_add(n, -(self.bound**2) * poly_mul(p, p))]


class _YawRate(LimitKind):
    unit = "rad/s"

    def measure(self, tables, s):
        return np.abs(tables.yaw_values(s))

    def critical(self, tables):
        return [poly_derivative(tables.yaw_rate())]

    def upper_bound(self, tables):
        lo, hi = bernstein_range(tables.yaw_rate())
        return np.maximum(-lo, hi)

    def crossing(self, tables):
        y = tables.yaw_rate()
        return [poly_add_constant(y, -self.bound), poly_add_constant(y, self.bound)]


def _norm_kind(unit: str):
    return type(f"_Norm_{unit}", (_Norm,), {"unit": unit})


KINDS = {
    "speed": (_norm_kind("m/s"), 1),
    "acceleration": (_norm_kind("m/s^2"), 2),
    "jerk": (_norm_kind("m/s^3"), 3),
    "velocity_box": (_Box, 1),
    "acceleration_box": (_Box, 2),
    "jerk_box": (_Box, 3),
    "tilt": (_Tilt, None),
    "thrust": (_Thrust, None),
    "body_rate": (_BodyRate, None),
    "yaw_rate": (_YawRate, None),
}
"""Each check's class and the derivative it limits (None for the algebraic ones)."""
