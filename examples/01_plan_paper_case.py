"""Example 01: the paper's first case (Eqs. 9-10), minimum jerk against minimum snap.
==================================================================================

Run: ``python examples/01_plan_paper_case.py [--out DIR]``. Prints the costs and,
when matplotlib is installed, writes ``DIR/01_paper_case.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import quadtraj


def main(out: Path | None = None) -> dict:
    nodes = np.array([0.0, 2.0, 3.0, 1.0])
    waypoints = np.tile(nodes[:, None], 4)  # x, y, z and heading share the nodes
    times = [0.0, 1.0, 3.0, 5.0]
    results = {name: quadtraj.plan(waypoints, times, order=name) for name in ("jerk", "snap")}
    summary = {name: {"cost": r.cost, "residual": r.residual} for name, r in results.items()}
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out.mkdir(parents=True, exist_ok=True)
        t = np.linspace(0.0, 5.0, 501)
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for name, r in results.items():
            ax.plot(t, r.trajectory(t)[:, 0], label=f"minimum {name}")
        ax.plot(times, nodes, "ko", label="nodes")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("x [units]")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "01_paper_case.png", dpi=120)
        plt.close(fig)
    return summary


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    for name, row in main(args.out).items():
        print(f"minimum {name}: cost {row['cost']:.6g}, residual {row['residual']:.2e}")
