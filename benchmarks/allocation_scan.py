"""Print how often ``allocate_times`` converges on seeded random courses held by their bounds.

Usage::

    python benchmarks/allocation_scan.py [--pressed N] [--free N]

Two families, each course drawn from ``numpy.random.default_rng(seed)``:

- *pressed*: 1-D random walks (unit normal steps) of 20-69 segments, ``K_tau = 1``, the
  optimum on the total: even seeds ``sum T = 1.2 M`` with ``0.5 <= T <= 2`` s, odd seeds
  ``sum T <= M`` with ``0.3 <= T <= 3`` s;
- *free*: 3-D random walks of 5-79 segments, the total free, ``K_tau`` one of 0.1, 1, 10,
  bounds ``[0.5, 1.5]`` s (even seeds) or ``[0.2, 5]`` s (odd seeds).

For each family it prints the number converged, the KKT residuals of the others and how
many of those lie below 1e-3, and the median time per allocation. A script, not a test.
"""

from __future__ import annotations

import argparse
import logging
import time

import numpy as np

from quadtraj.planning.allocation import allocate_times


def pressed_course(seed: int):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(20, 70))
    w = np.cumsum(rng.normal(size=(m + 1, 1)), axis=0)
    if seed % 2 == 0:
        return w, {"total_duration": 1.2 * m, "min_duration": 0.5, "max_duration": 2.0}
    return w, {"max_total_duration": 1.0 * m, "min_duration": 0.3, "max_duration": 3.0}


def free_course(seed: int):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(5, 80))
    w = np.cumsum(rng.normal(size=(m + 1, 3)), axis=0)
    lo, hi = (0.2, 5.0) if seed % 2 else (0.5, 1.5)
    weight = float(rng.choice([0.1, 1.0, 10.0]))
    return w, {"time_weight": weight, "min_duration": lo, "max_duration": hi}


def scan(name: str, course, count: int) -> None:
    if count == 0:
        return
    failed: list[tuple[int, float]] = []
    seconds = []
    for seed in range(count):
        w, kwargs = course(seed)
        kwargs.setdefault("time_weight", 1.0)
        start = time.perf_counter()
        res = allocate_times(w, **kwargs)
        seconds.append(time.perf_counter() - start)
        if res.status != "converged":
            failed.append((seed, res.kkt_residual))
        print(f"\r{name}: {seed + 1}/{count}", end="", flush=True)
    near = sum(r < 1e-3 for _, r in failed)
    print(
        f"\r{name}: {count - len(failed)}/{count} converged, median "
        f"{np.median(seconds) * 1e3:.2f} ms; not converged: {len(failed)} "
        f"({near} with KKT < 1e-3)"
    )
    for seed, r in failed:
        print(f"  seed {seed}: KKT residual {r:.2e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pressed", type=int, default=400, help="pressed courses (seeds 0..N-1)")
    parser.add_argument("--free", type=int, default=500, help="free-total courses (seeds 0..N-1)")
    args = parser.parse_args()
    logging.getLogger("quadtraj.planning.allocation").setLevel(logging.ERROR)  # counted here
    for flag, value in (("--pressed", args.pressed), ("--free", args.free)):
        if not 0 <= value <= 100_000:
            parser.error(f"{flag} must be in 0..100000, got {value}")
    scan("pressed on the total", pressed_course, args.pressed)
    scan("free total, bounded segments", free_course, args.free)


if __name__ == "__main__":
    main()
