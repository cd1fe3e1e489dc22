"""Minimum jerk against minimum snap on the same nodes (the paper's Section VI-A).

The paper plans its nodes (Eqs. 9-11) with both orders and observes that "the minimum
snap trajectory always overshoots more than the minimum jerk trajectory after a given
node point" (Figs. 2-6). :func:`compare_orders` measures that claim exactly: for every
segment and axis the *overshoot* is how far the trajectory leaves the interval spanned by
the segment's two end nodes,

    overshoot_i = max(0, max_t x(t) - max(w_i, w_{i+1}), min(w_i, w_{i+1}) - min_t x(t)),

computed from the exact extrema of each segment (polynomial roots, not sampling), together
with the peak speed, acceleration, jerk and snap (exact maxima of the Euclidean norm over
the position axes) and the cost of each order.

Rounding leaves excursions of about 1e-16 times the node values where a segment only
touches its end nodes. An overshoot counts only when it exceeds
:data:`OVERSHOOT_RTOL` times the axis's *node spacing* (its largest node-to-node step;
for an axis whose nodes are all equal, the largest step of any axis); smaller ones are
reported as exactly 0, and the tolerance is part of the summary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..planning import plan
from ..planning.problem import parse_order
from ..polynomial import PiecewisePolynomial

__all__ = ["ComparisonResult", "OrderSummary", "compare_orders", "paper_comparison_cases"]

OVERSHOOT_RTOL = 1e-9
"""Overshoots at or below this fraction of an axis's node spacing count as none."""

_DERIVATIVE_NAMES = ("speed", "acceleration", "jerk", "snap")


@dataclass(frozen=True)
class OrderSummary:
    """Measurements of one planned order.

    Attributes
    ----------
    order : int
        The minimised derivative r.
    trajectory : PiecewisePolynomial
    cost_per_axis : ndarray, shape (D,)
        ``integral (x_d^(r))**2 dt`` per axis (the paper's ``p^T Q p``).
    overshoot : ndarray, shape (M, D)
        Excursion beyond each segment's node interval, per axis (units of the nodes).
    peaks : dict
        Exact maxima of the norm over the position axes: ``speed``, ``acceleration``,
        ``jerk``, ``snap`` (units / s**k), each ``(value, time)``.
    peak_abs_per_axis : ndarray, shape (5, D)
        Largest absolute value of derivatives 0..4 per axis.
    """

    order: int
    trajectory: PiecewisePolynomial
    cost_per_axis: np.ndarray
    overshoot: np.ndarray
    peaks: dict
    peak_abs_per_axis: np.ndarray

    @property
    def cost(self) -> float:
        return float(self.cost_per_axis.sum())


@dataclass(frozen=True)
class ComparisonResult:
    """Minimum jerk and minimum snap through the same nodes.

    Attributes
    ----------
    waypoints : ndarray, shape (n, D)
        The nodes (x, y, z in metres, and the heading in radians when given).
    times : ndarray, shape (n,)
        The node times, seconds.
    jerk, snap : OrderSummary
        Each order's trajectory, costs, overshoots and peaks.
    axis_names : tuple of str
        The names of the D axes in the summary.
    tolerance : ndarray, shape (D,)
        Per axis, the overshoot below which none is counted (see the module notes).
    """

    waypoints: np.ndarray
    times: np.ndarray
    jerk: OrderSummary
    snap: OrderSummary
    axis_names: tuple[str, ...]
    tolerance: np.ndarray
    """Per axis, the overshoot below which none is counted (see the module notes)."""

    def summary(self) -> dict:
        """JSON-ready numbers: per order the cost and overshoot per axis, and the peaks."""
        out: dict = {
            "times": self.times.tolist(),
            "axes": list(self.axis_names),
            "overshoot_tolerance": dict(zip(self.axis_names, self.tolerance.tolist(), strict=True)),
        }
        for name in ("jerk", "snap"):
            s: OrderSummary = getattr(self, name)
            out[name] = {
                "cost": s.cost,
                "cost_per_axis": dict(zip(self.axis_names, s.cost_per_axis.tolist(), strict=True)),
                "max_overshoot_per_axis": dict(
                    zip(self.axis_names, s.overshoot.max(axis=0).tolist(), strict=True)
                ),
                "overshoot_per_piece": {
                    a: s.overshoot[:, d].tolist() for d, a in enumerate(self.axis_names)
                },
                "peaks": {k: {"value": v[0], "time": v[1]} for k, v in s.peaks.items()},
                # both integrals for both trajectories: each order is optimal for its own
                "jerk_integral": s.trajectory.cost(3),
                "snap_integral": s.trajectory.cost(4),
            }
        out["snap_overshoots_more"] = {
            a: bool(self.snap.overshoot[:, d].max() > self.jerk.overshoot[:, d].max())
            for d, a in enumerate(self.axis_names)
        }
        return out


def overshoot_tolerance(waypoints) -> np.ndarray:
    """Per axis, :data:`OVERSHOOT_RTOL` times the node spacing, shape (D,).

    The node spacing of an axis is its largest ``|w[i+1] - w[i]|``; an axis whose nodes
    are all equal takes the largest step of any axis (and 1 when every node is equal).
    """
    w = np.asarray(waypoints, dtype=float)
    steps = np.abs(np.diff(w, axis=0)).max(axis=0)
    fallback = steps.max() if steps.max() > 0 else 1.0
    return OVERSHOOT_RTOL * np.where(steps > 0, steps, fallback)


def _summarise(
    order: int, traj: PiecewisePolynomial, waypoints: np.ndarray, cost_axes, position_axes
) -> OrderSummary:
    ext = traj.extrema(0, per_segment=True)
    lo = np.minimum(waypoints[:-1], waypoints[1:])
    hi = np.maximum(waypoints[:-1], waypoints[1:])
    overshoot = np.maximum(0.0, np.maximum(ext.maximum - hi, lo - ext.minimum))
    overshoot[overshoot <= overshoot_tolerance(waypoints)] = 0.0
    peaks = {}
    for k, name in enumerate(_DERIVATIVE_NAMES, start=1):
        nm = traj.max_norm(k, axes=position_axes)
        peaks[name] = (nm.value, nm.time)
    peak_abs = np.array([traj.extrema(k).max_abs for k in range(5)])
    return OrderSummary(order, traj, np.asarray(cost_axes), overshoot, peaks, peak_abs)


def compare_orders(
    waypoints,
    times,
    *,
    start="rest",
    end="rest",
    derivatives=None,
    position_axes=slice(0, 3),
    axis_names: tuple[str, ...] | None = None,
) -> ComparisonResult:
    """Plan minimum jerk and minimum snap through the same nodes and measure both.

    Parameters
    ----------
    waypoints : array_like, shape (n, D)
        Nodes (x, y, z [m] and optionally heading [rad]).
    times : array_like, shape (n,)
        Node times, seconds.
    start, end, derivatives
        Boundary and interior constraints as in :func:`quadtraj.plan`; derivative
        orders must suit minimum jerk (1..2) so that both orders accept them.
    position_axes : slice or list
        The axes whose norm gives speed, acceleration, jerk and snap.
    axis_names : tuple of str, optional
        Names for the summary (default x, y, z, heading, then a4, a5...).

    Returns
    -------
    ComparisonResult
        Both trajectories and their numbers. Overshoots at or below
        :func:`overshoot_tolerance` are reported as 0.
    """
    w = np.asarray(waypoints, dtype=float)
    results = {
        name: plan(w, times, name, start=start, end=end, derivatives=derivatives)
        for name in ("jerk", "snap")
    }
    names = axis_names or tuple(
        ["x", "y", "z", "heading"][: w.shape[1]] + [f"a{d}" for d in range(4, w.shape[1])]
    )
    summaries = {
        name: _summarise(parse_order(name), r.trajectory, w, r.cost_per_axis, position_axes)
        for name, r in results.items()
    }
    return ComparisonResult(
        w,
        np.asarray(times, float),
        summaries["jerk"],
        summaries["snap"],
        names,
        overshoot_tolerance(w),
    )


def paper_comparison_cases() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The paper's two node sets: Eqs. 9-10 (x = y = z = heading) and Eq. 11."""
    nodes = np.array([0.0, 2.0, 3.0, 1.0])
    first = (np.tile(nodes[:, None], 4), np.array([0.0, 1.0, 3.0, 5.0]))
    second = (
        np.array([[0.0, 0.0, 1.0], [2.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-2.0, -1.0, 0.0]]),
        np.array([0.0, 1.5, 4.5, 6.0]),
    )
    return {"nodes_0231": first, "sine_cosine": second}
