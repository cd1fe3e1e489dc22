"""The minimum-derivative problem as a validated specification.

The problem (the paper's Sections II-III, Fig. 1): through ``n`` waypoints at node times
``t_0 < ... < t_{n-1}``, find the piecewise polynomial of degree ``2r - 1`` that minimises

    J = sum_d integral_{t_0}^{t_{n-1}} (x_d^(r)(t))**2 dt

subject to the waypoints, continuity, and derivative constraints at the nodes.
``r = 3`` is minimum jerk (quintic segments), ``r = 4`` minimum snap (septic segments).

Derivative constraints are given per node for the orders ``1 .. r-1``: each is either
*fixed* to a value or *free*. At a free interior node the optimum is C^(2r-2); at a free
end the natural boundary conditions hold. Defaults: rest to rest (every derivative
``1 .. r-1`` zero at both ends), every interior derivative free.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Literal, NamedTuple

import numpy as np

from .._checks import as_float_array, describe, readonly, require_increasing
from ..errors import InvalidInputError
from .fixed_derivatives import FixedDerivatives, interior_constraints

__all__ = ["MinimumDerivativeProblem", "parse_order"]

#: Largest supported order r (degree 2r - 1 = 15).
MAX_ORDER = 8
#: Shortest and longest supported segment, seconds. The solve is invariant to a common
#: time scale; the bounds keep every power T**k (k <= 2r - 1) of a duration in float range.
MIN_DURATION = 1e-6
MAX_DURATION = 1e6
#: Largest supported ratio of two adjacent segment durations, per order r: where the
#: estimated error of the refined solve stays below 1e-11 on two-segment, alternating and
#: graded duration patterns with rest or free ends, and the coefficients agree with a
#: 120-digit reference (``tests/planning/test_planning_accuracy.py``). One step further (10x) the
#: error reaches 1e-7 .. 1e-1 for r >= 4, so the solve refuses there.
MAX_DURATION_RATIO = {1: np.inf, 2: 1e5, 3: 1e5, 4: 1e4, 5: 1e3, 6: 100.0, 7: 10.0, 8: 10.0}


class SolverArrays(NamedTuple):
    """The problem as the compiled solver takes it: C-contiguous arrays."""

    times: np.ndarray  # (B, n) float64, seconds; (1, n): the same for every problem
    waypoints: np.ndarray  # (B, n, D) float64
    fixed: np.ndarray  # (n, r-1) uint8: derivative k fixed at node i
    values: np.ndarray  # (B, n, r-1, D) float64, zero where free; (1, ...): shared


#: The names of the minimised derivative accepted by ``order`` (an integer 1 .. 8 also).
OrderName = Literal["velocity", "acceleration", "jerk", "snap", "crackle", "pop"]
#: ``order`` of the planning functions: a name or the integer r.
Order = OrderName | int
#: ``start`` and ``end`` of the planning functions: every derivative zero, or free.
EndCondition = Literal["rest", "free"]

ORDER_NAMES = {
    "velocity": 1,
    "acceleration": 2,
    "jerk": 3,
    "snap": 4,
    "crackle": 5,
    "pop": 6,
}


def parse_order(order) -> int:
    """The derivative order r from a name ("jerk", "snap", ...) or an integer.

    Parameters
    ----------
    order : str or int
        A name of an order (case and surrounding spaces ignored) or an integer 1..8.

    Returns
    -------
    int
    """
    if isinstance(order, str):
        key = order.strip().lower()
        if key not in ORDER_NAMES:
            raise InvalidInputError(
                f"`order` must be one of {sorted(ORDER_NAMES, key=ORDER_NAMES.get)} "  # type: ignore[arg-type]
                f"or an integer 1..{MAX_ORDER}; got {describe(order)}"
            )
        return ORDER_NAMES[key]
    if isinstance(order, bool) or not isinstance(order, int | np.integer):
        raise InvalidInputError(f"`order` must be a name or an integer; got {describe(order)}")
    if not 1 <= order <= MAX_ORDER:
        raise InvalidInputError(f"`order` must be between 1 and {MAX_ORDER}; got {describe(order)}")
    return int(order)


class MinimumDerivativeProblem:
    """A validated minimum-derivative problem, for one trajectory or a batch.

    Parameters
    ----------
    waypoints : array_like, shape (n, D) or (B, n, D)
        Positions the trajectory passes at the node times (any units, typically
        metres for x, y, z and radians for yaw). A leading axis ``B`` makes a batch of
        problems of one size.
    times : array_like, shape (n,) or (B, n)
        Strictly increasing node times, seconds.
    order : {"jerk", "snap"} or int, optional
        The minimised derivative r (degree 2r - 1). Default "snap".
    start, end : "rest", "free" or mapping, optional
        Derivatives at the first and last node. ``"rest"`` (default): all of
        ``1 .. r-1`` zero. ``"free"``: all free (natural boundary conditions).
        A mapping ``{k: value}`` fixes derivative ``k`` to ``value`` (shape (D,), or
        (B, D) in a batch) or frees it with the string ``"free"``; orders not named stay
        zero.
    derivatives : mapping, optional
        Constraints at other nodes: ``{node: {k: value}}`` with the node's index
        (negative counts from the end). Orders not named are free.

    Raises
    ------
    InvalidInputError
        Fewer than 2 waypoints, non-increasing times, NaN or inf, mismatched shapes, an
        unsupported order, a derivative order outside ``1 .. r-1``, a node given twice,
        segment durations outside the supported range, or constraints that leave the
        optimum non-unique.
    """

    def __init__(
        self,
        waypoints,
        times,
        order: Order = "snap",
        *,
        start: EndCondition = "rest",
        end: EndCondition = "rest",
        derivatives: Mapping | None = None,
    ) -> None:
        r = parse_order(order)
        W, batched = _parse_waypoints(waypoints)
        B, n, D = W.shape
        T = _parse_times(times, B, n, batched)
        shared = T.strides[0] == 0  # one row of times for the whole batch: check it once
        _check_durations(T[:1, 1:] - T[:1, :-1] if shared else T[:, 1:] - T[:, :-1], r)
        builder = FixedDerivatives(r, B, n, D, batched)
        builder.apply(0, start, "start", True)
        builder.apply(n - 1, end, "end", True)
        for idx, spec, label in interior_constraints(derivatives, n):
            builder.apply(idx, spec, label, False)
        self._order = r
        self._batched = batched
        # own copies: the problem is immutable and must not freeze or follow the caller's
        self._waypoints = np.array(W, dtype=float, copy=True, order="C")
        # the rows as given: one row of times (and of fixed values) for a whole batch is
        # kept once, the (B, ...) arrays being read-only views of it
        self._time_rows = np.array(T[:1] if shared else T, dtype=float, copy=True, order="C")
        self._times = np.broadcast_to(self._time_rows, (B, n)) if shared else self._time_rows
        self._fixed = builder.fixed
        self._value_rows = builder.values
        self._values = np.broadcast_to(self._value_rows, (B, n, r - 1, D))
        self._arrays: SolverArrays | None = None
        self._check_unique()
        for arr in (self._waypoints, self._time_rows, self._fixed, self._value_rows):
            arr.flags.writeable = False

    def _check_unique(self) -> None:
        """Raise if a non-zero polynomial of degree < r meets every constraint at zero.

        Zero cost forces one global polynomial of degree < r; n >= r distinct positions
        already pin it down, so only short problems need the rank test.
        """
        r, n = self._order, self.num_waypoints
        if n >= r:
            return
        t = self._times[0]
        s = (t - t[0]) / (t[-1] - t[0])
        rows = []
        for i in range(n):
            for k in range(r):
                if k == 0 or self._fixed[i, k - 1]:
                    rows.append(
                        [math.perm(j, k) * s[i] ** (j - k) if j >= k else 0.0 for j in range(r)]
                    )
        if np.linalg.matrix_rank(np.array(rows), tol=1e-10) < r:
            raise InvalidInputError(
                f"the constraints do not determine a unique trajectory: with order r={r} and "
                f"{n} waypoints, fix more end derivatives (`start`/`end`) or add waypoints"
            )

    # ------------------------------------------------------------------ accessors
    @property
    def order(self) -> int:
        """The minimised derivative r."""
        return self._order

    @property
    def degree(self) -> int:
        """Polynomial degree of the segments, 2r - 1."""
        return 2 * self._order - 1

    @property
    def batched(self) -> bool:
        """Whether this is a batch of problems (waypoints given as (B, n, D))."""
        return self._batched

    @property
    def batch_size(self) -> int:
        """Number of problems B (1 for a single problem)."""
        return self._waypoints.shape[0]

    @property
    def num_waypoints(self) -> int:
        """Number of waypoints n (the nodes)."""
        return self._waypoints.shape[1]

    @property
    def num_segments(self) -> int:
        """Number of segments M = n - 1."""
        return self._waypoints.shape[1] - 1

    @property
    def dimension(self) -> int:
        """Number of axes D of a waypoint."""
        return self._waypoints.shape[2]

    @property
    def waypoints(self) -> np.ndarray:
        """Waypoints, shape (n, D), or (B, n, D) for a batch."""
        return self._waypoints if self._batched else self._waypoints[0]

    @property
    def times(self) -> np.ndarray:
        """Node times, shape (n,), or (B, n) for a batch, seconds."""
        return self._times if self._batched else self._times[0]

    @property
    def fixed(self) -> np.ndarray:
        """``fixed[i, k-1]``: whether derivative k is fixed at node i, shape (n, r-1)."""
        return self._fixed

    def with_times(self, times) -> MinimumDerivativeProblem:
        """The same problem at other node times (validated; the rest is shared, not re-parsed).

        For optimisers over the durations, which solve one problem at many times.

        Parameters
        ----------
        times : array_like, shape (n,) or (B, n)
            Strictly increasing node times, seconds; the durations in the supported range.

        Returns
        -------
        MinimumDerivativeProblem
            Sharing the waypoints and the constraints of this one.
        """
        t = as_float_array("times", times, ndim=self._times.ndim - (0 if self._batched else 1))
        T = t if t.ndim == 2 else t[None]
        if T.shape[-1] != self.num_waypoints or T.shape[0] not in (1, self.batch_size):
            raise InvalidInputError(
                f"`times` must have one entry per waypoint: {self.num_waypoints}; got shape {t.shape}"
            )
        T = np.array(np.broadcast_to(T, self._times.shape), dtype=float, order="C")
        dur = T[:, 1:] - T[:, :-1]
        if not dur.min() > 0:
            for b in range(T.shape[0]):
                require_increasing("times" if T.shape[0] == 1 else f"times[{b}]", T[b])
        return self._retimed(T, dur)

    def with_durations(self, durations) -> MinimumDerivativeProblem:
        """The same problem with other segment durations, starting at the same time.

        Parameters
        ----------
        durations : array_like, shape (n - 1,) or (B, n - 1)
            Positive segment durations, seconds, in the supported range (see the module's
            ``MIN_DURATION``, ``MAX_DURATION`` and ``MAX_DURATION_RATIO``).

        Returns
        -------
        MinimumDerivativeProblem
            Node times ``times[..., 0] + cumsum(durations)``; waypoints and constraints
            shared with this one.
        """
        d = as_float_array(
            "durations", durations, ndim=self._times.ndim - (0 if self._batched else 1)
        )
        dur = d if d.ndim == 2 else d[None]
        if dur.shape[-1] != self.num_segments or dur.shape[0] not in (1, self.batch_size):
            raise InvalidInputError(
                f"`durations` must have one entry per segment: {self.num_segments}; "
                f"got shape {d.shape}"
            )
        if not dur.min() > 0:
            b, i = np.unravel_index(np.argmin(dur), dur.shape)
            where = f"durations[{i}]" if d.ndim == 1 else f"durations[{b}, {i}]"
            raise InvalidInputError(
                f"`durations` must be positive; {where}={describe(float(dur[b, i]))}"
            )
        dur = np.broadcast_to(dur, (self.batch_size, self.num_segments))
        T = np.empty(self._times.shape)
        T[:, 0] = self._times[:, 0]
        T[:, 1:] = self._times[:, :1] + np.cumsum(dur, axis=1)
        return self._retimed(T, T[:, 1:] - T[:, :-1])

    def with_waypoints(self, waypoints) -> MinimumDerivativeProblem:
        """The same problem through other waypoints of the same shape (times and constraints
        shared; only the new waypoints are checked).

        Parameters
        ----------
        waypoints : array_like, shape (n, D), or (B, n, D) for a batch
            Finite positions, the shape of :attr:`waypoints`.

        Returns
        -------
        MinimumDerivativeProblem
        """
        w = as_float_array(
            "waypoints", waypoints, ndim=self._waypoints.ndim - (0 if self._batched else 1)
        )
        if w.shape != self.waypoints.shape:
            raise InvalidInputError(
                f"`waypoints` must have the problem's shape {self.waypoints.shape}; got {w.shape}"
            )
        other = self._copy()
        other._waypoints = readonly(
            np.array(w if self._batched else w[None], dtype=float, order="C")
        )
        return other

    def _retimed(self, T: np.ndarray, dur: np.ndarray) -> MinimumDerivativeProblem:
        """A copy at node times ``T`` (B, n), increasing; checks the durations ``dur``."""
        _check_durations(dur, self._order)
        other = self._copy()
        other._times = other._time_rows = readonly(T)
        other._check_unique()
        return other

    def _copy(self) -> MinimumDerivativeProblem:
        other = object.__new__(MinimumDerivativeProblem)
        other.__dict__.update(self.__dict__)
        other._arrays = None
        return other

    def solver_arrays(self) -> SolverArrays:
        """The arrays of the compiled solver (shared, read-only; cached).

        Returns
        -------
        SolverArrays
            ``times`` (B, n), ``waypoints`` (B, n, D), ``fixed`` (n, r-1) as uint8 and
            ``values`` (B, n, r-1, D), all float64 C-contiguous except ``fixed``.
        """
        arrays = self._arrays
        if arrays is None:
            arrays = SolverArrays(
                self._time_rows,
                self._waypoints,
                readonly(self._fixed.astype(np.uint8)),
                self._value_rows,
            )
            self._arrays = arrays
        return arrays

    @property
    def fixed_values(self) -> np.ndarray:
        """Values of the fixed derivatives (zero where free), shape (B, n, r-1, D)."""
        return self._values

    def __repr__(self) -> str:
        b = f"batch={self.batch_size}, " if self._batched else ""
        return (
            f"MinimumDerivativeProblem({b}waypoints={self.num_waypoints}, "
            f"dimension={self.dimension}, order={self._order})"
        )


def _parse_waypoints(waypoints) -> tuple[np.ndarray, bool]:
    """Waypoints as (B, n, D) float64 and whether they were given as a batch."""
    w = as_float_array("waypoints", waypoints, ndim=(2, 3))
    batched = w.ndim == 3
    W = w if batched else w[None]
    n, D = W.shape[1:]
    if n < 2:
        raise InvalidInputError(f"`waypoints` must hold at least 2 points; got {n}")
    if D < 1:
        raise InvalidInputError(f"`waypoints` must have at least one axis; got shape {w.shape}")
    return W, batched


def _parse_times(times, B: int, n: int, batched: bool) -> np.ndarray:
    """Node times as (B, n), checked strictly increasing (not yet the duration range)."""
    t = as_float_array("times", times, ndim=(1, 2) if batched else 1)
    T = t if t.ndim == 2 else (t[None] if B == 1 else np.broadcast_to(t, (B, t.shape[-1])))
    if T.shape != (B, n):
        raise InvalidInputError(
            f"`times` must have one entry per waypoint: {n} (shape (n,) or ({B}, {n})); "
            f"got shape {t.shape}"
        )
    dur = T[:, 1:] - T[:, :-1]
    if not dur.min() > 0:
        for b in range(T.shape[0] if t.ndim == 2 else 1):
            require_increasing("times" if t.ndim == 1 else f"times[{b}]", T[b])
    return T


def _check_durations(dur: np.ndarray, r: int) -> None:
    """Raise unless every duration (B, M) and every adjacent ratio is in the supported range."""
    lo, hi = dur.min(), dur.max()
    if lo < MIN_DURATION or hi > MAX_DURATION:
        bad = np.unravel_index(np.argmin(dur) if lo < MIN_DURATION else np.argmax(dur), dur.shape)
        raise InvalidInputError(
            f"`times`: segment {bad[-1]} lasts {float(dur[bad]):.6g} s, outside the supported range "
            f"[{MIN_DURATION:g}, {MAX_DURATION:g}] s"
        )
    limit = MAX_DURATION_RATIO[r]
    if dur.shape[-1] > 1 and limit < np.inf:
        ratio = np.maximum(dur[:, 1:] / dur[:, :-1], dur[:, :-1] / dur[:, 1:])
        if ratio.max() > limit:
            bad = np.unravel_index(np.argmax(ratio), ratio.shape)
            i = bad[-1]
            raise InvalidInputError(
                f"`times`: segments {i} and {i + 1} last {float(dur[bad[0], i]):.6g} s and "
                f"{float(dur[bad[0], i + 1]):.6g} s; for order {r} adjacent durations may differ "
                f"by a factor of at most {limit:g} before the solve loses accuracy"
            )
