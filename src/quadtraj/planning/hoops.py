"""Hoops: circular gates a trajectory must fly through, and exact checks against them.

A :class:`Hoop` is a disc: a centre, a unit normal and a radius (metres, world frame
ENU). A trajectory *crosses* the hoop's plane where ``n . (x(t) - c)`` changes sign; on
every segment that function is a polynomial, so the crossing times are its real roots in
the segment (companion-matrix eigenvalues in normalised time, via
:func:`quadtraj.roots.real_roots_unit_interval`), not a sampled approximation.
At a crossing the *offset* is the distance from the centre within the plane and the
*margin* is ``radius - offset - vehicle_radius`` (metres): the clearance left between
the vehicle's bounding sphere and the rim.

A trajectory *passes* an ordered list of hoops when, for each hoop in turn, it crosses
the plane with positive margin after it passed the previous hoop
(:func:`check_hoops`). Crossings of the plane outside the disc (flying around the hoop)
are allowed and ignored.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, describe, readonly, require_positive, unit_vector
from ..errors import InvalidInputError, NumericalError
from ..polynomial import PiecewisePolynomial
from ..roots import real_roots_unit_interval

__all__ = ["Hoop", "HoopCheck", "HoopCrossing", "HoopPassage", "check_hoops", "plane_crossings"]


#: Largest hoop coordinate or radius (and start or goal coordinate of a course), metres:
#: far beyond any flight (the planner's segments last at most 1e6 s), small enough that
#: squares and products of positions stay finite.
MAX_COORDINATE = 1e9


@dataclass(frozen=True)
class Hoop:
    """A circular gate.

    Parameters
    ----------
    center : array_like, shape (3,)
        Centre of the disc, metres (world frame).
    normal : array_like, shape (3,)
        Normal of the disc's plane, any non-zero length; stored normalised to unit
        length (the direction of travel through the hoop, for example).
    radius : float
        Inner radius of the hoop, metres (> 0).

    Raises
    ------
    InvalidInputError
        A centre or normal that is not 3 finite numbers, a zero normal, a radius that is
        not positive, or a centre coordinate or radius beyond :data:`MAX_COORDINATE`.

    Examples
    --------
    >>> hoop = Hoop([1.0, 1.0, 0.0], [0.0, 0.0, 2.0], 0.5)
    >>> hoop.normal.tolist()
    [0.0, 0.0, 1.0]
    """

    center: np.ndarray
    normal: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        c = as_float_array("center", self.center, shape=(3,)).copy()
        n = unit_vector("normal", self.normal, 3)
        r = require_positive("radius", self.radius)
        for name, big in (("center", float(np.abs(c).max())), ("radius", r)):
            if big > MAX_COORDINATE:
                raise InvalidInputError(
                    f"`{name}`: {big:.6g} m is beyond the supported {MAX_COORDINATE:g} m"
                )
        object.__setattr__(self, "center", readonly(c))
        object.__setattr__(self, "normal", readonly(n))
        object.__setattr__(self, "radius", r)

    @property
    def basis(self) -> np.ndarray:
        """Two orthonormal vectors spanning the hoop's plane, shape (2, 3)."""
        n = self.normal
        helper = np.eye(3)[int(np.argmin(np.abs(n)))]
        e1 = np.cross(n, helper)
        e1 /= np.linalg.norm(e1)
        return np.stack([e1, np.cross(n, e1)])

    def signed_distance(self, points) -> np.ndarray:
        """Signed distance ``dot(n, p - c)`` from the plane, points of shape (..., 3), metres."""
        p = as_float_array("points", points)
        return (p - self.center) @ self.normal

    def offset(self, points) -> np.ndarray:
        """Distance from the centre within the plane, ``|P (p - c)|``, metres."""
        p = as_float_array("points", points)
        d = p - self.center
        return np.linalg.norm(d - np.multiply.outer(d @ self.normal, self.normal), axis=-1)

    def point(self, in_plane) -> np.ndarray:
        """The point ``c + u e1 + v e2`` for in-plane coordinates (..., 2), metres."""
        q = as_float_array("in_plane", in_plane)
        return self.center + q @ self.basis


@dataclass(frozen=True)
class HoopCrossing:
    """One crossing of a hoop's plane.

    Attributes
    ----------
    time : float
        Crossing time, seconds.
    point : ndarray, shape (3,)
        Position at the crossing, metres.
    offset : float
        In-plane distance from the hoop's centre, metres.
    margin : float
        ``radius - offset - vehicle_radius``, metres (positive: clear of the rim).
    direction : int
        +1 when crossing along the normal, -1 against it.
    """

    time: float
    point: np.ndarray
    offset: float
    margin: float
    direction: int


def _position_axes(trajectory: PiecewisePolynomial, axes) -> PiecewisePolynomial:
    if not isinstance(trajectory, PiecewisePolynomial):
        raise InvalidInputError(
            f"`trajectory` must be a PiecewisePolynomial; got {type(trajectory).__name__}"
        )
    try:
        traj = trajectory.select(axes)
    except (IndexError, TypeError) as exc:
        raise InvalidInputError(
            f"`axes` must index the trajectory's {trajectory.dimension} axes; got {describe(axes)}"
        ) from exc
    if traj.dimension != 3:
        raise InvalidInputError(
            f"`axes` must pick 3 position axes of the trajectory; got {traj.dimension} axes"
        )
    return traj


def plane_crossings(
    trajectory: PiecewisePolynomial,
    hoop: Hoop,
    *,
    vehicle_radius: float = 0.0,
    axes=slice(0, 3),
) -> tuple[HoopCrossing, ...]:
    """Every time the trajectory crosses the hoop's plane, exactly.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        The trajectory; ``axes`` selects its x, y, z columns (metres).
    hoop : Hoop
        The hoop whose plane is tested.
    vehicle_radius : float, optional
        Radius of the vehicle's bounding sphere, metres (>= 0), subtracted in the margin.
    axes : index, slice or list, optional
        The position axes (default the first three).

    Returns
    -------
    tuple of HoopCrossing
        In time order. A crossing is a root of ``n . (x(t) - c)`` strictly inside the
        time range where the sign changes; touching the plane without passing it, or
        lying in it at the very start or end, is not a crossing. A segment lying wholly
        in the plane has no isolated crossing and contributes none.
    """
    if not isinstance(hoop, Hoop):
        raise InvalidInputError(f"`hoop` must be a Hoop; got {type(hoop).__name__}")
    vr = float(as_float_array("vehicle_radius", vehicle_radius, ndim=0))
    if vr < 0:
        raise InvalidInputError(f"`vehicle_radius` must be >= 0; got {describe(vehicle_radius)} m")
    traj = _position_axes(trajectory, axes)
    coef = traj.coefficients  # (M, K + 1, 3)
    T = traj.durations
    with np.errstate(over="ignore", invalid="ignore"):
        poly = coef @ hoop.normal  # (M, K + 1), local time
        poly[:, 0] -= hoop.center @ hoop.normal
        normalised = poly * T[:, None] ** np.arange(poly.shape[1])
    if not np.isfinite(normalised).all():
        raise NumericalError(
            "the trajectory's distance to the hoop's plane overflows float64 (coefficients "
            "or durations too large for the plane test)"
        )
    roots = real_roots_unit_interval(normalised)
    times = (traj.breaks[:-1, None] + roots * T[:, None]).ravel()
    # a root at a break may fall a rounding error outside both segments' [0, 1]: breaks
    # that lie in the plane are candidates too (the sign test below decides)
    at_breaks = hoop.signed_distance(traj(traj.breaks))
    near = np.abs(at_breaks) <= 1e-10 * max(1.0, float(np.abs(at_breaks).max()))
    times = np.unique(np.concatenate([times[~np.isnan(times)], traj.breaks[near]]))
    t0, t1 = traj.start_time, traj.end_time
    tol = 1e-9 * (t1 - t0)
    times = times[(times > t0 + tol) & (times < t1 - tol)]
    if times.size:  # merge roots found twice at a break
        keep = np.concatenate([[True], np.diff(times) > tol])
        times = times[keep]
    if times.size == 0:
        return ()
    # the sign is constant between consecutive roots: a crossing changes it
    edges = np.concatenate([[t0], times, [t1]])
    mids = 0.5 * (edges[:-1] + edges[1:])
    sign = np.sign(hoop.signed_distance(traj(mids)))
    points = traj(times)
    offsets = hoop.offset(points)
    out = []
    for k, t in enumerate(times):
        if sign[k] != sign[k + 1] and sign[k] != 0 and sign[k + 1] != 0:
            out.append(
                HoopCrossing(
                    time=float(t),
                    point=readonly(points[k].copy()),
                    offset=float(offsets[k]),
                    margin=float(hoop.radius - offsets[k] - vr),
                    direction=int(sign[k + 1]),
                )
            )
    return tuple(out)


@dataclass(frozen=True)
class HoopPassage:
    """How a trajectory passed (or missed) one hoop of an ordered course.

    Attributes
    ----------
    index : int
        Position of the hoop in the course.
    passed : bool
        Whether a crossing with positive margin follows the previous hoop's passage.
    crossing : HoopCrossing or None
        That crossing (None when missed).
    best_margin : float
        The largest margin over all crossings of this hoop's plane after the previous
        passage, metres (``-inf`` when the plane is never crossed): how far a missed
        hoop was missed by.
    """

    index: int
    passed: bool
    crossing: HoopCrossing | None
    best_margin: float


@dataclass(frozen=True)
class HoopCheck:
    """The result of :func:`check_hoops`.

    Attributes
    ----------
    passages : tuple of HoopPassage
        One per hoop, in course order.
    passed : bool
        Every hoop passed, in order.
    margins : ndarray, shape (H,)
        The margin of each passage, metres (the best margin for a missed hoop).
    times : ndarray, shape (H,)
        Passage times, seconds (NaN for a missed hoop).
    """

    passages: tuple[HoopPassage, ...]
    passed: bool
    margins: np.ndarray
    times: np.ndarray


def check_hoops(
    trajectory: PiecewisePolynomial,
    hoops: Sequence[Hoop],
    *,
    vehicle_radius: float = 0.0,
    axes=slice(0, 3),
) -> HoopCheck:
    """Check that a trajectory flies through hoops in order, with positive margin.

    For each hoop in turn the passage is the first crossing of its plane, after the
    previous hoop's passage, whose margin ``radius - offset - vehicle_radius`` is
    positive. See :func:`plane_crossings` for the crossing semantics.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        The trajectory (x, y, z in ``axes``, metres).
    hoops : sequence of Hoop
        The course, in the order to fly it.
    vehicle_radius : float, optional
        Radius of the vehicle's bounding sphere, metres.
    axes : index, slice or list, optional
        The position axes (default the first three).

    Returns
    -------
    HoopCheck
    """
    if not isinstance(hoops, Sequence):
        raise InvalidInputError(f"`hoops` must be a sequence of Hoop; got {type(hoops).__name__}")
    hoops = tuple(hoops)
    if not hoops:
        raise InvalidInputError("`hoops` must hold at least one Hoop; got an empty sequence")
    passages = []
    after = -np.inf
    for i, hoop in enumerate(hoops):
        crossings = [
            c
            for c in plane_crossings(trajectory, hoop, vehicle_radius=vehicle_radius, axes=axes)
            if c.time > after
        ]
        good = next((c for c in crossings if c.margin > 0), None)
        best = max((c.margin for c in crossings), default=-np.inf)
        passages.append(HoopPassage(i, good is not None, good, best))
        if good is not None:
            after = good.time
    # a passage passed exactly when it has a crossing
    margins = np.array(
        [p.best_margin if p.crossing is None else p.crossing.margin for p in passages]
    )
    times = np.array([np.nan if p.crossing is None else p.crossing.time for p in passages])
    return HoopCheck(
        passages=tuple(passages),
        passed=all(p.passed for p in passages),
        margins=readonly(margins),
        times=readonly(times),
    )
