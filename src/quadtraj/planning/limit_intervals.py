"""Interval arithmetic on arrays, as a backend of the component-wise flatness map.

An :class:`Interval` holds ``N`` closed intervals ``[lo, hi]`` (arrays of shape
``(N,)``) and supports ``+ - * /``, negation, and (through :data:`INTERVAL`) ``sqrt``,
``sin`` and ``cos``, so that :func:`quadtraj.vehicle.flatness.flat_core`, written on
components for floats and arrays, also maps boxes of flat outputs to boxes that contain
every state the boxes allow (the *natural interval extension*). Every result is
rounded outwards by at least one ulp at each end, so the enclosures hold in floating point too;
a result that is undefined (a division by an interval containing zero, ``inf - inf``)
becomes ``[-inf, inf]``. The operations do not silence numpy's floating-point warnings
(``inf - inf``, overflow): callers wrap a whole evaluation in ``np.errstate``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["INTERVAL", "Interval"]

_TWO_PI = 2.0 * np.pi
_ULP = 2.0**-52
_TINY = 5e-324


def _out(lo, hi) -> Interval:
    """An Interval rounded outwards, undefined (NaN) ends widened to infinity."""
    # |x| 2^-52 is at least one ulp of x (and the tiny term covers x = 0); fmax / fmin
    # ignore a NaN: -inf (inf) there, the widened value elsewhere
    return Interval(np.fmax(lo - (np.abs(lo) * _ULP + _TINY), -np.inf),
                    np.fmin(hi + (np.abs(hi) * _ULP + _TINY), np.inf))


class Interval:
    """``N`` intervals ``[lo, hi]``; arithmetic with Intervals and plain floats."""

    __array_ufunc__ = None  # numpy defers to the reflected operators below
    __slots__ = ("hi", "lo")

    def __init__(self, lo, hi) -> None:
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)

    @staticmethod
    def _parts(x):
        if isinstance(x, Interval):
            return x.lo, x.hi
        return x, x

    def __add__(self, other):
        lo, hi = self._parts(other)
        return _out(self.lo + lo, self.hi + hi)

    __radd__ = __add__

    def __neg__(self):
        return Interval(-self.hi, -self.lo)

    def __sub__(self, other):
        lo, hi = self._parts(other)
        return _out(self.lo - hi, self.hi - lo)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if other is self:  # a square is never negative
            a, b = self.lo * self.lo, self.hi * self.hi
            lo = np.where((self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(a, b))
            return _out(lo, np.maximum(a, b))
        lo, hi = self._parts(other)
        if not isinstance(other, Interval):  # a number: two products
            a, b = self.lo * lo, self.hi * lo
            return _out(np.minimum(a, b), np.maximum(a, b))
        p = (self.lo * lo, self.lo * hi, self.hi * lo, self.hi * hi)
        return _out(np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3])),
                    np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3])))  # fmt: skip

    __rmul__ = __mul__

    def reciprocal(self) -> Interval:
        """``1 / x``; ``[-inf, inf]`` where the interval contains zero."""
        safe = (self.lo > 0) | (self.hi < 0)
        return _out(np.where(safe, 1.0 / self.hi, -np.inf), np.where(safe, 1.0 / self.lo, np.inf))

    def __truediv__(self, other):
        if isinstance(other, Interval):
            return self * other.reciprocal()
        return self * (1.0 / other)

    def __rtruediv__(self, other):
        return self.reciprocal() * other


class _IntervalBackend:
    """``sqrt``, ``sin`` and ``cos`` of Intervals (the functions ``flat_core`` calls)."""

    @staticmethod
    def sqrt(x: Interval) -> Interval:
        return _out(np.sqrt(np.maximum(x.lo, 0.0)), np.sqrt(np.maximum(x.hi, 0.0)))

    @staticmethod
    def cos(x: Interval) -> Interval:
        a, b = np.cos(x.lo), np.cos(x.hi)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        # a maximum 2 k pi or a minimum (2 k + 1) pi inside the interval
        top = np.ceil(x.lo / _TWO_PI) * _TWO_PI <= x.hi
        bottom = np.ceil((x.lo - np.pi) / _TWO_PI) * _TWO_PI + np.pi <= x.hi
        wide = ~(x.hi - x.lo < _TWO_PI)
        return _out(np.where(bottom | wide, -1.0, lo), np.where(top | wide, 1.0, hi))

    @classmethod
    def sin(cls, x: Interval) -> Interval:
        return cls.cos(x - 0.5 * np.pi)


INTERVAL = _IntervalBackend()
"""The interval backend for :func:`quadtraj.vehicle.flatness.flat_core`."""
