"""Where ``quadtraj.plan`` spends its time, per step of the solver.

Usage::

    python benchmarks/profile_plan.py [--segments 3 100000 1000000] [--calls 2000]

For each size it prints the wall time split into validation (building the
:class:`~quadtraj.planning.MinimumDerivativeProblem`) and the solve, a cProfile table of
the functions with the most own time, and, when ``line_profiler`` is installed, the
time per line of the solver's functions. Size 3 is the paper's case (4 nodes, 4 axes),
called ``--calls`` times to expose the per-call overhead; larger sizes are the random
3-D walks of ``bench_plan.py``. A diagnostic script, not a test.
"""

from __future__ import annotations

import argparse
import cProfile
import importlib
import inspect
import io
import pstats
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_plan import PAPER_TIMES, paper_batch, paper_case, random_walk
from quadtraj import polynomial
from quadtraj.planning import MinimumDerivativeProblem, plan, plan_batch, solve
from quadtraj.planning import problem as problem_module
from quadtraj.planning import solver as solver_module


def split(waypoints, times, calls: int) -> None:
    """Median time of validation and of the solve, over ``calls`` repeats."""
    build, run, whole = [], [], []
    for _ in range(calls):
        t0 = time.perf_counter()
        problem = MinimumDerivativeProblem(waypoints, times, "snap")
        t1 = time.perf_counter()
        solve(problem)
        t2 = time.perf_counter()
        plan(waypoints, times)
        t3 = time.perf_counter()
        build.append(t1 - t0)
        run.append(t2 - t1)
        whole.append(t3 - t2)
    med = [float(np.median(x)) * 1e3 for x in (build, run, whole)]
    print(
        f"problem (validation) {med[0]:.4g} ms, solve {med[1]:.4g} ms, plan {med[2]:.4g} ms "
        f"(medians of {calls})"
    )


def cprofile(waypoints, times, calls: int, top: int = 18) -> None:
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(calls):
        plan(waypoints, times)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    text = out.getvalue()
    print(text[text.index("   ncalls") :].rstrip() if "   ncalls" in text else text)


def line_profile(waypoints, times, calls: int, entry=plan) -> None:
    try:
        from line_profiler import LineProfiler
    except ImportError:
        print("(line_profiler not installed: no per-line times)")
        return
    lp = LineProfiler()
    modules = [solver_module, problem_module]
    try:  # the block-tridiagonal kernel, in the versions of the solver that have one
        modules.append(importlib.import_module("quadtraj.planning.blocktridiag"))
    except ImportError:
        pass
    for module in modules:  # every function the modules define
        for fn in vars(module).values():
            if inspect.isfunction(fn) and fn.__module__ == module.__name__:
                lp.add_function(fn)
    lp.add_function(problem_module.MinimumDerivativeProblem.__init__)
    lp.add_function(problem_module.MinimumDerivativeProblem._check_durations)
    lp.add_function(polynomial.PiecewisePolynomial._init)
    wrapped = lp(entry)
    for _ in range(calls):
        wrapped(waypoints, times)
    out = io.StringIO()
    try:
        lp.print_stats(stream=out, output_unit=1e-6, stripzeros=True)
    except Exception as exc:  # the source changed under the profiler: print raw line times
        out = io.StringIO()
        print(f"(source unreadable: {exc}; line numbers and microseconds only)", file=out)
        for (filename, _, name), lines in lp.get_stats().timings.items():
            if lines:
                print(f"{Path(filename).name}:{name}", file=out)
                for lineno, hits, total in lines:
                    print(
                        f"  line {lineno}: {hits} hits, {total * lp.get_stats().unit * 1e6:.0f} us",
                        file=out,
                    )
    print(out.getvalue())


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--segments", type=int, nargs="+", default=[3, 100_000, 1_000_000])
    parser.add_argument("--calls", type=int, default=2000, help="calls for the paper's case")
    parser.add_argument("--no-lines", action="store_true", help="skip the per-line profile")
    parser.add_argument(
        "--batch",
        type=int,
        default=0,
        help="also profile plan_batch on this many paper-size problems",
    )
    args = parser.parse_args(argv)
    for m in args.segments:
        waypoints, times = paper_case() if m == 3 else random_walk(m)
        calls = args.calls if m <= 10 else max(3, min(args.calls, int(3e5 // m)))
        print(f"# {m} segments, {waypoints.shape[1]} axes, {calls} calls\n")
        plan(waypoints, times)  # warm the caches
        split(waypoints, times, calls)
        print()
        cprofile(waypoints, times, calls)
        print()
        if not args.no_lines:
            line_profile(waypoints, times, calls)
    if args.batch:
        profile_batch(args.batch, not args.no_lines)


def profile_batch(size: int, lines: bool) -> None:
    waypoints = paper_batch(size)
    print(f"# plan_batch, {size} paper-size problems (4 nodes, 3 axes), 5 calls\n")
    run = lambda w, t: plan_batch(w, t)  # noqa: E731
    run(waypoints, PAPER_TIMES)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(5):
        run(waypoints, PAPER_TIMES)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(18)
    text = out.getvalue()
    print(text[text.index("   ncalls") :].rstrip() if "   ncalls" in text else text)
    print()
    if lines:
        line_profile(waypoints, PAPER_TIMES, 5, entry=plan_batch)


if __name__ == "__main__":
    main()
