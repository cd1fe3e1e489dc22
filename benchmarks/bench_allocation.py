"""Time ``allocate_times`` side by side with an fmincon-like baseline.

Usage::

    python benchmarks/bench_allocation.py [--sizes 10 100 1000] [--repeat N]
                                          [--baseline-budget SECONDS] [--json PATH]

The baseline is what a user without an analytic gradient would write (and what the
paper did with MATLAB's fmincon): scipy's SLSQP on the segment durations with
finite-difference gradients (2-point, scipy's default step), the bounds as bounds and
the total as a linear constraint, objective ``(E + w sum T) / J(T0)`` (scaled so its
``ftol=1e-10`` is a relative tolerance), up to 500 iterations. Both start from the
same durations and use the same planner for ``E``.

Cases (minimum snap, rest to rest):

- the paper's course (Section VI-B): 4 nodes, ``1 <= T_i <= 3`` s, ``sum T = 6`` s,
  ``K_tau = 1``, started at equal durations of 2 s;
- random 3-D walks of M segments (seeded): steps of uniformly random direction and
  length 0.5 .. 1.5 m, ``K_tau = 1``, ``0.2 <= T_i <= 5`` s, total free, started at
  the distance at 1 m/s (the RotorPy-style allocation, clipped to the bounds).
  RotorPy and minsnap-trajectories have no time optimiser to compare with: RotorPy's
  durations are that distance / speed rule and minsnap-trajectories takes times as input.

Times are medians over ``--repeat`` runs (one run for a baseline that takes longer than
``--baseline-budget`` seconds, which is then also its iteration cap: it stops early and
its objective shows it). Every point's KKT residual is our own
(:func:`quadtraj.planning.allocation.kkt_residual`). BLAS is pinned to one thread
(``OPENBLAS_NUM_THREADS=1`` unless set) because the solves are tiny: a threaded BLAS on
a shared machine costs more in spin-up than it gives.

This is a script, not a test: it prints a table and never asserts on a time.

Measured (load average 3.7 on 2 shared cores, one run,
``python benchmarks/bench_allocation.py --sizes 10 100 1000 --repeat 5 --baseline-budget 2``),
medians, ours / SLSQP-FD: paper course 0.78 / 4.9 ms (14 / 24 solves), M=10 1.25 / 144 ms
(39 / 781), M=100 13.3 / 2002 ms (88 / 6672, the baseline stopped at its budget), M=1000
160 / 2471 ms (110 / 2003, stopped); every one of ours converged (KKT <= 5.3e-8).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import platform
import time

import numpy as np
import scipy
from scipy.optimize import minimize

from quadtraj.planning.allocation import allocate_times, kkt_residual
from quadtraj.planning.plan import plan
from quadtraj.planning.sensitivity import duration_gradient

SEED = 20240607
PAPER_NODES = np.array(
    [[0.0426, -0.0743, -0.5], [1.3905, 1.2813, 0.25], [1.7822, 2.3309, 0.75], [3.4758, 3.4679, 0.0]]
)


def paper_case() -> dict:
    return {
        "name": "paper course",
        "waypoints": PAPER_NODES,
        "lo": 1.0,
        "hi": 3.0,
        "total": 6.0,
        "weight": 1.0,
        "x0": np.full(3, 2.0),
    }


def random_case(segments: int) -> dict:
    rng = np.random.default_rng([SEED, segments])
    step = rng.standard_normal((segments, 3))
    length = rng.uniform(0.5, 1.5, size=segments)
    step *= (length / np.linalg.norm(step, axis=1))[:, None]
    w = np.vstack([np.zeros(3), np.cumsum(step, axis=0)])
    return {
        "name": f"random walk M={segments}",
        "waypoints": w,
        "lo": 0.2,
        "hi": 5.0,
        "total": None,
        "weight": 1.0,
        "x0": np.clip(length, 0.2, 5.0),
    }


def ours(case: dict):
    return allocate_times(
        case["waypoints"],
        "snap",
        case["weight"],
        case["lo"],
        case["hi"],
        total_duration=case["total"],
        initial=case["x0"],
    )


def baseline(case: dict, max_seconds: float | None = None):
    """SLSQP with finite-difference gradients; returns (durations, objective, nfev, message)."""
    w, weight = case["waypoints"], case["weight"]
    x0 = case["x0"]

    def objective(t):
        return plan(w, np.r_[0.0, np.cumsum(t)], "snap").cost + weight * t.sum()

    scale = objective(x0)
    cons = []
    if case["total"] is not None:
        total = case["total"]
        cons = [{"type": "eq", "fun": lambda t: t.sum() - total, "jac": lambda t: np.ones_like(t)}]
    deadline = None if max_seconds is None else time.perf_counter() + max_seconds
    state = {"best": x0}

    def callback(xk):
        state["best"] = xk
        if deadline is not None and time.perf_counter() > deadline:
            raise StopIteration

    try:
        res = minimize(
            lambda t: objective(t) / scale,
            x0,
            method="SLSQP",
            bounds=[(case["lo"], case["hi"])] * x0.size,
            constraints=cons,
            options={"ftol": 1e-10, "maxiter": 500},
            callback=callback,
        )
        x, msg, nfev = res.x, str(res.message), int(res.nfev)
        if "StopIteration" in msg:  # scipy catches the callback's StopIteration itself
            msg = f"stopped at the {max_seconds:g} s budget after {res.nit} iterations"
    except StopIteration:
        x, msg, nfev = state["best"], f"stopped at the {max_seconds:g} s budget", -1
    return x, objective(x), nfev, msg


def our_kkt(case: dict, t: np.ndarray) -> float:
    res = plan(case["waypoints"], np.r_[0.0, np.cumsum(t)], "snap")
    kind = "none" if case["total"] is None else "equal"
    lo, hi = np.full(t.size, case["lo"]), np.full(t.size, case["hi"])
    return kkt_residual(duration_gradient(res), case["weight"], t, lo, hi, case["total"], kind)[0]


def timed(fn, repeat: int) -> tuple[float, object]:
    samples, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        samples.append(time.perf_counter() - t0)
    return float(np.median(samples)), out


def run(sizes, repeat: int, budget: float) -> list[dict]:
    rows = []
    for case in [paper_case(), *(random_case(m) for m in sizes)]:
        ours(case)  # warm-up (caches, imports)
        t_ours, r = timed(lambda case=case: ours(case), repeat)
        t0 = time.perf_counter()
        first = baseline(case, budget)
        t_first = time.perf_counter() - t0
        if t_first * repeat < budget:
            t_base, first = timed(lambda case=case: baseline(case, budget), repeat)
        else:
            t_base = t_first
        x, f_base, nfev, msg = first
        rows.append(
            {
                "case": case["name"],
                "segments": int(x.size),
                "ours_ms": 1e3 * t_ours,
                "baseline_ms": 1e3 * t_base,
                "ratio": t_base / t_ours,
                "ours_objective": r.objective,
                "baseline_objective": f_base,
                "ours_kkt": r.kkt_residual,
                "baseline_kkt": our_kkt(case, x),
                "ours_evaluations": r.evaluations,
                "baseline_evaluations": nfev,
                "baseline_message": msg,
                "ours_status": r.status,
            }
        )
    return rows


def print_table(rows: list[dict]) -> None:
    head = (
        f"{'case':22s} {'M':>5s} {'ours ms':>9s} {'SLSQP-FD ms':>12s} {'ratio':>8s} "
        f"{'ours J':>14s} {'SLSQP-FD J':>14s} {'rel. gap':>9s} {'ours KKT':>9s} "
        f"{'FD KKT':>9s} {'evals':>11s}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        gap = (r["baseline_objective"] - r["ours_objective"]) / abs(r["ours_objective"])
        print(
            f"{r['case']:22s} {r['segments']:5d} {r['ours_ms']:9.2f} {r['baseline_ms']:12.1f} "
            f"{r['ratio']:8.1f} {r['ours_objective']:14.8g} {r['baseline_objective']:14.8g} "
            f"{gap:9.1e} {r['ours_kkt']:9.1e} {r['baseline_kkt']:9.1e} "
            f"{r['ours_evaluations']:5d}/{r['baseline_evaluations']:<5d}"
        )
    for r in rows:
        if r["baseline_objective"] < r["ours_objective"]:
            print(f"NOTE: the baseline's objective is lower on {r['case']}")
        print(f"  {r['case']}: ours {r['ours_status']}; SLSQP-FD: {r['baseline_message']}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--baseline-budget", type=float, default=300.0)
    parser.add_argument("--json", type=str, default=None)
    args = parser.parse_args(argv)
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"{platform.machine()}, OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}"
    )
    rows = run(args.sizes, args.repeat, args.baseline_budget)
    print_table(rows)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
