"""Print the planner's accuracy table of the README: worst relative error of the
normalised coefficients against the 120-digit reference of ``tests/planning/reference_qp.py``.

Usage::

    python benchmarks/accuracy_grid.py

Patterns as in ``tests/planning/test_planning_accuracy.py``: short pieces between long ones, long
between short and graded durations, each just inside the ratio; a ratio above the order's
limit (``MAX_DURATION_RATIO``) is printed as refused. Takes a few minutes (mpmath).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "planning"))

from test_planning_accuracy import patterns, relative_error

from quadtraj.planning.problem import MAX_DURATION_RATIO

RATIOS = (10, 100, 1e3, 1e4, 1e5)


def main() -> None:
    print("| order | " + " | ".join(f"ratio {q:g}" for q in RATIOS) + " |")
    print("|---" * (len(RATIOS) + 1) + "|")
    for r in range(3, 9):
        cells = []
        for q in RATIOS:
            if q > MAX_DURATION_RATIO[r]:
                cells.append("refused")
                continue
            worst = 0.0
            for durations in patterns(q * (1 - 1e-9)).values():
                waypoints = np.random.default_rng(r).normal(size=len(durations) + 1) * 3
                worst = max(worst, relative_error(r, durations, waypoints)[0])
            cells.append(f"{worst:.0e}")
        print(f"| {r} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
