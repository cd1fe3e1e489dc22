"""Hypotheses for the paper's node times on the hoop course, each tested numerically.

Each :class:`Hypothesis` changes one thing in our formulation (energy per axis, minimum
jerk, a heading channel, free ends, a hoop clearance constraint) or runs an
fmincon-like optimiser (SLSQP with finite-difference gradients, or an interior-point
method, on an energy computed independently in absolute-time monomials by
:func:`global_time_energy`), and reports how far its optimum lies from the paper's times.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, minimize, minimize_scalar

from ..planning.allocation import allocate_times, kkt_residual
from ..planning.plan import plan
from ..planning.sensitivity import duration_gradient
from .hoop_course import (
    DURATION_BOUNDS,
    PAPER_HOOP_CENTERS,
    PAPER_NODE_TIMES,
    PAPER_WAYPOINTS,
    TIME_WEIGHT,
    TOTAL_DURATION,
    paper_durations,
)

__all__: list[str] = []


def global_time_energy(times, waypoints, order: int = 4) -> float:
    """Minimum-derivative energy by a dense KKT solve in absolute-time monomials.

    An independent implementation in the style of the paper's quadprog set-up (one
    coefficient vector per segment in powers of the absolute time ``t``, rest to rest,
    continuity up to ``2r - 2``), used as the fmincon-like baseline's objective. Its
    conditioning grows like ``t_f**(4r - 2)``; fine for the paper's 6 s course.
    """
    times = np.asarray(times, dtype=float)
    w = np.asarray(waypoints, dtype=float)
    r, n, m = order, 2 * order, len(times) - 1

    def row(t: float, k: int) -> np.ndarray:
        return np.array([math.perm(j, k) * t ** (j - k) if j >= k else 0.0 for j in range(n)])

    q = np.zeros((m * n, m * n))
    a_rows, b_rows = [], []
    for i in range(m):
        a, b = times[i], times[i + 1]
        for j in range(r, n):
            for l in range(r, n):
                e = j + l - 2 * r + 1
                q[i * n + j, i * n + l] = math.perm(j, r) * math.perm(l, r) * (b**e - a**e) / e
        for t, p in ((a, w[i]), (b, w[i + 1])):
            a_rows.append(np.r_[np.zeros(i * n), row(t, 0), np.zeros((m - 1 - i) * n)])
            b_rows.append(p)
    for k in range(1, r):
        a_rows.append(np.r_[row(times[0], k), np.zeros((m - 1) * n)])
        a_rows.append(np.r_[np.zeros((m - 1) * n), row(times[-1], k)])
        b_rows += [np.zeros(w.shape[1])] * 2
    for i in range(1, m):
        for k in range(1, 2 * r - 1):
            a_ = np.zeros(m * n)
            a_[(i - 1) * n : i * n], a_[i * n : (i + 1) * n] = row(times[i], k), -row(times[i], k)
            a_rows.append(a_)
            b_rows.append(np.zeros(w.shape[1]))
    a_mat, b_mat = np.array(a_rows), np.array(b_rows)
    kkt = np.block([[2 * q, a_mat.T], [a_mat, np.zeros((len(a_mat), len(a_mat)))]])
    sol = np.linalg.solve(kkt, np.vstack([np.zeros((m * n, w.shape[1])), b_mat]))
    p = sol[: m * n]
    return float(np.einsum("id,ij,jd->", p, q, p))


@dataclass(frozen=True)
class Hypothesis:
    """One candidate explanation of the paper's times, tested numerically.

    Attributes
    ----------
    name : str
        Short label.
    description : str
        What was changed with respect to our formulation.
    node_times : ndarray, shape (4,)
        The optimum under the changed formulation (or where the run stopped), seconds.
    energy : float
        Its energy under the changed formulation.
    paper_energy : float
        The paper's times under the changed formulation.
    paper_kkt_residual : float
        Relative KKT residual of the paper's times under the changed formulation (NaN
        where the formulation has extra constraints).
    max_time_error : float
        ``max |node_times - paper node times|``, seconds: 0 would reproduce the paper.
    evaluations : int
        Energy evaluations used.
    """

    name: str
    description: str
    node_times: np.ndarray
    energy: float
    paper_energy: float
    paper_kkt_residual: float
    max_time_error: float
    evaluations: int


def paper_times_kkt(at_paper) -> float:
    """Relative KKT residual of the course's allocation problem at the paper's times.

    Parameters
    ----------
    at_paper : PlanResult
        The plan through the course's waypoints at :data:`PAPER_NODE_TIMES`.

    Returns
    -------
    float
        The residual of :func:`~quadtraj.planning.allocation.kkt_residual` (bounds
        :data:`DURATION_BOUNDS`, total :data:`TOTAL_DURATION` as an equality).
    """
    lo, hi = DURATION_BOUNDS
    kkt, _ = kkt_residual(
        duration_gradient(at_paper),
        TIME_WEIGHT,
        paper_durations(),
        lo,
        hi,
        float(PAPER_NODE_TIMES[-1]),
        "equal",
    )
    return kkt


def _variant(name: str, description: str, waypoints, order="snap", **conditions) -> Hypothesis:
    lo, hi = DURATION_BOUNDS
    res = allocate_times(
        waypoints, order, TIME_WEIGHT, lo, hi, total_duration=TOTAL_DURATION, **conditions
    )
    at_paper = plan(waypoints, PAPER_NODE_TIMES, order, **conditions)
    kkt = paper_times_kkt(at_paper)
    return Hypothesis(
        name,
        description,
        res.times,
        res.energy,
        at_paper.cost,
        kkt,
        float(np.abs(res.times - PAPER_NODE_TIMES).max()),
        res.evaluations,
    )


def _closest_distance(durations, center) -> float:
    traj = plan(PAPER_WAYPOINTS, np.r_[0.0, np.cumsum(durations)], "snap").trajectory
    grid = np.linspace(traj.start_time, traj.end_time, 1201)
    i = int(np.argmin(np.linalg.norm(traj(grid) - center, axis=1)))
    best = minimize_scalar(
        lambda t: float(np.linalg.norm(traj(t) - center)),
        bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
        method="bounded",
        options={"xatol": 1e-10},
    )
    return float(best.fun)


def _slsqp(fun, x0, *, jac=None, extra=()) -> tuple[np.ndarray, float, int]:
    lo, hi = DURATION_BOUNDS
    res = minimize(
        fun,
        np.asarray(x0, dtype=float),
        jac=jac,
        method="SLSQP",
        bounds=[(lo, hi)] * 3,
        constraints=[{"type": "eq", "fun": lambda t: t.sum() - TOTAL_DURATION}, *extra],
        options={"ftol": 1e-12, "maxiter": 200},
    )
    return res.x, float(res.fun), int(res.nfev)


def _clearance_hypothesis() -> Hypothesis:
    """Minimise the energy with hoop 1 no farther than the paper's trajectory passes it."""
    c = np.asarray(PAPER_HOOP_CENTERS[0])
    limit = _closest_distance(paper_durations(), c)

    def energy(t):
        return plan(PAPER_WAYPOINTS, np.r_[0.0, np.cumsum(t)], "snap").cost

    def gradient(t):
        return duration_gradient(plan(PAPER_WAYPOINTS, np.r_[0.0, np.cumsum(t)], "snap"))

    cons = ({"type": "ineq", "fun": lambda t: limit - _closest_distance(t, c)},)
    t, e, nfev = _slsqp(energy, [2.0, 1.5, 2.5], jac=gradient, extra=cons)
    times = np.r_[0.0, np.cumsum(t)]
    return Hypothesis(
        "hoop-1 clearance",
        f"minimum snap with the trajectory's closest approach to hoop 1 at most the paper's "
        f"{limit:.4f} m (hoop clearance as a constraint)",
        times,
        e,
        plan(PAPER_WAYPOINTS, PAPER_NODE_TIMES).cost,
        float("nan"),
        float(np.abs(times - PAPER_NODE_TIMES).max()),
        nfev,
    )


def _fmincon_like(start) -> Hypothesis:
    """SLSQP on finite differences of the absolute-time energy, as fmincon would run."""

    def energy(t):
        return global_time_energy(np.r_[0.0, np.cumsum(t)], PAPER_WAYPOINTS)

    t, e, nfev = _slsqp(energy, start)
    times = np.r_[0.0, np.cumsum(t)]
    return Hypothesis(
        f"fmincon-like from {list(start)}",
        "SLSQP, finite-difference gradients, energy from a dense solve in absolute-time "
        f"monomials, started at durations {list(start)} s",
        times,
        e,
        global_time_energy(PAPER_NODE_TIMES, PAPER_WAYPOINTS),
        float("nan"),
        float(np.abs(times - PAPER_NODE_TIMES).max()),
        nfev,
    )


def _interior_point(start) -> Hypothesis:
    """scipy's trust-constr (an interior-point method, like fmincon's default) on FD."""
    lo, hi = DURATION_BOUNDS

    def energy(t):
        return global_time_energy(np.r_[0.0, np.cumsum(t)], PAPER_WAYPOINTS)

    cons = LinearConstraint(np.ones((1, 3)), TOTAL_DURATION, TOTAL_DURATION)
    with warnings.catch_warnings():  # its quasi-Newton update warns on flat steps
        warnings.simplefilter("ignore")
        res = minimize(
            energy,
            np.asarray(start, dtype=float),
            method="trust-constr",
            bounds=Bounds(lo, hi),
            constraints=[cons],
            options={"maxiter": 1000},
        )
    times = np.r_[0.0, np.cumsum(res.x)]
    return Hypothesis(
        f"interior-point from {list(start)}",
        "trust-constr (interior point, as fmincon's default), finite-difference gradients, "
        f"absolute-time energy, started at durations {list(start)} s",
        times,
        float(res.fun),
        global_time_energy(PAPER_NODE_TIMES, PAPER_WAYPOINTS),
        float("nan"),
        float(np.abs(times - PAPER_NODE_TIMES).max()),
        int(res.nfev),
    )


def hypotheses() -> tuple[Hypothesis, ...]:
    """Every tested explanation of the paper's times, each re-optimised (module notes)."""
    w = PAPER_WAYPOINTS
    chord = np.diff(w[:, :2], axis=0)
    heading = np.arctan2(chord[:, 1], chord[:, 0])
    heading = np.r_[heading, heading[-1]]
    out = [
        _variant("ours (x+y+z)", "Eq. 4 with the energy summed over x, y, z, rest to rest", w),
        _variant("x only", "energy of the x axis alone", w[:, [0]]),
        _variant("y only", "energy of the y axis alone", w[:, [1]]),
        _variant("z only", "energy of the z axis alone", w[:, [2]]),
        _variant("minimum jerk", "r = 3 instead of 4", w, "jerk"),
        _variant(
            "with heading",
            "a fourth channel: heading along each segment's chord (rad), as in the paper's "
            "first example",
            np.c_[w, heading],
        ),
        _variant(
            "free ends",
            "no rest conditions at t0 and tf (a cubic then fits all four nodes: zero snap)",
            w,
            start="free",
            end="free",
        ),
        _clearance_hypothesis(),
    ]
    out += [_fmincon_like(s) for s in ((2.0, 1.0, 3.0), (2.0, 2.0, 2.0), (1.5, 1.5, 3.0))]
    out.append(_interior_point((2.0, 1.0, 3.0)))
    return tuple(out)
