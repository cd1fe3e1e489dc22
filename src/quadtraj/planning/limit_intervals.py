"""Interval arithmetic on arrays, as a backend of the component-wise flatness map.

An :class:`Interval` holds ``N`` closed intervals ``[lo, hi]`` (stacked in one array of
shape ``(2, N)``) and supports ``+ - * /`` with Intervals and plain numbers, negation,
and (through :data:`INTERVAL`) ``sqrt``, ``sin`` and ``cos``, so that
:func:`quadtraj.vehicle.flatness.flat_core`, written on components for floats and
arrays, also maps boxes of flat outputs to boxes that contain every state the boxes
allow (the *natural interval extension*). Every result is rounded outwards by at least
one ulp at each end, so the enclosures hold in floating point too; a result that is
undefined (a division by an interval containing zero, ``inf - inf``) becomes
``[-inf, inf]``. The operations do not silence numpy's floating-point warnings
(``inf - inf``, overflow): callers wrap a whole evaluation in ``np.errstate``.
"""

from __future__ import annotations

import numpy as np

__all__: list[str] = []  # nothing here is user API (the names stay importable)

_TWO_PI = 2.0 * np.pi
_ULP = 2.0**-52
_TINY = 5e-324
_SIGN = np.array([[-1.0], [1.0]])  # the outward direction of each end
_UNBOUNDED = np.array([[-np.inf], [np.inf]])


def _out(v: np.ndarray) -> Interval:
    """An Interval from ends (2, N) rounded outwards, undefined (NaN) ends made infinite."""
    # |x| 2^-52 is at least one ulp of x, and the tiny term covers x = 0
    v = v + _SIGN * (np.abs(v) * _ULP + _TINY)
    return Interval(np.where(np.isnan(v), _UNBOUNDED, v))


class Interval:
    """``N`` intervals, ends ``v`` of shape (2, N): ``v[0]`` the lower, ``v[1]`` the upper."""

    __array_ufunc__ = None  # numpy defers to the reflected operators below
    __slots__ = ("v",)

    def __init__(self, v) -> None:
        self.v = np.asarray(v, dtype=float)

    @classmethod
    def of(cls, lo, hi) -> Interval:
        """The intervals ``[lo, hi]`` (arrays of shape (N,))."""
        return cls(np.stack([np.asarray(lo, float), np.asarray(hi, float)]))

    @property
    def lo(self) -> np.ndarray:
        return self.v[0]

    @property
    def hi(self) -> np.ndarray:
        return self.v[1]

    def __add__(self, other):
        return _out(self.v + (other.v if isinstance(other, Interval) else other))

    __radd__ = __add__

    def __neg__(self):
        return Interval(-self.v[::-1])

    def __sub__(self, other):
        return _out(self.v - (other.v[::-1] if isinstance(other, Interval) else other))

    def __rsub__(self, other):
        return _out(other - self.v[::-1])

    def __mul__(self, other):
        if other is self:  # a square is never negative
            a = self.v * self.v
            low = np.where((self.v[0] <= 0) & (self.v[1] >= 0), 0.0, np.minimum(a[0], a[1]))
            return _out(np.stack([low, np.maximum(a[0], a[1])]))
        if not isinstance(other, Interval):  # a number
            p = self.v * other
            return _out(p if other >= 0 else p[::-1])
        p = self.v[:, None] * other.v[None, :]  # (2, 2, N): every end times every end
        return _out(
            np.stack(
                [
                    np.minimum(np.minimum(p[0, 0], p[0, 1]), np.minimum(p[1, 0], p[1, 1])),
                    np.maximum(np.maximum(p[0, 0], p[0, 1]), np.maximum(p[1, 0], p[1, 1])),
                ]
            )
        )

    __rmul__ = __mul__

    def reciprocal(self) -> Interval:
        """``1 / x``; ``[-inf, inf]`` where the interval contains zero."""
        safe = (self.v[0] > 0) | (self.v[1] < 0)
        return _out(np.where(safe, 1.0 / self.v[::-1], _UNBOUNDED))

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
        return _out(np.sqrt(np.maximum(x.v, 0.0)))

    @staticmethod
    def cos(x: Interval) -> Interval:
        lo, hi = x.v
        c = np.cos(x.v)
        low, high = np.minimum(c[0], c[1]), np.maximum(c[0], c[1])
        # a maximum 2 k pi or a minimum (2 k + 1) pi inside the interval
        top = np.ceil(lo / _TWO_PI) * _TWO_PI <= hi
        bottom = np.ceil((lo - np.pi) / _TWO_PI) * _TWO_PI + np.pi <= hi
        wide = ~(hi - lo < _TWO_PI)
        return _out(np.stack([np.where(bottom | wide, -1.0, low), np.where(top | wide, 1.0, high)]))

    @classmethod
    def sin(cls, x: Interval) -> Interval:
        return cls.cos(x - 0.5 * np.pi)


INTERVAL = _IntervalBackend()
"""The interval backend for :func:`quadtraj.vehicle.flatness.flat_core`."""
