"""Example 05: check a trajectory against a Crazyflie's limits, then make it flyable.
==================================================================================

Plans the paper's hoop-course nodes at one second per segment, checks the exact peaks of
speed, tilt, thrust and body rate against the Crazyflie 2.x limits (with a 2 m/s speed
cap), stretches it uniformly to the limits, and re-times the segments for minimum time.
Run: ``python examples/05_limits.py``.
"""

from __future__ import annotations

import numpy as np

import quadtraj

NODES = np.array(
    [[0.0426, -0.0743, -0.5], [1.3905, 1.2813, 0.25], [1.7822, 2.3309, 0.75], [3.4758, 3.4679, 0.0]]
)


def main() -> dict:
    limits = quadtraj.CRAZYFLIE_2_LIMITS.replace(max_speed=2.0)
    traj = quadtraj.plan(NODES, [0.0, 1.0, 2.0, 3.0]).trajectory
    report = quadtraj.check_limits(traj, limits)
    scaled = quadtraj.scale_to_limits(traj, limits)
    fastest = quadtraj.allocate_times(NODES, time_weight=None, limits=limits)
    return {
        "violated": list(report.violated),
        "speed_peak": report["speed"].peak,
        "speed_violations": report["speed"].violations.tolist(),
        "stretch": scaled.factor,
        "stretched_duration": scaled.trajectory.duration,
        "min_time_duration": fastest.total_time,
        "min_time_active": list(fastest.active),
        "min_time_ok": fastest.report.ok,
    }


if __name__ == "__main__":
    for key, value in main().items():
        print(f"{key:20} {value}")
