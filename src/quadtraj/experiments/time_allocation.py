"""The paper's time-allocation course (its Sections IV and VI-B), reproduced and explained.

Four hand-picked nodes (x, y, z below), minimum snap, ``t_0 = 0``, ``t_f = 6`` s,
``1 <= tau_i <= 3`` s, ``K_tau = 1`` and two hoops centred at ``[1, 1, 0]`` and
``[3, 3, 0.5]``. The paper's fmincon returned the node times ``[0, 1.9557, 3.0000,
5.9999]``. :func:`time_allocation` computes

* our optimum of Eq. 4 (energy summed over x, y, z, rest to rest) with its KKT residual,
* the paper's times under the same formulation: energy, objective and KKT residual,
* a set of hypotheses for the difference, each re-optimised and compared with the
  paper's times (energy per axis, minimum jerk, a heading channel, free ends, a hoop
  clearance constraint, and fmincon-like runs: SLSQP with finite-difference gradients
  on an energy computed independently in absolute-time monomials, from three starts),
* the margins of both solutions at the hoops, and the gate-aware plan
  (:func:`quadtraj.planning.gates.plan_through_hoops`) that chooses the crossing
  points itself.

Hoop geometry (the paper gives only the centres): radius 0.5 m, the smallest round size
through which the paper's own trajectory passes with room for a vehicle (it crosses the
second hoop's plane 0.354 m from the centre); each normal is the direction of travel
of the paper's trajectory where it comes closest to the centre
(:func:`derive_hoop_normals`), frozen to three decimals in :data:`HOOP_NORMALS` so the
course does not depend on any solution. Margins are reported for a vehicle of radius
0.1 m (a 92 mm Crazyflie-class frame with propellers is about 0.07 m).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, minimize, minimize_scalar

from ..planning.allocation import AllocationResult, allocate_times, kkt_residual
from ..planning.gates import GatePlan, plan_through_hoops
from ..planning.hoops import Hoop, check_hoops
from ..planning.plan import plan
from ..planning.sensitivity import duration_gradient

__all__ = [
    "GATE_MARGIN",
    "HOOP_NORMALS",
    "HOOP_RADIUS",
    "PAPER_HOOP_CENTERS",
    "PAPER_NODE_TIMES",
    "PAPER_WAYPOINTS",
    "VEHICLE_RADIUS",
    "Hypothesis",
    "TimeAllocationResult",
    "derive_hoop_normals",
    "global_time_energy",
    "paper_hoops",
    "time_allocation",
]

PAPER_WAYPOINTS = np.array(
    [[0.0426, -0.0743, -0.5], [1.3905, 1.2813, 0.25], [1.7822, 2.3309, 0.75], [3.4758, 3.4679, 0.0]]
)
"""The paper's nodes (x, y, z), metres, shape (4, 3)."""
PAPER_WAYPOINTS.flags.writeable = False
PAPER_NODE_TIMES = (0.0, 1.9557, 3.0, 5.9999)
"""Node times reported by the paper's fmincon, seconds."""
PAPER_HOOP_CENTERS = ((1.0, 1.0, 0.0), (3.0, 3.0, 0.5))
"""The paper's hoop centres (Eq. 12), metres."""
HOOP_RADIUS = 0.5
"""Our choice of hoop radius, metres (see the module notes)."""
HOOP_NORMALS = ((0.604, 0.690, 0.399), (0.843, 0.390, -0.371))
"""Our choice of hoop normals: :func:`derive_hoop_normals` to three decimals."""
VEHICLE_RADIUS = 0.1
"""Vehicle radius for the margins, metres."""
GATE_MARGIN = 0.1
"""Clearance the gate-aware plan must keep beyond the vehicle radius, metres."""
TOTAL_DURATION = 6.0
DURATION_BOUNDS = (1.0, 3.0)
TIME_WEIGHT = 1.0


def paper_hoops(radius: float = HOOP_RADIUS) -> tuple[Hoop, ...]:
    """The paper's two hoops with our radius and normals."""
    pairs = zip(PAPER_HOOP_CENTERS, HOOP_NORMALS, strict=True)
    return tuple(Hoop(np.array(c), np.array(n), radius) for c, n in pairs)


def derive_hoop_normals(samples: int = 6001) -> np.ndarray:
    """Direction of travel of the paper's trajectory at its closest approach to each centre.

    The closest time is bracketed on a grid of ``samples`` points and refined by a
    bounded scalar minimisation. Returns unit vectors, shape (2, 3).
    """
    traj = plan(PAPER_WAYPOINTS, PAPER_NODE_TIMES, "snap").trajectory
    grid = np.linspace(traj.start_time, traj.end_time, samples)
    out = []
    for c in np.asarray(PAPER_HOOP_CENTERS):
        i = int(np.argmin(np.linalg.norm(traj(grid) - c, axis=1)))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, samples - 1)]
        best = minimize_scalar(
            lambda t, c=c: float(np.linalg.norm(traj(t) - c)),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12},
        )
        v = traj(best.x, 1)
        out.append(v / np.linalg.norm(v))
    return np.array(out)


def global_time_energy(times, waypoints, order: int = 4) -> float:
    """Minimum-derivative energy by a dense KKT solve in absolute-time monomials.

    An independent implementation in the style of the paper's quadprog set-up (one
    coefficient vector per piece in powers of the absolute time ``t``, rest to rest,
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


def _paper_durations() -> np.ndarray:
    return np.diff(np.asarray(PAPER_NODE_TIMES))


def _variant(name: str, description: str, waypoints, order="snap", **conditions) -> Hypothesis:
    lo, hi = DURATION_BOUNDS
    res = allocate_times(
        waypoints, order, TIME_WEIGHT, lo, hi, total_duration=TOTAL_DURATION, **conditions
    )
    at_paper = plan(waypoints, PAPER_NODE_TIMES, order, **conditions)
    kkt, _ = kkt_residual(
        duration_gradient(at_paper),
        TIME_WEIGHT,
        _paper_durations(),
        lo,
        hi,
        float(PAPER_NODE_TIMES[-1]),
        "equal",
    )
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
    limit = _closest_distance(_paper_durations(), c)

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


def _hypotheses() -> tuple[Hypothesis, ...]:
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


@dataclass(frozen=True)
class TimeAllocationResult:
    """Everything :func:`time_allocation` computes.

    Attributes
    ----------
    node_times : ndarray, shape (4,)
        Our optimal node times, seconds (``results.json: time_allocation.node_times``).
    durations : ndarray, shape (3,)
        Our optimal segment durations, seconds.
    energy, objective, kkt_residual : float
        Our optimum's snap energy (m^2/s^7), ``energy + K_tau * t_f`` and KKT residual.
    allocation : AllocationResult
        The full allocation result (trajectory, iterations, status).
    paper_node_times : ndarray, shape (4,)
        The paper's node times, seconds.
    paper_energy, paper_objective, paper_kkt_residual : float
        The same quantities at the paper's times under our formulation.
    hypotheses : tuple of Hypothesis
        The explanations tested (see the module notes).
    hoops : tuple of Hoop
        The course's hoops with our radius and normals.
    vehicle_radius : float
        Vehicle radius used in the margins, metres.
    paper_margins, optimum_margins : ndarray, shape (2,)
        Hoop margins of the trajectory at the paper's times and at ours (paper nodes).
    gate : GatePlan
        The gate-aware plan: start and goal of the paper, crossing points and times
        optimised, margin at least :data:`GATE_MARGIN`, same bounds and total.
    """

    node_times: np.ndarray
    durations: np.ndarray
    energy: float
    objective: float
    kkt_residual: float
    allocation: AllocationResult
    paper_node_times: np.ndarray
    paper_energy: float
    paper_objective: float
    paper_kkt_residual: float
    hypotheses: tuple[Hypothesis, ...]
    hoops: tuple[Hoop, ...]
    vehicle_radius: float
    paper_margins: np.ndarray
    optimum_margins: np.ndarray
    gate: GatePlan

    def summary(self) -> dict:
        """Plain numbers for JSON (results.json)."""
        return {
            "node_times": self.node_times.tolist(),
            "durations": self.durations.tolist(),
            "energy": self.energy,
            "objective": self.objective,
            "kkt_residual": self.kkt_residual,
            "paper_node_times": self.paper_node_times.tolist(),
            "paper_energy": self.paper_energy,
            "paper_objective": self.paper_objective,
            "paper_kkt_residual": self.paper_kkt_residual,
            "hoop_radius": self.hoops[0].radius,
            "hoop_normals": [h.normal.tolist() for h in self.hoops],
            "vehicle_radius": self.vehicle_radius,
            "paper_margins": self.paper_margins.tolist(),
            "optimum_margins": self.optimum_margins.tolist(),
            "gate": {
                "node_times": self.gate.times.tolist(),
                "waypoints": self.gate.waypoints.tolist(),
                "energy": self.gate.energy,
                "objective": self.gate.objective,
                "margins": self.gate.margins.tolist(),
                "kkt_residual": self.gate.kkt_residual,
            },
            "hypotheses": [
                {
                    "name": h.name,
                    "node_times": h.node_times.tolist(),
                    "energy": h.energy,
                    "paper_energy": h.paper_energy,
                    "paper_kkt_residual": h.paper_kkt_residual,
                    "max_time_error": h.max_time_error,
                }
                for h in self.hypotheses
            ],
        }

    def explanation(self) -> str:
        """The comparison with the paper in words, with the numbers."""
        ratio = self.paper_energy / self.energy
        closest = min(self.hypotheses, key=lambda h: h.max_time_error)
        fmincon = [h for h in self.hypotheses if h.name.startswith(("fmincon-like", "interior"))]
        round_number = plan(PAPER_WAYPOINTS, [0.0, 2.0, 3.0, 6.0]).cost
        reached = max(float(np.abs(h.node_times - self.node_times).max()) for h in fmincon)
        return (
            f"Our optimum {np.round(self.node_times, 4).tolist()} s has snap energy "
            f"{self.energy:.2f} (objective {self.objective:.2f}, KKT residual "
            f"{self.kkt_residual:.1e}). The paper's {self.paper_node_times.tolist()} s give "
            f"{self.paper_energy:.2f} ({ratio:.2f} times ours) and are not stationary: "
            f"relative KKT residual {self.paper_kkt_residual:.2f}; even the round "
            f"allocation [0, 2, 3, 6] s gives less, {round_number:.2f}. No tested variant "
            f"reproduces them; the closest, '{closest.name}', misses by "
            f"{closest.max_time_error:.3f} s. fmincon-like runs (SLSQP from three starts "
            f"and an interior-point method, finite differences on an independent "
            f"absolute-time energy) all end within "
            f"{reached:.1e} s of our optimum, so ill-conditioning does not explain the "
            "difference either: the paper's run most likely stopped before convergence, "
            "or minimised something other than its Eq. 4."
        )


def _margins(trajectory, hoops, vehicle_radius) -> np.ndarray:
    return np.asarray(check_hoops(trajectory, hoops, vehicle_radius=vehicle_radius).margins)


def time_allocation(
    *, radius: float = HOOP_RADIUS, vehicle_radius: float = VEHICLE_RADIUS
) -> TimeAllocationResult:
    """Run the paper's time-allocation course; see the module notes.

    Parameters
    ----------
    radius : float, optional
        Hoop radius, metres (default 0.5).
    vehicle_radius : float, optional
        Vehicle radius for the margins, metres (default 0.1).

    Returns
    -------
    TimeAllocationResult
    """
    lo, hi = DURATION_BOUNDS
    ours = allocate_times(
        PAPER_WAYPOINTS, "snap", TIME_WEIGHT, lo, hi, total_duration=TOTAL_DURATION
    )
    paper = plan(PAPER_WAYPOINTS, PAPER_NODE_TIMES, "snap")
    paper_kkt, _ = kkt_residual(
        duration_gradient(paper),
        TIME_WEIGHT,
        _paper_durations(),
        lo,
        hi,
        float(PAPER_NODE_TIMES[-1]),
        "equal",
    )
    hoops = paper_hoops(radius)
    gate = plan_through_hoops(
        PAPER_WAYPOINTS[0],
        PAPER_WAYPOINTS[-1],
        hoops,
        order="snap",
        time_weight=TIME_WEIGHT,
        margin=GATE_MARGIN,
        vehicle_radius=vehicle_radius,
        min_duration=lo,
        max_duration=hi,
        total_duration=TOTAL_DURATION,
    )
    return TimeAllocationResult(
        node_times=ours.times,
        durations=ours.durations,
        energy=ours.energy,
        objective=ours.objective,
        kkt_residual=ours.kkt_residual,
        allocation=ours,
        paper_node_times=np.asarray(PAPER_NODE_TIMES),
        paper_energy=paper.cost,
        paper_objective=paper.cost + TIME_WEIGHT * PAPER_NODE_TIMES[-1],
        paper_kkt_residual=paper_kkt,
        hypotheses=_hypotheses(),
        hoops=hoops,
        vehicle_radius=float(vehicle_radius),
        paper_margins=_margins(paper.trajectory, hoops, vehicle_radius),
        optimum_margins=_margins(ours.trajectory, hoops, vehicle_radius),
        gate=gate,
    )
