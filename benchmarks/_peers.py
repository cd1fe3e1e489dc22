"""Adapters that put quadtraj and its peers behind one interface for the benchmarks.

Each adapter solves the same problem, 3-D (or 4-D) minimum snap, rest to rest
(velocity, acceleration and jerk zero at both ends), through given waypoints at given
node times, and exposes:

- ``reason``: ``None`` when the peer is importable, otherwise why it is not;
- ``prepare(waypoints, times)``: converts the input into the form the peer's API takes
  (outside the timed region, which is generous to the peer);
- ``solve(prepared)``: the timed call, returning the peer's own result object;
- ``sample(result, t)``: positions at times ``t``, shape (len(t), D);
- ``cost(result)``: the integral of the squared snap summed over axes.

Peers (installed from PyPI by the ``bench`` extra):

- minsnap-trajectories 0.3 (Bry, Richter and Roy's unconstrained closed form on dense
  matrices): ``generate_trajectory(waypoints, degree=7, idx_minimized_orders=4,
  num_continuous_orders=4)``, with jerk pinned to zero at both ends (the package pins
  only velocity and acceleration by default).
- RotorPy 3.0 ``MinSnap`` (Mellinger and Kumar's QP on dense matrices, solved by cvxopt):
  it allocates segment times itself as distance / ``v_avg``, so the random walks give
  node times equal to the cumulative distance at 1 m/s, and for other times (the paper's
  case) the adapter assembles the QP from RotorPy's own module functions at the given
  durations. Its mid-segment speed bound is made inactive (``v_max=1e6``). It always
  solves a fourth (yaw) axis as well; 3-D problems give it zero yaw.
- spline-trajectory 0.1 (a C++ MINCO-style banded solve): ``SepticSpline{D}D(times,
  waypoints)`` with the default all-zero boundary conditions. Its API takes the node
  times as ``list[float]``; the list is made in ``prepare``.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from quadtraj.planning import plan, plan_batch
from quadtraj.polynomial import PiecewisePolynomial

__all__ = ["PEERS", "Peer", "ours_batch", "version_of"]

#: RotorPy's mid-segment speed and yaw-rate bounds, set far above any speed the
#: benchmark problems reach so that the inequality constraints stay inactive.
ROTORPY_INACTIVE_BOUND = 1e6


def version_of(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


@dataclass
class Peer:
    """One planner behind the common interface (see the module notes)."""

    name: str
    dist: str
    prepare: Callable
    solve: Callable
    sample: Callable
    cost: Callable
    load: Callable[[], None] = lambda: None
    reason: str | None = field(default=None, init=False)

    def check(self) -> Peer:
        try:
            self.load()
        except Exception as exc:  # any import failure makes the peer skip, with its reason
            self.reason = f"{type(exc).__name__}: {exc}"
        return self


# ----------------------------------------------------------------------- quadtraj
def _ours_prepare(waypoints, times):
    return np.ascontiguousarray(waypoints, dtype=float), np.ascontiguousarray(times, dtype=float)


def _ours_solve(prepared):
    return plan(prepared[0], prepared[1], order="snap")


def ours_batch(waypoints, times):
    """``plan_batch`` for the batch benchmark: waypoints (B, n, D), times (n,)."""
    return plan_batch(waypoints, times, order="snap")


# ----------------------------------------------------------- minsnap-trajectories
def _ms_load():
    import minsnap_trajectories  # noqa: F401


def _ms_prepare(waypoints, times):
    import minsnap_trajectories as ms

    n, D = waypoints.shape
    zero = np.zeros(D)
    refs = []
    for i in range(n):
        ends = {"jerk": zero} if i in (0, n - 1) else {}
        refs.append(ms.Waypoint(time=float(times[i]), position=waypoints[i], **ends))
    return refs


def _ms_solve(refs):
    import minsnap_trajectories as ms

    return ms.generate_trajectory(refs, degree=7, idx_minimized_orders=4, num_continuous_orders=4)


def _ms_sample(result, t):
    import minsnap_trajectories as ms

    return ms.compute_trajectory_derivatives(result, t, 1)[0]


def _ms_cost(result):
    return PiecewisePolynomial(result.time_reference, result.coefficients).cost(4)


# --------------------------------------------------------------------------- RotorPy
def _ro_load():
    import rotorpy.trajectories.minsnap  # noqa: F401


def _ro_prepare(waypoints, times):
    n, D = waypoints.shape
    if D not in (3, 4):
        raise ValueError(f"RotorPy plans x, y, z and yaw only; got {D} axes")
    points = np.ascontiguousarray(waypoints[:, :3], dtype=float)
    yaw = waypoints[:, 3].copy() if D == 4 else np.zeros(n)
    dur = np.diff(times)
    own = np.allclose(dur, np.linalg.norm(np.diff(points, axis=0), axis=1), rtol=1e-12, atol=0)
    return points, yaw, dur, float(times[0]), own, D


def _ro_solve(prepared):
    """RotorPy's MinSnap when its own time allocation (1 m/s) gives our node times;
    otherwise its QP assembled from its module functions at the given durations."""
    from rotorpy.trajectories import minsnap as ro

    points, yaw, dur, t0, own, D = prepared
    if own:
        traj = ro.MinSnap(
            points,
            yaw_angles=yaw,
            v_max=ROTORPY_INACTIVE_BOUND,
            yaw_rate_max=ROTORPY_INACTIVE_BOUND,
            v_avg=1.0,
            verbose=False,
        )
        return t0 + traj.t_keyframes, traj.x_poly, traj.yaw_poly, D
    ro.cvxopt.solvers.options["show_progress"] = False
    m = dur.size
    P = ro.block_diag(*[ro.H_fun(dt, k=7) for dt in dur])
    q = np.zeros((8 * m, 1))
    polys = []
    for axis in (*points.T, yaw):
        A, b, G, h = ro.get_1d_constraints(axis, dur, m, k=7, vmax=ROTORPY_INACTIVE_BOUND)
        c = ro.cvxopt_solve_qp(P, q=q, G=G, h=h, A=A, b=b)
        polys.append(np.flip(c.reshape(m, 8), axis=1))  # RotorPy stores descending powers
    x_poly = np.stack(polys[:3], axis=1)
    breaks = np.concatenate([[t0], t0 + np.cumsum(dur)])
    return breaks, x_poly, polys[3][:, None, :], D


def _ro_trajectory(result):
    breaks, x_poly, yaw_poly, D = result
    desc = np.concatenate([x_poly, yaw_poly], axis=1)[:, :D]  # (M, D, 8), descending
    return PiecewisePolynomial(breaks, np.flip(desc, axis=2).transpose(0, 2, 1))


def _ro_sample(result, t):
    return _ro_trajectory(result)(t)


def _ro_cost(result):
    return _ro_trajectory(result).cost(4)


# ---------------------------------------------------------------- spline-trajectory
def _st_load():
    import spline_trajectory  # noqa: F401


def _st_prepare(waypoints, times):
    import spline_trajectory as st

    D = waypoints.shape[1]
    cls = getattr(st, f"SepticSpline{D}D", None)
    if cls is None:
        raise ValueError(f"spline-trajectory supports 1 to 6 axes; got {D}")
    return cls, times.tolist(), np.ascontiguousarray(waypoints, dtype=float)


def _st_solve(prepared):
    cls, times, waypoints = prepared
    return cls(times, waypoints)


def _st_sample(result, t):
    import spline_trajectory as st

    return np.asarray(result.evaluate_batch(np.asarray(t).tolist(), st.Deriv.Pos))


def _st_cost(result):
    return float(result.energy)


def PEERS() -> list[Peer]:
    """Fresh adapters, ours first; each checked for importability."""
    peers = [
        Peer(
            "quadtraj",
            "quadtraj",
            _ours_prepare,
            _ours_solve,
            lambda res, t: res.trajectory(t),
            lambda res: res.cost,
        ),
        Peer(
            "minsnap-trajectories",
            "minsnap-trajectories",
            _ms_prepare,
            _ms_solve,
            _ms_sample,
            _ms_cost,
            _ms_load,
        ),
        Peer("RotorPy MinSnap", "rotorpy", _ro_prepare, _ro_solve, _ro_sample, _ro_cost, _ro_load),
        Peer(
            "spline-trajectory",
            "spline-trajectory",
            _st_prepare,
            _st_solve,
            _st_sample,
            _st_cost,
            _st_load,
        ),
    ]
    return [p.check() for p in peers]
