"""Example 02: let the optimiser choose the segment times (the paper's Section IV).
================================================================================

Minimises ``energy + K_tau * total time`` over the durations with bounds on each one,
then checks the result against the paper's hoop at [1, 1, 0].
Run: ``python examples/02_time_allocation.py``.
"""

from __future__ import annotations

import numpy as np

import quadtraj


def main() -> dict:
    waypoints = np.array([[0.0, 0.0, 0.0], [1.2, 1.1, 0.1], [2.5, 1.5, 0.5], [3.5, 3.5, 0.0]])
    result = quadtraj.allocate_times(
        waypoints, "snap", time_weight=50.0, min_duration=0.5, max_duration=3.0
    )
    hoop = quadtraj.Hoop(
        center=np.array([1.2, 1.1, 0.1]), normal=np.array([1.0, 1.0, 0.0]), radius=0.5
    )
    check = quadtraj.check_hoops(result.trajectory, [hoop])
    return {
        "node_times": result.times.tolist(),
        "objective": result.objective,
        "kkt_residual": result.kkt_residual,
        "status": result.status,
        "passes_hoop": bool(check.passed),
    }


if __name__ == "__main__":
    for key, value in main().items():
        print(f"{key}: {value}")
