"""The paper's time-allocation course (its Sections IV and VI-B), reproduced and explained.

Four hand-picked nodes (x, y, z: :data:`PAPER_WAYPOINTS`), minimum snap, ``t_0 = 0``, ``t_f = 6`` s,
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

The course (nodes, hoops, bounds) is :mod:`quadtraj.experiments.hoop_course`, the
hypotheses :mod:`quadtraj.experiments.time_hypotheses`; their names stay importable
from here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..planning.allocation import AllocationResult, allocate_times
from ..planning.gates import GatePlan, plan_through_hoops
from ..planning.hoops import Hoop, check_hoops
from ..planning.plan import plan
from .hoop_course import (
    DURATION_BOUNDS,
    GATE_MARGIN,
    HOOP_RADIUS,
    PAPER_NODE_TIMES,
    PAPER_WAYPOINTS,
    TIME_WEIGHT,
    TOTAL_DURATION,
    VEHICLE_RADIUS,
    paper_hoops,
)
from .time_hypotheses import Hypothesis, hypotheses, paper_times_kkt

__all__ = ["TimeAllocationResult", "time_allocation"]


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
    paper_kkt = paper_times_kkt(paper)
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
        hypotheses=hypotheses(),
        hoops=hoops,
        vehicle_radius=float(vehicle_radius),
        paper_margins=_margins(paper.trajectory, hoops, vehicle_radius),
        optimum_margins=_margins(ours.trajectory, hoops, vehicle_radius),
        gate=gate,
    )
