"""The polynomials behind the exact limit checks, per piece in normalised time.

On piece ``i`` of duration ``T_i`` every derivative of the trajectory is a polynomial in
``s = (t - t_i) / T_i in [0, 1]`` (values unchanged). Each limited quantity ``m(t)`` is
either a norm of such polynomials or an algebraic function of them, and two families of
polynomials locate everything a check needs:

* *critical* polynomials, whose real roots in ``[0, 1]`` together with ``s = 0, 1``
  contain every local extremum of ``m`` on the piece (the exact peak is the largest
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

from ..polynomial import PiecewisePolynomial

__all__: list[str] = []  # nothing here is user API (the names stay importable)


# ---------------------------------------------------------------------- batched algebra
_CONVOLUTION: dict[tuple[int, int], np.ndarray] = {}


def poly_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Products of ``M`` pairs of polynomials, ascending coefficients (M, na), (M, nb).

    The outer products of the coefficients summed along anti-diagonals: one matrix
    product with a 0/1 matrix of shape (na nb, na + nb - 1).
    """
    na, nb = a.shape[1], b.shape[1]
    if (na, nb) not in _CONVOLUTION:
        sums = np.zeros((na * nb, na + nb - 1))
        sums[np.arange(na * nb), (np.arange(na)[:, None] + np.arange(nb)[None, :]).ravel()] = 1.0
        _CONVOLUTION[(na, nb)] = sums
    outer = (a[:, :, None] * b[:, None, :]).reshape(a.shape[0], na * nb)
    return outer @ _CONVOLUTION[(na, nb)]


def _add(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = max(a.shape[1], b.shape[1])
    out = np.zeros((a.shape[0], n))
    out[:, : a.shape[1]] += a
    out[:, : b.shape[1]] += b
    return out


def poly_derivative(a: np.ndarray) -> np.ndarray:
    """d/ds of ``M`` polynomials (M, n) -> (M, max(n - 1, 1))."""
    if a.shape[1] == 1:
        return np.zeros_like(a)
    return a[:, 1:] * np.arange(1, a.shape[1], dtype=float)


def poly_add_constant(a: np.ndarray, c: float) -> np.ndarray:
    """``a + c`` for ``M`` polynomials."""
    out = a.copy()
    out[:, 0] += c
    return out


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Sum over the last axis of products: (M, n, A) . (M, m, A) -> (M, n + m - 1)."""
    return _sum_last(_products(x, y))


def _products(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Component-wise products (M, n, A) * (M, m, A) -> (M, n + m - 1, A), one batched call."""
    m, a = x.shape[0], x.shape[2]
    flat = poly_mul(
        x.transpose(0, 2, 1).reshape(m * a, x.shape[1]),
        y.transpose(0, 2, 1).reshape(m * a, y.shape[1]),
    )
    return flat.reshape(m, a, x.shape[1] + y.shape[1] - 1).transpose(0, 2, 1)


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Cross products of polynomial 3-vectors (M, n, 3) x (M, m, 3) -> (M, n + m - 1, 3)."""
    first = _products(x[:, :, [1, 2, 0]], y[:, :, [2, 0, 1]])
    return first - _products(x[:, :, [2, 0, 1]], y[:, :, [1, 2, 0]])


_BERNSTEIN: dict[int, np.ndarray] = {}


def bernstein_range(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of ``M`` polynomials (M, n) on ``s in [0, 1]``, shape (M,) each.

    The smallest and largest Bernstein coefficients bound a polynomial on the unit
    interval (the convex-hull property): ``b_k = sum_{j <= k} C(k, j) / C(n, j) a_j``.
    """
    b = bernstein_matrix(a.shape[1]) @ a.T  # (n, M): reduced along its long rows (fast)
    return b.min(axis=0), b.max(axis=0)


def bernstein_matrix(n: int) -> np.ndarray:
    """(n, n): Bernstein coefficients on [0, 1] = this @ ascending power coefficients."""
    if n not in _BERNSTEIN:
        w = np.zeros((n, n))
        for k in range(n):
            for j in range(k + 1):
                w[k, j] = math.comb(k, j) / math.comb(n - 1, j)
        _BERNSTEIN[n] = w
    return _BERNSTEIN[n]


def _horner(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Values of (M, n, ...) polynomials at (M, C) points -> (M, C, ...)."""
    extra = (None,) * (c.ndim - 2)
    ss = s[(..., *extra)]
    out = np.broadcast_to(c[:, None, -1], (c.shape[0], s.shape[1], *c.shape[2:])).copy()
    for j in range(c.shape[1] - 2, -1, -1):
        out *= ss
        out += c[:, None, j]
    return out


# ---------------------------------------------------------------------- tables
_SPLIT: dict[tuple[int, int], np.ndarray] = {}


def split_matrices(n: int, parts: int) -> np.ndarray:
    """(parts, n, n): coefficients of ``p((i + u) / parts)`` in ``u`` from those of ``p(s)``."""
    key = (n, parts)
    if key not in _SPLIT:
        out = np.zeros((parts, n, n))
        h = 1.0 / parts
        for i in range(parts):
            a = i * h
            for j in range(n):
                for k in range(j, n):
                    out[i, j, k] = math.comb(k, j) * a ** (k - j) * h**j
        _SPLIT[key] = out
    return _SPLIT[key]


class PieceTables:
    """Normalised-time tables of a trajectory's derivatives, with lazily built products.

    Build with :meth:`from_trajectory`. ``tables[k]`` (k = 1, 2, 3) has shape
    (M, n, A): derivative k of the A <= 3 position axes as polynomials in ``s`` on
    each piece; ``yaw`` (M, n) is the yaw rate (zero without a yaw axis).
    """

    def __init__(self, starts, durations, tables: dict, gravity: float, span: float) -> None:
        self.starts = starts
        self.durations = durations
        self.gravity = gravity
        self.span = span
        self.num_pieces = starts.size
        self._cache: dict = dict(tables)

    @classmethod
    def from_trajectory(cls, trajectory: PiecewisePolynomial, gravity: float) -> PieceTables:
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
    ) -> PieceTables:
        """Tables of pieces given by ascending local-time coefficients (M, n, D)."""
        dim = coef.shape[2]
        axes = slice(0, min(3, dim))
        tables: dict[int | str, np.ndarray] = {}
        c = coef
        powers = durations[:, None] ** np.arange(max(coef.shape[1] - 1, 1))
        for k in (1, 2, 3):
            if c.shape[1] > 1:  # d/dt of ascending local-time coefficients
                c = c[:, 1:] * np.arange(1, c.shape[1], dtype=float)[None, :, None]
            else:
                c = np.zeros_like(c)
            scale = powers[:, : c.shape[1]]
            tables[k] = c[:, :, axes] * scale[:, :, None]
            if k == 1:
                tables["yaw"] = c[:, :, 3] * scale if dim >= 4 else np.zeros((durations.size, 1))
        return cls(starts, durations, tables, gravity, span)

    def derivative(self, k: int) -> np.ndarray:
        """Derivative ``k`` (1, 2 or 3) of the position axes in ``s``, shape (M, n, A)."""
        return self._cache[k]

    def yaw_rate(self) -> np.ndarray:
        """``psi'`` in ``s``, shape (M, n); zero when the trajectory has no yaw axis."""
        return self._cache["yaw"]

    def product(self, name: str) -> np.ndarray:
        """``thrust`` (M, n, 3), ``P``, ``N`` (M, n) polynomials, built once."""
        if name not in self._cache:
            if name == "thrust":
                t = self.derivative(2).copy()
                t[:, 0, 2] += self.gravity
                value = t
            elif name == "P":
                t = self.product("thrust")
                value = _dot(t, t)
            else:  # "N"
                c = _cross(self.product("thrust"), self.derivative(3))
                value = _dot(c, c)
            self._cache[name] = value
        return self._cache[name]

    def cached(self, key, build):
        """``build()``, computed once per tables object under ``key``."""
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    def ranges(self, k) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis lower and upper bounds (M, A) of derivative ``k`` (or ``"thrust"``)."""

        def build():
            c = self.product("thrust") if k == "thrust" else self.derivative(k)
            lo, hi = bernstein_range(np.moveaxis(c, 2, 1).reshape(-1, c.shape[1]))
            return lo.reshape(-1, c.shape[2]), hi.reshape(-1, c.shape[2])

        return self.cached(("range", k), build)

    @property
    def ends(self) -> np.ndarray:
        """The points ``s = 0, 1`` of every piece, (M, 2), read-only; values there are cached."""

        def build():
            out = np.tile([0.0, 1.0], (self.num_pieces, 1))
            out.flags.writeable = False
            return out

        return self.cached("ends", build)

    def _at(self, key, c: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Values of the table ``c`` (named ``key``) at ``s`` (M, C), cached at :attr:`ends`.

        At the ends the values are the constant term and Horner's sum at ``s = 1`` (the
        same additions in the same order, so the same floats).
        """
        if s is not self._cache.get("ends"):
            return _horner(c, s)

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

    def take(self, pieces: np.ndarray) -> PieceTables:
        """The tables of some pieces only (products kept)."""
        tables = {
            k: tuple(x[pieces] for x in v) if isinstance(v, tuple) else v[pieces]
            for k, v in self._cache.items()
            if k != "ends"
        }
        return PieceTables(
            self.starts[pieces], self.durations[pieces], tables, self.gravity, self.span
        )

    def scaled(self, factor: float) -> PieceTables:
        """The tables of the trajectory flown ``factor`` times slower (derivative k / factor**k)."""
        tables: dict[int | str, np.ndarray] = {k: self._cache[k] / factor**k for k in (1, 2, 3)}
        tables["yaw"] = self._cache["yaw"] / factor
        t0 = self.starts[0] if self.num_pieces else 0.0
        return PieceTables(
            t0 + (self.starts - t0) * factor,
            self.durations * factor,
            tables,
            self.gravity,
            self.span * factor,
        )


# ---------------------------------------------------------------------- kinds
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

    def measure(self, tables: PieceTables, s: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def critical(self, tables: PieceTables) -> list[np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def upper_bound(self, tables: PieceTables) -> np.ndarray:  # pragma: no cover
        """A bound (M,) on the measure over each piece, cheap and conservative."""
        raise NotImplementedError

    def lower_bound(self, tables: PieceTables) -> np.ndarray:
        """A lower bound (M,) on the measure over each piece (two-sided limits)."""
        return np.zeros(tables.num_pieces)

    def crude_bounds(self, tables: PieceTables):
        """Cheaper, looser ``(upper, lower)`` bounds (M,) from per-axis ranges, or None.

        Applied before :meth:`upper_bound` so that the products it needs are built only
        on the pieces the crude bounds cannot rule out.
        """
        return None

    def crossing(self, tables: PieceTables) -> list[np.ndarray]:  # pragma: no cover
        raise NotImplementedError


def _largest_sq(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Upper bound (M,) of ``|x|^2`` over the boxes ``lo <= x <= hi`` (M, A)."""
    return _sum_last(np.maximum(lo * lo, hi * hi))


def _smallest_sq(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Lower bound (M,) of ``|x|^2`` over the boxes: per axis 0 if the range holds 0."""
    gap = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    return _sum_last(gap * gap)


def _sum_last(x: np.ndarray) -> np.ndarray:
    """Sum over a short last axis (numpy's own reduction is slow along it)."""
    out = x[..., 0].copy()
    for d in range(1, x.shape[-1]):
        out += x[..., d]
    return out


def _norm_last(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (of 1 to 3 components)."""
    return np.sqrt(_sum_last(x * x))


def _thrust_vanishes(t: np.ndarray, gravity: float) -> np.ndarray:
    """Where the thrust vector is below 1e-9 g: the attitude is undefined (free fall)."""
    return _sum_last(t * t) < (1e-9 * gravity) ** 2


class _Norm(LimitKind):
    """``|r^(k)|`` with ``k = param``."""

    def measure(self, tables, s):
        return _norm_last(tables.values(self.param, s))

    def _square(self, tables):
        x = tables.derivative(self.param)
        return tables.cached(("square", self.param), lambda: _dot(x, x))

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
        x = tables.derivative(k)
        out = np.zeros(tables.num_pieces)
        for d in range(x.shape[2]):
            lo, hi = bernstein_range(x[:, :, d])
            out = np.maximum(out, np.maximum(-lo, hi) / box[d])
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
        return [_add(2.0 * poly_mul(poly_derivative(tz), p), -poly_mul(tz, poly_derivative(p)))]

    def upper_bound(self, tables):
        # tan(tilt) = |t_xy| / t_z <= sqrt(max |t_xy|^2) / min t_z when min t_z > 0
        t = tables.product("thrust")
        tz_lo = bernstein_range(t[:, :, 2])[0]
        xy_hi = bernstein_range(_dot(t[:, :, :2], t[:, :, :2]))[1]
        bound = np.arctan2(np.sqrt(np.maximum(xy_hi, 0.0)), tz_lo)
        return np.where(tz_lo > 0, bound, np.pi)

    def crude_bounds(self, tables):
        lo, hi = tables.ranges("thrust")
        bound = np.arctan2(np.sqrt(_largest_sq(lo[:, :2], hi[:, :2])), lo[:, 2])
        return np.where(lo[:, 2] > 0, bound, np.pi), None

    def crossing(self, tables):
        tz = tables.product("thrust")[:, :, 2]
        p = tables.product("P")
        return [_add(poly_mul(tz, tz), -(math.cos(self.bound) ** 2) * p), tz]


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
            rate = np.sqrt(cx * cx + cy * cy + cz * cz) / _sum_last(t * t)
        return np.where(_thrust_vanishes(t, tables.gravity), np.nan, rate)

    def critical(self, tables):
        n, p = tables.product("N"), tables.product("P")
        return [_add(poly_mul(poly_derivative(n), p), -2.0 * poly_mul(n, poly_derivative(p)))]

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
        return [_add(n, -(self.bound**2) * poly_mul(p, p))]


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
