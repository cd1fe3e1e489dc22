"""The paper's hoop course (its Sections IV and VI-B): nodes, times, hoops, bounds.

Four hand-picked nodes (x, y, z), minimum snap, ``t_0 = 0``, ``t_f = 6`` s,
``1 <= tau_i <= 3`` s, ``K_tau = 1`` and two hoops centred at ``[1, 1, 0]`` and
``[3, 3, 0.5]``; the paper's fmincon returned the node times :data:`PAPER_NODE_TIMES`.

Hoop geometry (the paper gives only the centres): radius 0.5 m, the smallest round size
through which the paper's own trajectory passes with room for a vehicle (it crosses the
second hoop's plane 0.354 m from the centre); each normal is the direction of travel
of the paper's trajectory where it comes closest to the centre
(:func:`derive_hoop_normals`), frozen to three decimals in :data:`HOOP_NORMALS` so the
course does not depend on any solution. Margins are reported for a vehicle of radius
0.1 m (a 92 mm Crazyflie-class frame with propellers is about 0.07 m).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

from ..planning.hoops import Hoop
from ..planning.plan import plan

__all__: list[str] = []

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
"""The course's total time ``t_f - t_0``, seconds."""
DURATION_BOUNDS = (1.0, 3.0)
"""Bounds ``(min, max)`` on every segment's duration, seconds."""
TIME_WEIGHT = 1.0
"""The weight ``K_tau`` of the total time in ``energy + K_tau * t_f``, energy per second."""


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


def paper_durations() -> np.ndarray:
    """The segment durations of the paper's node times, seconds, shape (3,)."""
    return np.diff(np.asarray(PAPER_NODE_TIMES))
