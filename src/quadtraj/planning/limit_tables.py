"""Normalised-time tables of a trajectory's segments, with the products the checks share.

On segment ``i`` of duration ``T_i`` every derivative of the trajectory is a polynomial in
``s = (t - t_i) / T_i in [0, 1]`` (values unchanged). :class:`SegmentTables` holds the
first three derivatives of the position axes and the yaw rate in that form, and builds
on demand (once) the thrust vector ``r'' + g e3`` and the squared norms the limit checks
(:mod:`quadtraj.planning.limit_polynomials`) need.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from .limit_algebra import bernstein_range, poly_cross, poly_dot, poly_values

#: The largest derivative magnitude (SI units) the limit checks take: its squares and the
#: products of the body-rate formula stay inside float64.
MAX_DERIVATIVE = 1e50

__all__: list[str] = []  # nothing here is user API (the names stay importable)


class SegmentTables:
    """Normalised-time tables of a trajectory's derivatives, with lazily built products.

    Build with :meth:`from_trajectory`. ``tables[k]`` (k = 1, 2, 3) has shape
    (M, n, A): derivative k of the A <= 3 position axes as polynomials in ``s`` on
    each segment; ``yaw`` (M, n) is the yaw rate (zero without a yaw axis).
    """

    def __init__(self, starts, durations, tables: dict, gravity: float, span: float) -> None:
        self.starts = starts
        self.durations = durations
        self.gravity = gravity
        self.span = span
        self.num_segments = starts.size
        self._cache: dict = dict(tables)
        self._parent: SegmentTables | None = None  # set by take(): values sliced on demand
        self._rows: np.ndarray | None = None

    def _peek(self, key):
        """The value cached under ``key``, here or (sliced) in the tables this was taken
        from; None when neither holds it."""
        if key in self._cache:
            return self._cache[key]
        if self._parent is None or key == "ends":
            return None
        value = self._parent._peek(key)
        if value is not None:
            rows = self._rows
            value = tuple(x[rows] for x in value) if isinstance(value, tuple) else value[rows]
            self._cache[key] = value
        return value

    @classmethod
    def from_trajectory(cls, trajectory: PiecewisePolynomial, gravity: float) -> SegmentTables:
        """Tables of a trajectory: axes 0..2 are x, y, z (m), axis 3 (if any) the yaw (rad)."""
        return cls.from_coefficients(
            trajectory.coefficients,
            trajectory.breaks[:-1],
            trajectory.durations,
            gravity,
            trajectory.duration,
        )

    @classmethod
    def from_coefficients(
        cls, coef: np.ndarray, starts, durations, gravity: float, span: float
    ) -> SegmentTables:
        """Tables of segments given by ascending local-time coefficients (M, n, D)."""
        from .. import _core

        d1, d2, d3, yaw = _core.piece_tables(
            np.ascontiguousarray(coef, dtype=float), np.ascontiguousarray(durations, dtype=float)
        )
        for k, d in ((1, d1), (2, d2), (3, d3)):
            # sum |c_j| bounds the value on s in [0, 1]; the checks square and multiply them
            with np.errstate(over="ignore", invalid="ignore"):
                largest = float(np.abs(d).sum(axis=1).max()) if d.size else 0.0
            if not largest <= MAX_DERIVATIVE:
                raise InvalidInputError(
                    f"`trajectory` derivative {k} reaches about {largest:.3g} (SI units); the "
                    f"limit checks need it below {MAX_DERIVATIVE:g} to stay inside float64"
                )
        tables: dict[int | str, np.ndarray] = {1: d1, 2: d2, 3: d3, "yaw": yaw}
        return cls(starts, durations, tables, gravity, span)

    def derivative(self, k: int) -> np.ndarray:
        """Derivative ``k`` (1, 2 or 3) of the position axes in ``s``, shape (M, n, A)."""
        return self._peek(k)

    def yaw_rate(self) -> np.ndarray:
        """``psi'`` in ``s``, shape (M, n); zero when the trajectory has no yaw axis."""
        return self._peek("yaw")

    def product(self, name: str) -> np.ndarray:
        """``thrust`` (M, n, 3), ``P``, ``N`` (M, n) polynomials, built once."""
        value = self._peek(name)
        if value is None:
            if name == "thrust":
                t = self.derivative(2).copy()
                t[:, 0, 2] += self.gravity
                value = t
            elif name == "P":
                t = self.product("thrust")
                value = poly_dot(t, t)
            else:  # "N"
                c = poly_cross(self.product("thrust"), self.derivative(3))
                value = poly_dot(c, c)
            self._cache[name] = value
        return value

    def cached(self, key, build):
        """``build()``, computed once per tables object (or the one it was taken from)."""
        value = self._peek(key)
        if value is None:
            value = self._cache[key] = build()
        return value

    def ranges(self, k) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis lower and upper bounds (M, A) of derivative ``k`` (or ``"thrust"``)."""

        def build():
            c = self.product("thrust") if k == "thrust" else self.derivative(k)
            lo, hi = bernstein_range(np.moveaxis(c, 2, 1).reshape(-1, c.shape[1]))
            return lo.reshape(-1, c.shape[2]), hi.reshape(-1, c.shape[2])

        return self.cached(("range", k), build)

    @property
    def ends(self) -> np.ndarray:
        """The points ``s = 0, 1`` of every segment, (M, 2), read-only; values there are cached."""

        def build():
            out = np.tile([0.0, 1.0], (self.num_segments, 1))
            out.flags.writeable = False
            return out

        return self.cached("ends", build)

    def _at(self, key, c: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Values of the table ``c`` (named ``key``) at ``s`` (M, C), cached at :attr:`ends`.

        At the ends the values are the constant term and Horner's sum at ``s = 1`` (the
        same additions in the same order, so the same floats).
        """
        if s is not self._cache.get("ends"):
            return poly_values(c, s)

        def build():
            top = c[:, -1].copy()
            for j in range(c.shape[1] - 2, -1, -1):
                top += c[:, j]
            return np.stack([c[:, 0], top], axis=1)

        return self.cached(("at ends", key), build)

    def values(self, k: int, s: np.ndarray) -> np.ndarray:
        """Derivative ``k`` of the position axes at points ``s`` (M, C) -> (M, C, A)."""
        return self._at(k, self.derivative(k), s)

    def thrust_values(self, s: np.ndarray) -> np.ndarray:
        """The thrust vector ``r'' + g e3`` at ``s`` (M, C) -> (M, C, 3), m/s^2."""
        return self._at("thrust", self.product("thrust"), s)

    def yaw_values(self, s: np.ndarray) -> np.ndarray:
        """The yaw rate ``psi'`` (in ``s``) at ``s`` (M, C) -> (M, C)."""
        return self._at("yaw", self.yaw_rate(), s)

    def take(self, segments: np.ndarray) -> SegmentTables:
        """The tables of some segments only: what these tables hold (products included) is
        sliced from them when first asked for."""
        out = SegmentTables(
            self.starts[segments], self.durations[segments], {}, self.gravity, self.span
        )
        out._parent, out._rows = self, segments
        return out

    def scaled(self, factor: float) -> SegmentTables:
        """The tables of the trajectory flown ``factor`` times slower (derivative k / factor**k)."""
        tables: dict[int | str, np.ndarray] = {k: self.derivative(k) / factor**k for k in (1, 2, 3)}
        tables["yaw"] = self.yaw_rate() / factor
        t0 = self.starts[0] if self.num_segments else 0.0
        return SegmentTables(
            t0 + (self.starts - t0) * factor,
            self.durations * factor,
            tables,
            self.gravity,
            self.span * factor,
        )
