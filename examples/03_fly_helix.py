"""Example 03: fly the course helix with the paper's PD controller and a geometric one.
====================================================================================

Run: ``python examples/03_fly_helix.py``. Prints the largest tracking error per axis.
"""

from __future__ import annotations

import quadtraj


def main() -> dict:
    helix = quadtraj.HelixReference()
    out = {}
    for name, controller, vehicle in (
        ("pd (paper, eqs. 5-8)", quadtraj.PDController(), quadtraj.PAPER_VEHICLE),
        ("geometric SE(3)", quadtraj.GeometricController(), quadtraj.PAPER_VEHICLE),
    ):
        result = quadtraj.simulate(controller, helix, vehicle, control_rate=500.0)
        out[name] = result.metrics.max_error_m.tolist()
    return out


if __name__ == "__main__":
    for name, err in main().items():
        print(f"{name}: max |error| x, y, z = " + ", ".join(f"{e:.3g} m" for e in err))
