"""PiecewisePolynomial: the one trajectory value type of quadtraj.

A trajectory is ``M`` polynomial segments over the breaks ``t_0 < t_1 < ... < t_M``
(seconds). Segment ``i`` is written in its *local* time ``tau = t - t_i``::

    x(t) = sum_j coefficients[i, j, :] * tau**j        for t in [t_i, t_{i+1})

so ``coefficients`` has shape ``(M, degree + 1, D)`` in **ascending** powers, the order
of the Crazyflie CSV and ROS ``PolynomialSegment`` formats. (scipy's ``PPoly`` stores
descending powers; :meth:`PiecewisePolynomial.to_ppoly` converts.)

Evaluation follows the edge semantics of :mod:`quadtraj.polynomial_evaluation`:
segment ``i`` covers ``[t_i, t_{i+1})``, the last one closed, and the policy ``outside``
(``"raise"``, ``"hold"`` or ``"extrapolate"``) decides what happens outside ``[t_0, t_M]``.

Objects are immutable values: every time operation returns a new object, the arrays
they expose are read-only, attributes cannot be set, and two trajectories are equal
(``==``, with a consistent ``hash``) when their breaks, coefficients and policy are.
A time operation whose result float64 cannot represent (a shift or a time scale
that merges breaks, coefficients that overflow) raises instead of returning it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import polynomial_analysis as analysis
from . import polynomial_transforms as transforms
from ._checks import (
    as_float,
    as_float_array,
    check_piecewise_invariants,
    describe,
    readonly,
    renamed_keyword,
    require_finite_values,
    require_increasing,
    require_positive,
    require_representable_breaks,
)
from .errors import InvalidInputError
from .polynomial_analysis import Extrema, NormMaximum
from .polynomial_evaluation import Outside, check_derivative, check_outside, evaluate

__all__ = ["Extrema", "NormMaximum", "PiecewisePolynomial"]


class PiecewisePolynomial:
    """An immutable piecewise polynomial in ascending powers of local time.

    Parameters
    ----------
    breaks : array_like, shape (M + 1,)
        Strictly increasing break times, seconds.
    coefficients : array_like, shape (M, degree + 1, D)
        ``coefficients[i, j, d]`` multiplies ``(t - breaks[i])**j`` on segment ``i`` of
        axis ``d``.
    outside : {"raise", "hold", "extrapolate"}, optional
        What evaluation outside ``[breaks[0], breaks[-1]]`` does; see the module notes.

    Examples
    --------
    >>> import numpy as np
    >>> from quadtraj import PiecewisePolynomial
    >>> line = PiecewisePolynomial([0.0, 2.0], np.array([[[1.0], [0.5]]]))
    >>> float(line(1.0)[0]), float(line(1.0, derivative=1)[0])
    (1.5, 0.5)
    """

    __slots__ = ("_breaks", "_coefficients", "_dcache", "_durations", "_outside")
    _breaks: np.ndarray
    _coefficients: np.ndarray
    _dcache: dict
    _durations: np.ndarray
    _outside: Outside

    def __init__(self, breaks, coefficients, *, outside: Outside = "raise") -> None:
        b = as_float_array("breaks", breaks, ndim=1)
        if b.size < 2:
            raise InvalidInputError(f"`breaks` must hold at least 2 times; got {b.size}")
        require_increasing("breaks", b)
        c = as_float_array("coefficients", coefficients, ndim=3)
        if c.shape[0] != b.size - 1:
            raise InvalidInputError(
                f"`coefficients` must have one row per segment: shape[0]={c.shape[0]} but "
                f"`breaks` has {b.size} entries ({b.size - 1} segments)"
            )
        if c.shape[1] < 1 or c.shape[2] < 1:
            raise InvalidInputError(f"`coefficients` has an empty axis; shape {c.shape}")
        self._init(b.copy(), c.copy(), check_outside(outside))

    def _init(self, breaks: np.ndarray, coefficients: np.ndarray, outside: str) -> None:
        # the slots' own setters: construct_fast 0.7 us, 1.5 by name via object.__setattr__
        set_breaks, set_coefficients, set_outside, set_dcache, set_durations = _SLOT_SETTERS
        set_breaks(self, breaks if not breaks.flags.writeable else readonly(breaks))
        set_coefficients(
            self, coefficients if not coefficients.flags.writeable else readonly(coefficients)
        )
        set_outside(self, outside)
        set_dcache(self, {})
        set_durations(self, None)

    @classmethod
    def construct_fast(
        cls,
        breaks: np.ndarray,
        coefficients: np.ndarray,
        outside: Outside = "raise",
        *,
        verify: bool = False,
    ) -> PiecewisePolynomial:
        """Build from arrays without copying them (as scipy's ``PPoly.construct_fast``).

        For code that made the arrays itself and knows them valid (float64, increasing
        finite breaks, finite coefficients); both are made read-only and shared, not
        copied. Use the constructor for data of unknown origin.

        Parameters
        ----------
        breaks : ndarray, shape (M + 1,)
            Segment boundaries, s.
        coefficients : ndarray, shape (M, degree + 1, D)
            Ascending powers of local time per segment.
        outside : {"raise", "hold", "extrapolate"}, optional
            The policy outside the time range, as in the constructor.
        verify : bool, optional
            If True, a cheap check of those invariants first (one pass, no copy), for
            arrays a computation produced that could have overflowed: a failure raises
            :class:`~quadtraj.errors.NumericalError`. Default False: nothing is checked.

        Returns
        -------
        PiecewisePolynomial
            Sharing ``breaks`` and ``coefficients``.
        """
        if verify:
            check_piecewise_invariants(breaks, coefficients)
        obj = object.__new__(cls)
        obj._init(breaks, coefficients, outside)
        return obj

    @classmethod
    def _trusted(
        cls, breaks: np.ndarray, coefficients: np.ndarray, outside: Outside = "raise"
    ) -> PiecewisePolynomial:
        """``construct_fast(..., verify=True)``; kept under this name for existing pickles."""
        return cls.construct_fast(breaks, coefficients, outside, verify=True)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"PiecewisePolynomial is immutable; cannot set {describe(name)}")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"PiecewisePolynomial is immutable; cannot delete {describe(name)}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PiecewisePolynomial):
            return NotImplemented
        return (
            self._outside == other._outside
            and self._coefficients.shape == other._coefficients.shape
            and np.array_equal(self._breaks, other._breaks)
            and np.array_equal(self._coefficients, other._coefficients)
        )

    def __hash__(self) -> int:
        # + 0.0 maps -0.0 to 0.0, so equal objects hash equal
        return hash(
            (
                self._outside,
                self._coefficients.shape,
                (self._breaks + 0.0).tobytes(),
                (self._coefficients + 0.0).tobytes(),
            )
        )

    def __reduce__(self):
        return (
            PiecewisePolynomial._trusted,
            (self._breaks.copy(), self._coefficients.copy(), self._outside),
        )

    # ------------------------------------------------------------------ properties
    @property
    def breaks(self) -> np.ndarray:
        """Break times, shape (M + 1,), seconds (read-only)."""
        return self._breaks

    @property
    def coefficients(self) -> np.ndarray:
        """Coefficients, shape (M, degree + 1, D), ascending local powers (read-only)."""
        return self._coefficients

    @property
    def durations(self) -> np.ndarray:
        """Segment durations ``diff(breaks)``, shape (M,), seconds (read-only)."""
        durations = self._durations
        if durations is None:  # computed on first use
            durations = readonly(np.diff(self._breaks))
            object.__setattr__(self, "_durations", durations)
        return durations

    @property
    def num_segments(self) -> int:
        """Number of segments M."""
        return self._coefficients.shape[0]

    @property
    def degree(self) -> int:
        """Polynomial degree of the segments (the stored one; leading terms may be zero)."""
        return self._coefficients.shape[1] - 1

    @property
    def dimension(self) -> int:
        """Number of axes D (x, y, z, yaw is typical)."""
        return self._coefficients.shape[2]

    @property
    def start_time(self) -> float:
        """``breaks[0]``, seconds."""
        return float(self._breaks[0])

    @property
    def end_time(self) -> float:
        """``breaks[-1]``, seconds."""
        return float(self._breaks[-1])

    @property
    def duration(self) -> float:
        """``end_time - start_time``, seconds."""
        return float(self._breaks[-1] - self._breaks[0])

    @property
    def outside(self) -> Outside:
        """The policy outside ``[start_time, end_time]``."""
        return self._outside

    def __repr__(self) -> str:
        return (
            f"PiecewisePolynomial(segments={self.num_segments}, degree={self.degree}, "
            f"dimension={self.dimension}, t=[{self.start_time:g}, {self.end_time:g}], "
            f"outside={describe(self._outside)})"
        )

    # ------------------------------------------------------------------ evaluation
    def segment_index(self, t) -> np.ndarray:
        """Index of the segment that evaluates each time (right segment at a break)."""
        t = as_float_array("t", t)
        idx = np.searchsorted(self._breaks, t, side="right") - 1
        return np.clip(idx, 0, self.num_segments - 1)

    def __call__(self, t, derivative: int = 0, *, outside: Outside | None = None) -> np.ndarray:
        """Evaluate the ``derivative``-th derivative at the times ``t``.

        Parameters
        ----------
        t : float or array_like
            Times, seconds.
        derivative : int, optional
            0 for the value, 1 for its rate, and so on.
        outside : {"raise", "hold", "extrapolate"}, optional
            Overrides the object's policy for this call.

        Returns
        -------
        ndarray, shape ``np.shape(t) + (D,)``
        """
        k = check_derivative(derivative)
        policy = self._outside if outside is None else check_outside(outside)
        breaks, coef = self._contiguous
        return evaluate(breaks, coef, t, k, policy)

    @property
    def _contiguous(self) -> tuple[np.ndarray, np.ndarray]:
        """Breaks and coefficients as C-contiguous float64 arrays (for the compiled core)."""
        cache = self._dcache
        if "contiguous" not in cache:
            as_c = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
            cache["contiguous"] = (as_c(self._breaks), as_c(self._coefficients))
        return cache["contiguous"]

    def _derivative_table(self, k: int) -> np.ndarray:
        cache = self._dcache
        if k not in cache:
            with np.errstate(over="ignore", invalid="ignore"):
                table = transforms.derive_coefficients(self._coefficients, k)
            require_finite_values(table, f"the coefficients of derivative {k}")
            cache[k] = readonly(table)
        return cache[k]

    def derivative(self, k: int = 1) -> PiecewisePolynomial:
        """The ``k``-th derivative as a new PiecewisePolynomial (degree drops by ``k``)."""
        k = check_derivative(k)
        table = self._derivative_table(k).copy()
        return PiecewisePolynomial._trusted(self._breaks, table, self._outside)

    def with_outside(self, outside: Outside) -> PiecewisePolynomial:
        """The same trajectory with another policy outside its time range."""
        return PiecewisePolynomial._trusted(
            self._breaks, self._coefficients, check_outside(outside)
        )

    def select(self, axes) -> PiecewisePolynomial:
        """The trajectory restricted to the given axes (an index, slice or list of them)."""
        idx = None
        if axes is not None and axes is not Ellipsis and not isinstance(axes, bool | np.bool_):
            try:
                idx = np.atleast_1d(np.arange(self.dimension)[axes])
            except (IndexError, TypeError, ValueError):
                idx = None
        if idx is None or idx.ndim != 1:
            raise InvalidInputError(
                f"`axes` must index the trajectory's {self.dimension} axes; got {describe(axes)} "
                "(an integer, a slice or a list of integers)"
            )
        if idx.size == 0:
            raise InvalidInputError(f"`axes` selects no axis; got {describe(axes)}")
        return PiecewisePolynomial._trusted(
            self._breaks, readonly(self._coefficients[:, :, idx].copy()), self._outside
        )

    # ------------------------------------------------------------------ cost
    def segment_costs(self, order: int) -> np.ndarray:
        """Exact ``integral (x^(order))**2 dt`` per segment and axis, shape (M, D)."""
        k = check_derivative(order, name="order")
        return analysis.segment_costs(self._normalized_table(k), self.durations, k)

    def cost(self, order: int) -> float:
        """Exact ``integral sum_d (x_d^(order)(t))**2 dt`` over the whole time range.

        This is the paper's ``p^T Q p`` for ``order`` 3 (jerk) or 4 (snap).
        """
        return float(self.segment_costs(order).sum())

    # ------------------------------------------------------------------ extrema
    def _normalized_table(self, k: int) -> np.ndarray:
        """Derivative k as a polynomial in s = tau / T (values unchanged), (M, K+1-k, D)."""
        d = self._derivative_table(k)
        with np.errstate(over="ignore", invalid="ignore"):
            out = d * (self.durations[:, None] ** np.arange(d.shape[1]))[:, :, None]
        return require_finite_values(out, f"derivative {k} in normalised time")

    def extrema(
        self, derivative: int = 0, *, per_segment: bool = False, per_piece: bool | None = None
    ) -> Extrema:
        """Exact per-axis minimum and maximum of a derivative on ``[t_0, t_M]``.

        Candidates are both ends of every segment and the real roots of the next
        derivative (companion-matrix eigenvalues in normalised time), each evaluated with
        its own segment. For a discontinuous trajectory the bound includes one-sided limits
        at the breaks (the supremum, not necessarily attained).

        Parameters
        ----------
        derivative : int
            0 position, 1 velocity, ...
        per_segment : bool
            If true, the extremes of every segment: arrays of shape (M, D) instead of (D,).
        per_piece : bool, optional
            The deprecated name of ``per_segment`` (it warns).
        """
        per_segment = renamed_keyword(
            "extrema", "per_piece", "per_segment", per_piece, per_segment, False
        )
        k = check_derivative(derivative)
        following = self._normalized_table(k + 1)
        tables = (self._normalized_table(k), following)
        return analysis.extrema(k, *tables, self._breaks, self.durations, per_segment=per_segment)

    def max_norm(self, derivative: int = 0, axes=None) -> NormMaximum:
        """Exact maximum over time of the Euclidean norm of a derivative.

        Parameters
        ----------
        derivative : int
            0 position, 1 velocity (speed), 2 acceleration, ...
        axes : index, slice or list, optional
            The axes that enter the norm (default all; ``slice(0, 3)`` for x, y, z).
        """
        k = check_derivative(derivative)
        traj = self if axes is None else self.select(axes)
        tables = (traj._normalized_table(k), traj._normalized_table(k + 1))
        return analysis.max_norm(k, *tables, traj._breaks, traj.durations)

    # ------------------------------------------------------------------ time operations
    def shift(self, dt: float) -> PiecewisePolynomial:
        """The same trajectory started ``dt`` seconds later (breaks + dt).

        Raises if float64 cannot hold the shifted breaks apart (a shift of 1e17 s
        merges breaks 1 s apart) or if they overflow.
        """
        dt = as_float("dt", dt)
        with np.errstate(over="ignore"):
            new_b = self._breaks + dt
        require_representable_breaks(new_b, f"shift(dt={describe(dt)})")
        return PiecewisePolynomial._trusted(readonly(new_b), self._coefficients, self._outside)

    def scale_time(self, factor: float) -> PiecewisePolynomial:
        """The same path flown ``factor`` times slower, keeping the start time.

        New breaks are ``t_0 + factor * (breaks - t_0)``; the k-th derivative is divided
        by ``factor**k``. ``factor > 1`` slows down, ``factor < 1`` speeds up.
        """
        f = require_positive("factor", factor)
        b = self._breaks
        new_b, coef = transforms.scaled_arrays(b, self._coefficients, f)
        where = f"scale_time(factor={describe(f)})"
        require_representable_breaks(new_b, where)
        if not np.isfinite(coef).all():
            raise InvalidInputError(
                f"`factor`={describe(f)}: {where} makes coefficients overflow float64 (the k-th "
                "derivative is divided by factor**k)"
            )
        return PiecewisePolynomial._trusted(readonly(new_b), readonly(coef), self._outside)

    def slice(self, t_start: float, t_end: float) -> PiecewisePolynomial:
        """The part of the trajectory on ``[t_start, t_end]`` as a new object.

        Segments cut by ``t_start`` are re-expanded about the new start (exact up to
        rounding); ``t_start < t_end`` must both lie in ``[start_time, end_time]``.
        """
        a = as_float("t_start", t_start)
        z = as_float("t_end", t_end)
        b = self._breaks
        if not b[0] <= a < z <= b[-1]:
            raise InvalidInputError(
                f"`slice` needs start_time <= t_start < t_end <= end_time; got t_start={describe(a)}, "
                f"t_end={describe(z)} for [{describe(float(b[0]))}, {describe(float(b[-1]))}]"
            )
        new_b, coef = transforms.sliced_arrays(b, self._coefficients, a, z)
        return PiecewisePolynomial._trusted(readonly(new_b), readonly(coef), self._outside)

    @staticmethod
    def concatenate(
        trajectories: Sequence[PiecewisePolynomial] | None = None,
        *,
        tolerance: float = 1e-9,
        pieces: Sequence[PiecewisePolynomial] | None = None,
    ) -> PiecewisePolynomial:
        """Join trajectories end to start into one.

        Each trajectory must start where the previous one ends (within ``tolerance``
        seconds; use :meth:`shift` first otherwise) and all must have the same dimension.
        Within the tolerance a later trajectory starts exactly where the previous one ends,
        so its first segment lasts longer or shorter by the gap.
        Lower degrees are zero-padded. Continuity of the values is not required and is
        not enforced. The policy outside the range is the first one's.

        Parameters
        ----------
        trajectories : sequence of PiecewisePolynomial
            The trajectories, in time order.
        tolerance : float, optional
            Largest gap or overlap between consecutive trajectories, seconds.
        pieces : sequence of PiecewisePolynomial, optional
            The deprecated name of ``trajectories`` (it warns).

        Returns
        -------
        PiecewisePolynomial
        """
        trajectories = renamed_keyword(
            "concatenate", "pieces", "trajectories", pieces, trajectories
        )
        if trajectories is None:
            raise InvalidInputError("`trajectories` is missing: pass the trajectories to join")
        breaks, coef = transforms.joined_arrays(trajectories, tolerance, PiecewisePolynomial)
        return PiecewisePolynomial._trusted(
            readonly(breaks), readonly(coef), trajectories[0].outside
        )

    # ------------------------------------------------------------------ scipy interop
    def to_ppoly(self, axis: int | None = None):
        """A :class:`scipy.interpolate.PPoly` of the same trajectory.

        scipy stores **descending** powers, ``c`` of shape ``(degree + 1, M, D)``
        (or ``(degree + 1, M)`` for one ``axis``), which gives roots, integrals and
        antiderivatives for free. ``extrapolate`` follows this object's policy
        (``True`` only for ``"extrapolate"``; otherwise scipy returns NaN outside).
        """
        from scipy.interpolate import PPoly

        c = transforms.ppoly_coefficients(self._coefficients, axis)
        return PPoly(c, self._breaks.copy(), extrapolate=self._outside == "extrapolate")

    @classmethod
    def from_ppoly(cls, ppoly, *, outside: Outside = "raise") -> PiecewisePolynomial:
        """Build from a :class:`scipy.interpolate.PPoly` with increasing ``x``.

        ``c`` of shape ``(k + 1, M)`` gives D = 1; ``(k + 1, M, D)`` gives D axes.
        """
        x, c = transforms.from_ppoly_arrays(ppoly)
        return cls(x, c, outside=outside)


_SLOT_SETTERS = tuple(
    getattr(PiecewisePolynomial, name).__set__
    for name in ("_breaks", "_coefficients", "_outside", "_dcache", "_durations")
)
