"""Per-rotor thrust limits: each rotor's force within the vehicle's ``[f_min, f_max]``.

The rotor forces follow from the flatness map (:mod:`quadtraj.vehicle.flatness`): the
collective thrust ``m |r'' + g e3|`` and the body moments ``M = J w' + w x J w`` (body
rates ``w`` from the jerk and yaw rate, angular acceleration ``w'`` from the snap and
yaw acceleration) give ``f = mixer @ [T, M_x, M_y(, M_z)]`` through the vehicle's
allocation. Unlike the other checks these forces are not algebraic in the segment
polynomials alone (the yaw enters through ``cos psi`` and ``sin psi``), so the check is
*certified*, not exact: a branch and bound over sub-intervals of each segment.

* On a sub-interval every input (thrust vector, jerk, snap, yaw and its two
  derivatives) is enclosed by the range of its Bernstein coefficients, and the same
  component-wise flatness code evaluated in interval arithmetic
  (:mod:`quadtraj.planning.limit_intervals`) encloses every rotor force there.
* A sub-interval whose enclosure lies inside ``[f_min, f_max]`` (within the tolerance)
  and below the largest force found so far (above the smallest) by less than
  :data:`PEAK_GAP` is done; one whose enclosure lies wholly outside is a violation;
  the others are halved, down to :data:`MIN_WIDTH` of the segment, where the forces at the
  sub-interval's ends and middle decide.

The result's ``peak`` and ``trough`` are forces at points (so never above the true
extremes); ``peak_bound`` is a certified upper bound on the true largest force (and the
true smallest is above the trough minus the same gap). Violation intervals are unions of
sub-intervals, exact to :data:`MIN_WIDTH` of a segment at their ends: every instant where
a rotor force leaves its range by more than :data:`ROTOR_TOLERANCE` of ``f_max`` lies in
one of them (up to the sub-intervals decided at the smallest width).
"""

from __future__ import annotations

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError, NumericalError
from ..polynomial import PiecewisePolynomial
from ..vehicle import algebra as al
from ..vehicle.flatness import flat_core
from ..vehicle.params import VehicleParams
from .limit_algebra import bernstein_matrix, split_matrices
from .limit_intervals import INTERVAL, Interval
from .limit_report import LimitCheck

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: Excess over ``f_max`` (or below ``f_min``), relative to ``f_max``, still counted as met.
ROTOR_TOLERANCE = 1e-9
#: The certified bounds on the largest and smallest force lie within this times ``f_max``
#: of the reported peak and trough.
PEAK_GAP = 1e-5
#: Smallest sub-interval, as a fraction of its segment (2**-32).
MIN_WIDTH = 2.0**-32
#: Sub-intervals each segment starts with.
START_PARTS = 4
#: Sub-intervals held at once, at most (a bound on the memory of one round).
MAX_BOXES = 200_000

_INPUTS = 12  # t (3), jerk (3), snap (3), yaw, yaw rate, yaw acceleration


def _tables(traj: PiecewisePolynomial, gravity: float) -> np.ndarray:
    """(M, n, 12) polynomials in normalised time: r'' + g e3, r''', r'''', psi, psi', psi''."""
    dur = traj.durations
    n = traj.degree + 1
    out = np.zeros((traj.num_segments, n, _INPUTS))
    scale = dur[:, None] ** np.arange(n)
    for k, col in ((2, 0), (3, 3), (4, 6)):
        c = (
            traj.derivative(k).coefficients[:, :, :3]
            if traj.degree >= k
            else np.zeros((dur.size, 1, 3))
        )
        out[:, : c.shape[1], col : col + 3] = c * scale[:, : c.shape[1], None]
    out[:, 0, 2] += gravity
    if traj.dimension >= 4:
        for k in range(3):
            if traj.degree >= k:
                cy = (traj.derivative(k) if k else traj).coefficients[:, :, 3]
                out[:, : cy.shape[1], 9 + k] = cy * scale[:, : cy.shape[1]]
    return out


def _forces(x, xp, vehicle: VehicleParams):
    """Rotor forces (a list of 4) from the 12 inputs ``x`` (floats, arrays or Intervals)."""
    _, c, w, alpha = flat_core(tuple(x[0:3]), tuple(x[3:6]), tuple(x[6:9]), x[9], x[10], x[11], xp)
    J = [[float(v) for v in row] for row in vehicle.inertia]
    jw = [J[i][0] * w[0] + J[i][1] * w[1] + J[i][2] * w[2] for i in range(3)]
    gyro = al.cross(w, jw)
    moments = [
        J[i][0] * alpha[0] + J[i][1] * alpha[1] + J[i][2] * alpha[2] + gyro[i] for i in range(3)
    ]
    wrench = [vehicle.mass * c, *moments[: 3 if vehicle.yaw_from_rotors else 2]]
    mixer = vehicle.mixer
    out = []
    for r in range(4):
        terms = [float(mixer[r, k]) * wrench[k] for k in range(len(wrench)) if mixer[r, k] != 0.0]
        total = terms[0]
        for term in terms[1:]:
            total = total + term
        out.append(total)
    return out


def _max4(f: np.ndarray) -> np.ndarray:
    """Largest of the rotors, (B, 4) -> (B,) (numpy's reduction along a short axis is slow)."""
    return np.maximum(np.maximum(f[:, 0], f[:, 1]), np.maximum(f[:, 2], f[:, 3]))


def _min4(f: np.ndarray) -> np.ndarray:
    """Smallest of the rotors, (B, 4) -> (B,)."""
    return np.minimum(np.minimum(f[:, 0], f[:, 1]), np.minimum(f[:, 2], f[:, 3]))


def rotor_force_values(values: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """Rotor forces (N, 4), newtons, from the 12 flat inputs at N instants, shape (N, 12)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        f = _forces([values[:, i] for i in range(_INPUTS)], al.ARRAY, vehicle)
    return np.stack(f, axis=-1)


def _enclosures(coef: np.ndarray, vehicle: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (B, 4) of every rotor force on each box."""
    b = np.matmul(bernstein_matrix(coef.shape[1]), coef)
    lo, hi = b.min(axis=1), b.max(axis=1)
    box = [Interval.of(lo[:, i], hi[:, i]) for i in range(_INPUTS)]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        f = _forces(box, INTERVAL, vehicle)
    return np.stack([v.lo for v in f], -1), np.stack([v.hi for v in f], -1)


def _points(coef: np.ndarray, u: float) -> np.ndarray:
    """The 12 inputs at local ``u`` of each box, shape (B, 12)."""
    out = coef[:, -1].copy()
    for j in range(coef.shape[1] - 2, -1, -1):
        out = out * u + coef[:, j]
    return out


class _Boxes:
    """Sub-intervals ``[s0, s0 + w]`` of segments, with their inputs' polynomials in local ``u``."""

    def __init__(self, segment, s0, width, coef) -> None:
        self.segment, self.s0, self.width, self.coef = segment, s0, width, coef

    def take(self, keep: np.ndarray) -> _Boxes:
        return _Boxes(self.segment[keep], self.s0[keep], self.width[keep], self.coef[keep])

    def halves(self) -> _Boxes:
        mats = split_matrices(self.coef.shape[1], 2)
        coef = np.stack([np.matmul(mats[0], self.coef), np.matmul(mats[1], self.coef)], axis=1)
        coef = coef.reshape(-1, *self.coef.shape[1:])
        w = np.repeat(self.width / 2, 2)
        s0 = (self.s0[:, None] + self.width[:, None] * np.array([0.0, 0.5])).ravel()
        return _Boxes(np.repeat(self.segment, 2), s0, w, coef)

    def times(self, starts, durations, u) -> np.ndarray:
        return starts[self.segment] + (self.s0 + u * self.width) * durations[self.segment]


class _Search:
    """The branch and bound's running state: extremes found, certified bounds, violations."""

    def __init__(self, traj, vehicle) -> None:
        self.vehicle = vehicle
        self.fmin, self.fmax = vehicle.rotor_force_min, vehicle.rotor_force_max
        self.tol = ROTOR_TOLERANCE * self.fmax
        self.gap = PEAK_GAP * self.fmax
        self.starts, self.durations = traj.breaks[:-1], traj.durations
        self.peak, self.peak_time = -np.inf, np.nan
        self.trough, self.trough_time = np.inf, np.nan
        self.bound_hi, self.bound_lo = -np.inf, np.inf
        self.bad: list[np.ndarray] = []

    def see(self, boxes: _Boxes, u: float) -> np.ndarray:
        """Forces (B, 4) at local ``u`` of every box; the extremes updated."""
        f = rotor_force_values(_points(boxes.coef, u), self.vehicle)
        if not np.all(np.isfinite(f)):
            i = int(np.argwhere(~np.isfinite(f))[0, 0])
            at = float(boxes.times(self.starts, self.durations, u)[i])
            raise InvalidInputError(
                f"the rotor forces are undefined at t={describe(at)} s: the thrust r'' + g e3 vanishes or "
                "points along the heading there"
            )
        hi, lo = _max4(f), _min4(f)
        if boxes.segment.size:
            i, j = int(np.argmax(hi)), int(np.argmin(lo))
            t = boxes.times(self.starts, self.durations, u)
            if hi[i] > self.peak:
                self.peak, self.peak_time = float(hi[i]), float(t[i])
                self.peak_box = (boxes.segment[i], boxes.s0[i] + u * boxes.width[i], boxes.width[i])
            if lo[j] < self.trough:
                self.trough, self.trough_time = float(lo[j]), float(t[j])
                self.trough_box = (
                    boxes.segment[j],
                    boxes.s0[j] + u * boxes.width[j],
                    boxes.width[j],
                )
        return f

    def polish(self, coef: np.ndarray) -> None:
        """Zoom in on the largest and smallest force found: grids of 33 points, 10 times."""
        for sign, (segment, s, w) in ((1.0, self.peak_box), (-1.0, self.trough_box)):
            for _ in range(10):
                grid = np.clip(s + w * np.linspace(-1.0, 1.0, 33), 0.0, 1.0)
                x = (grid[:, None] ** np.arange(coef.shape[1])) @ coef[segment]
                f = rotor_force_values(x, self.vehicle)
                v = _max4(f) if sign > 0 else _min4(f)
                if not np.all(np.isfinite(v)):
                    break
                k = int(np.argmax(sign * v))
                s, w = grid[k], w / 8
                t = float(self.starts[segment] + s * self.durations[segment])
                if sign > 0 and v[k] > self.peak:
                    self.peak, self.peak_time = float(v[k]), t
                elif sign < 0 and v[k] < self.trough:
                    self.trough, self.trough_time = float(v[k]), t

    def step(self, boxes: _Boxes, last: bool) -> np.ndarray:
        """Classify the boxes; return which to keep (halve), recording the finished ones."""
        lo, hi = _enclosures(boxes.coef, self.vehicle)
        ub, lb = _max4(hi), _min4(lo)
        sure = (_max4(lo) > self.fmax + self.tol) | (_min4(hi) < self.fmin - self.tol)
        safe = (ub <= self.fmax + self.tol) & (lb >= self.fmin - self.tol)
        keep = (~safe & ~sure) | (ub > self.peak + self.gap) | (lb < self.trough - self.gap)
        if last:  # the smallest width: the forces at the ends and the middle decide
            ends = [self.see(boxes, u) for u in (0.0, 0.5, 1.0)]
            excess = np.max(
                [np.maximum(_max4(f) - self.fmax, self.fmin - _min4(f)) for f in ends], axis=0
            )
            self._finish(boxes, np.ones(ub.size, bool), ub, lb, sure | (keep & (excess > self.tol)))
            return np.zeros(ub.size, bool)
        self._finish(boxes, ~keep, ub, lb, sure & ~keep)
        return keep

    def _finish(self, boxes, done, ub, lb, bad) -> None:
        if done.any():
            self.bound_hi = max(self.bound_hi, float(ub[done].max()))
            self.bound_lo = min(self.bound_lo, float(lb[done].min()))
        if bad.any():
            b = boxes.take(bad)
            self.bad.append(
                np.column_stack(
                    [
                        b.times(self.starts, self.durations, 0.0),
                        b.times(self.starts, self.durations, 1.0),
                    ]
                )
            )


def _union(intervals: np.ndarray, span: float) -> np.ndarray:
    """Sorted union of intervals (K, 2), touching ones (within 1e-12 of ``span``) joined."""
    if intervals.shape[0] == 0:
        return np.zeros((0, 2))
    intervals = intervals[np.argsort(intervals[:, 0], kind="stable")]
    ends = np.maximum.accumulate(intervals[:, 1])
    new = np.r_[True, intervals[1:, 0] > ends[:-1] + 1e-12 * span]
    last = np.r_[np.nonzero(new)[0][1:] - 1, intervals.shape[0] - 1]
    return np.column_stack([intervals[new, 0], ends[last]])


def check_rotor_thrust(traj: PiecewisePolynomial, vehicle: VehicleParams) -> LimitCheck:
    """Certified check of every rotor's force against ``[rotor_force_min, rotor_force_max]``.

    Parameters
    ----------
    traj : PiecewisePolynomial
        x, y, z in axes 0..2 (m, world ENU), the yaw (rad) in axis 3 if any (else 0).
    vehicle : VehicleParams
        Mass, inertia, gravity, rotor layout and force range.

    Returns
    -------
    LimitCheck
        Named ``"rotor_thrust"``, in newtons: ``peak``/``trough`` the largest and
        smallest rotor force found (at points), ``peak_bound`` the certified upper bound
        on the largest, ``limit``/``lower_limit`` the rotor range, and the violation
        intervals (see the module notes).
    """
    search = _Search(traj, vehicle)
    coef = _tables(traj, vehicle.gravity)
    m = coef.shape[0]
    search.see(_Boxes(np.arange(m), np.zeros(m), np.ones(m), coef), 1.0)
    boxes = _start_boxes(coef)
    search.see(boxes, 0.0)  # afterwards every box starts at a point already seen
    while boxes.segment.size:
        search.see(boxes, 0.5)
        keep = search.step(boxes, boxes.width[0] <= MIN_WIDTH)
        if 2 * int(keep.sum()) > MAX_BOXES:
            raise NumericalError(
                f"the rotor-thrust check needs more than {MAX_BOXES} sub-intervals at width "
                f"{boxes.width[0]:.3g} of a segment: the enclosures do not converge"
            )
        boxes = boxes.take(keep).halves()
    search.polish(coef)
    return _result(search, traj.duration)


def _start_boxes(coef: np.ndarray) -> _Boxes:
    """Every segment cut into :data:`START_PARTS` equal sub-intervals."""
    m = coef.shape[0]
    parts = np.einsum("pjk,mkc->mpjc", split_matrices(coef.shape[1], START_PARTS), coef)
    return _Boxes(
        np.repeat(np.arange(m), START_PARTS),
        np.tile(np.arange(START_PARTS) / START_PARTS, m),
        np.full(m * START_PARTS, 1.0 / START_PARTS),
        parts.reshape(-1, *coef.shape[1:]),
    )


def _result(s: _Search, span: float) -> LimitCheck:
    """The finished search as the ``rotor_thrust`` check."""
    found = _union(np.concatenate(s.bad) if s.bad else np.zeros((0, 2)), span)
    found.flags.writeable = False
    margin = min(s.fmax - s.peak, s.trough - s.fmin)
    return LimitCheck(
        "rotor_thrust",
        "N",
        s.fmax,
        s.peak,
        s.peak_time,
        float(margin),
        found,
        lower_limit=s.fmin,
        trough=s.trough,
        trough_time=s.trough_time,
        peak_bound=max(s.bound_hi, s.peak),
    )
