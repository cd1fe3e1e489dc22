"""Time ``PiecewisePolynomial.__call__`` side by side with scipy's ``PPoly`` on the same data.

Usage::

    python benchmarks/bench_evaluate.py [--pieces 1000] [--samples 1000000] [--repeat 7]

A minimum-snap trajectory of ``--pieces`` pieces in 3-D (random walk, seeded) is evaluated
at ``--samples`` times, sorted and shuffled, for the value and the first and fourth
derivatives; scipy evaluates the same coefficients through ``to_ppoly`` (one PPoly per axis
is what scipy's API allows for a 3-D trajectory: ``PPoly`` with a trailing axis of 3). The
values are compared before timing. Medians of ``--repeat`` runs; ratio = scipy / ours.
This is a script, not a test: it prints a table and never asserts on a time.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import quadtraj


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pieces", type=int, default=1000)
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    M = args.pieces
    waypoints = np.cumsum(rng.normal(size=(M + 1, 3)), axis=0)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, M))])
    traj = quadtraj.plan(waypoints, times).trajectory
    ppoly = traj.to_ppoly()
    sorted_t = np.linspace(times[0], times[-1], args.samples)
    shuffled = rng.permutation(sorted_t)
    print(f"{M} pieces, {args.samples} times, medians of {args.repeat}")
    print(f"{'times':>9} {'derivative':>10} {'quadtraj':>11} {'scipy PPoly':>12} {'ratio':>7}")
    for label, t in (("sorted", sorted_t), ("shuffled", shuffled)):
        for k in (0, 1, 4):
            ours = traj(t, k)
            theirs = ppoly(t, nu=k)
            scale = np.abs(theirs).max()
            assert np.abs(ours - theirs).max() <= 1e-9 * scale, "values differ"
            a = median_time(lambda t=t, k=k: traj(t, k), args.repeat)
            b = median_time(lambda t=t, k=k: ppoly(t, nu=k), args.repeat)
            print(f"{label:>9} {k:>10} {a * 1e3:>9.2f}ms {b * 1e3:>10.2f}ms {b / a:>7.2f}")


if __name__ == "__main__":
    main()
