"""Time ``quadtraj.monte_carlo`` by where its chunks run: here, a process pool, dask.

Usage::

    python benchmarks/bench_monte_carlo.py [--flights 2000] [--repeat 3] [--workers 2]

Case: the course helix, 12 s at 500 Hz, the paper's PD controller and vehicle, starts
scattered by 5 cm, 5 cm/s and 0.02 rad and the mass by 10 % (log-normal), seed 2024,
metrics only. Rows:

- ``here, one chunk``: every flight in one compiled batch over all cores (the
  reference);
- ``here, chunks of K``: the same flights cut into chunks flown one after the other
  (what a progress bar costs);
- ``process pool``: a ``ProcessPoolExecutor`` with ``--workers`` processes (spawned,
  started and warmed before timing), one thread each;
- ``dask``: a ``dask.distributed`` LocalCluster with ``--workers`` single-threaded
  worker processes (started before timing; skipped with the reason without the dask
  extra).

Every row's per-flight metrics are compared with the reference row (``same`` is
bit-for-bit equality). Times are medians over repeats, wall clock. A script, not a
test: it prints a table and never asserts on a time.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import logging
import multiprocessing
import os
import statistics
import time

import numpy as np

from quadtraj.control.pd import PDController
from quadtraj.references import HelixReference
from quadtraj.sim import monte_carlo
from quadtraj.vehicle.params import PAPER_VEHICLE

PERTURB = {"position_std": 0.05, "velocity_std": 0.05, "attitude_std": 0.02, "mass_scale_std": 0.1}
FIELDS = ("status", "rms_error_m", "max_error_m", "saturation_count", "final_state")


def _study(n: int, **kw):
    return monte_carlo(
        HelixReference(),
        PDController(),
        PAPER_VEHICLE,
        n,
        perturb=PERTURB,
        seed=2024,
        control_rate=500.0,
        duration=12.0,
        **kw,
    )


def _time(n: int, repeat: int, **kw):
    times, res = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = _study(n, **kw)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), res


def _rows(args):
    n, r = args.flights, args.repeat
    yield "here, one chunk", *_time(n, r, chunk_size=n)
    for k in (1000, 100):
        if k < n:
            yield f"here, chunks of {k}", *_time(n, r, chunk_size=k)
    chunk = max(1, n // (4 * args.workers))
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(args.workers, mp_context=ctx) as pool:
        _study(2 * args.workers, executor=pool, chunk_size=1)  # start and warm the workers
        yield (
            f"process pool x{args.workers}, chunks of {chunk}",
            *_time(n, r, executor=pool, chunk_size=chunk),
        )
    try:
        import distributed
    except ImportError:
        print("dask: skipped (needs the dask extra: pip install 'quadtraj[dask]')")
        return
    with (
        distributed.LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        ex = client.get_executor()
        _study(2 * args.workers, executor=ex, chunk_size=1)
        yield (
            f"dask x{args.workers}, chunks of {chunk}",
            *_time(n, r, executor=ex, chunk_size=chunk),
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--flights", type=int, default=2000)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    print(
        f"{args.flights} helix flights (12 s at 500 Hz, PD), {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}, medians of {args.repeat}"
    )
    print(f"{'where':<34} {'total s':>9} {'ms/flight':>10} {'ratio':>7}  same")
    base = base_res = None
    for name, t, res in _rows(args):
        if base is None:
            base, base_res = t, res
        same = all(np.array_equal(getattr(res, f), getattr(base_res, f)) for f in FIELDS)
        print(f"{name:<34} {t:>9.2f} {1e3 * t / args.flights:>10.2f} {t / base:>7.2f}  {same}")


if __name__ == "__main__":
    main()
