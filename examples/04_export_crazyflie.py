"""Example 04: plan a minimum-snap trajectory and write what a Crazyflie flies.
============================================================================

Writes the uav_trajectories CSV layout and cflib's raw poly4d bytes into a folder.
Run: ``python examples/04_export_crazyflie.py [OUT_DIR]`` (default: a new temporary
folder, so that nothing is written into the repository).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import quadtraj


def main(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    waypoints = np.array([[0.0, 0.0, 1.0], [1.0, 0.5, 1.2], [1.5, 1.5, 1.0], [0.0, 1.0, 1.0]])
    traj = quadtraj.plan(waypoints, [0.0, 2.0, 4.0, 6.0], "snap").trajectory
    paths = [out / "trajectory.csv", out / "trajectory.poly4d"]
    quadtraj.export_trajectory(traj, paths[0], "crazyflie-csv")
    quadtraj.export_trajectory(traj, paths[1], "poly4d")
    return paths


if __name__ == "__main__":
    folder = sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="quadtraj-crazyflie-")
    for path in main(Path(folder)):
        print(f"wrote {path} ({path.stat().st_size} bytes)")
