"""Time ``quadtraj.plan`` side by side with other minimum-snap planners.

Usage::

    python benchmarks/bench_plan.py [--sizes 10 100 ...] [--repeat N] [--quick]
                                    [--budget SECONDS] [--no-memory]

Needs the ``bench`` extra (``pip install -e '.[plot,bench]'``): minsnap-trajectories,
RotorPy and spline-trajectory; a peer that does not import is skipped with its reason.

Cases, all minimum snap (r = 4, septic pieces), rest to rest (velocity, acceleration and
jerk zero at both ends), the same node times for every planner:

- the paper's case: 4 nodes at times [0, 1, 3, 5] s, 4 axes (x, y, z, heading), every
  axis through [0, 2, 3, 1] (Eqs. 9-10 of the paper);
- random 3-D walks of M segments (seeded): steps of uniformly random direction and
  length 0.5 .. 1.5 m, node times the cumulative distance at 1 m/s (which is RotorPy's
  own time allocation with ``v_avg=1``, so it solves the same problem);
- ``plan_batch`` on 10^4 paper-size problems (waypoints (10000, 4, 3), times [0, 1, 3, 5]).

Before timing, every peer's positions (dense samples) and snap cost are compared with
ours on a small case. Times are medians of several repeats (the garbage collector off
while timing, as in ``timeit``), taken round robin over the planners so that a slow
phase of a shared machine hits them alike; each repeat of a fast call loops it for at
least 20 ms.
A peer is skipped at a size where one run is estimated (from its scaling between its two
previous sizes, exponent at least 1) to take longer than ``--budget`` seconds; where the
estimate is within a factor 10 of the budget, the first run goes to a subprocess that is
stopped at the budget (the estimate from small sizes can be far too low). Peak
memory is the peak resident set size (VmHWM) of a fresh subprocess that makes
the problem and solves it once, so it includes C and C++ allocations; the increment over
the resident size just before the call is printed too.

This is a script, not a test: it prints tables and never asserts on a time.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path


def _threads_from_argv(argv: list[str]) -> None:
    """``--threads N`` caps the BLAS thread pools; it must act before numpy is imported."""
    if "--threads" in argv:
        value = argv[argv.index("--threads") + 1]
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[var] = value  # inherited by the memory subprocesses


_threads_from_argv(sys.argv)

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _peers import PEERS, ours_batch, version_of  # noqa: E402
from quadtraj import plan  # noqa: E402

DEFAULT_SIZES = (10, 100, 1_000, 10_000, 100_000, 1_000_000)
PAPER_TIMES = np.array([0.0, 1.0, 3.0, 5.0])
SEED = 20240607
BATCH = 10_000
MIN_SAMPLE_SECONDS = 0.02  # each repeat of a fast call loops it at least this long
CELL_BUDGET_FACTOR = 0.5  # all repeats of one cell together take at most this x budget


# ------------------------------------------------------------------------- problems
def paper_case() -> tuple[np.ndarray, np.ndarray]:
    """The paper's first case: 4 nodes, 4 axes all through [0, 2, 3, 1], times [0, 1, 3, 5]."""
    nodes = np.array([0.0, 2.0, 3.0, 1.0])
    return np.tile(nodes[:, None], (1, 4)), PAPER_TIMES.copy()


def random_walk(segments: int, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """A 3-D random walk of ``segments`` steps, 0.5 .. 1.5 m long, flown at 1 m/s."""
    rng = np.random.default_rng([seed, segments])
    step = rng.standard_normal((segments, 3))
    length = rng.uniform(0.5, 1.5, size=segments)
    step *= (length / np.linalg.norm(step, axis=1))[:, None]
    waypoints = np.vstack([np.zeros(3), np.cumsum(step, axis=0)])
    times = np.concatenate([[0.0], np.cumsum(length)])
    return waypoints, times


def make_case(case: str, segments: int):
    return paper_case() if case == "paper" else random_walk(segments)


def paper_batch(size: int = BATCH, seed: int = SEED) -> np.ndarray:
    """``size`` random paper-size problems (4 nodes, 3 axes), shape (size, 4, 3)."""
    return np.random.default_rng([seed, 7]).uniform(-3.0, 3.0, size=(size, 4, 3))


# -------------------------------------------------------------------------- timing
def measure_group(calls: dict, repeat: int, budget: float) -> dict:
    """Median seconds per call of each ``fn(arg)`` in ``calls`` ({name: (fn, arg)}).

    After one warm-up call each, the repeats go round robin over the planners, so a
    slow phase of a noisy machine hits them alike. A call that raises is reported as
    ``{"skip": ...}``.
    """
    gc.collect()
    enabled = gc.isenabled()
    gc.disable()
    out, plan_ = {}, {}
    try:
        for name, (fn, arg) in calls.items():
            t0 = time.perf_counter()
            try:
                fn(arg)
            except Exception as exc:
                out[name] = {"skip": f"failed: {type(exc).__name__}: {exc}"}
                continue
            first = time.perf_counter() - t0
            number = max(1, math.ceil(MIN_SAMPLE_SECONDS / max(first, 1e-9)))
            reps = min(repeat, int(CELL_BUDGET_FACTOR * budget // (first * number)))
            if reps < 1:
                out[name] = {"median": first, "samples": 1, "number": 1, "warm": False}
            else:
                plan_[name] = (fn, arg, number, reps, [])
        for rep in range(max((p[3] for p in plan_.values()), default=0)):
            for fn, arg, number, reps, samples in plan_.values():
                if rep < reps:
                    t0 = time.perf_counter()
                    for _ in range(number):
                        fn(arg)
                    samples.append((time.perf_counter() - t0) / number)
    finally:
        if enabled:
            gc.enable()
    for name, (_, _, number, reps, samples) in plan_.items():
        out[name] = {
            "median": float(np.median(samples)),
            "samples": reps,
            "number": number,
            "warm": True,
        }
    return out


def measure(fn, arg, repeat: int, budget: float) -> dict:
    """Median seconds per call of ``fn(arg)`` after one warm-up call."""
    return measure_group({"call": (fn, arg)}, repeat, budget)["call"]


def estimate(history: list[tuple[int, float]], segments: int) -> float | None:
    """Seconds for one run at ``segments``, extrapolated from the two previous sizes."""
    if not history:
        return None
    m1, t1 = history[-1]
    k = 1.0
    if len(history) >= 2:
        m0, t0 = history[-2]
        k = max(1.0, math.log(t1 / t0) / math.log(m1 / m0))
    return t1 * (segments / m1) ** k


def fit_exponent(points: list[tuple[int, float]]) -> float | None:
    """Least-squares slope of log(time) against log(segments)."""
    if len(points) < 2:
        return None
    m, t = np.log(np.array(points, dtype=float)).T
    return float(np.polyfit(m, t, 1)[0])


# -------------------------------------------------------------------------- memory
def _status_mb(field: str) -> float:
    """A size field of /proc/self/status (VmRSS now, VmHWM peak), in MB.

    VmHWM, not ``getrusage``: Linux carries ``ru_maxrss`` over ``exec`` from the forked
    copy of the parent, so a child's ``ru_maxrss`` is at least the parent's size.
    """
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")  # pragma: no cover - not Linux


def child(peer_index: int, case: str, segments: int) -> None:
    """Subprocess body: solve once and print seconds and memory as JSON."""
    if peer_index < 0:
        waypoints = paper_batch()
        prepared, solve = (waypoints, PAPER_TIMES), lambda a: ours_batch(*a)
    else:
        peer = PEERS()[peer_index]
        waypoints, times = make_case(case, segments)
        prepared, solve = peer.prepare(waypoints, times), peer.solve
    gc.collect()
    before, peak_before = _status_mb("VmRSS"), _status_mb("VmHWM")
    t0 = time.perf_counter()
    solve(prepared)
    seconds = time.perf_counter() - t0
    peak = _status_mb("VmHWM")
    print(
        json.dumps(
            {
                "seconds": seconds,
                "peak_mb": peak,
                "before_mb": before,
                "peak_before_mb": peak_before,
            }
        )
    )


def memory_run(peer_index: int, case: str, segments: int, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--child", str(peer_index), case, str(segments)]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return {"error": f"stopped after {timeout:.0f} s", "timeout": True}
    if out.returncode != 0:
        tail = (out.stderr.strip().splitlines() or ["?"])[-1]
        return {"error": f"failed: {tail[:120]}"}
    return json.loads(out.stdout.strip().splitlines()[-1])


# --------------------------------------------------------------------------- checks
def check_same_problem(peers) -> None:
    """Print each peer's largest position and relative cost difference from ours."""
    print(
        "## Same problem? Largest |position difference| (m) on 2001 samples "
        "and relative cost difference, peer vs quadtraj"
    )
    for label, (waypoints, times) in (
        ("paper case, 4 axes", paper_case()),
        ("random walk, 6 segments", random_walk(6)),
    ):
        ours = peers[0]
        ref = ours.solve(ours.prepare(waypoints, times))
        t = np.linspace(times[0], times[-1], 2001)
        p_ref, c_ref = ours.sample(ref, t), ours.cost(ref)
        print(f"- {label}: quadtraj cost {c_ref:.12g}")
        for peer in peers[1:]:
            if peer.reason:
                continue
            try:
                res = peer.solve(peer.prepare(waypoints, times))
                dp = np.abs(np.asarray(peer.sample(res, t)) - p_ref).max()
                dc = abs(peer.cost(res) - c_ref) / c_ref
                print(f"  - {peer.name}: max |dp| = {dp:.2e}, cost rel. diff = {dc:.2e}")
            except Exception as exc:
                print(f"  - {peer.name}: failed ({type(exc).__name__}: {exc})")
    print()


# ---------------------------------------------------------------------------- runs
def run_sizes(peers, sizes, repeat, budget, memory) -> dict:
    """Time every peer on the paper's case and the random walks; returns the records."""
    records: dict = {}
    history: dict[str, list] = {p.name: [] for p in peers}
    for case, segments in [("paper", 3)] + [("walk", m) for m in sizes]:
        key = "paper" if case == "paper" else segments
        row = records[key] = {}
        waypoints, times = make_case(case, segments)
        calls = {}
        for index, peer in enumerate(peers):
            if peer.reason:
                row[peer.name] = {"skip": "not importable"}
                continue
            est = None if case == "paper" else estimate(history[peer.name], segments)
            if est is not None and est > budget:
                row[peer.name] = {"skip": f"skipped (est. {est:.3g} s)"}
                continue
            rec = probe_run(index, case, segments, est, budget, memory)
            if "error" in rec:
                note = f"; est. {est:.3g} s" if est is not None else ""
                row[peer.name] = {"skip": f"skipped ({rec['error']}{note})"}
                if rec.get("timeout"):  # a lower bound for the later sizes' estimates
                    history[peer.name].append((segments, budget))
                continue
            row[peer.name] = rec
            if rec.get("seconds", 0.0) > CELL_BUDGET_FACTOR * budget:  # too slow to repeat
                rec.update(median=rec["seconds"], samples=1, number=1, warm=False)
                continue
            try:
                calls[peer.name] = (peer.solve, peer.prepare(waypoints, times))
            except Exception as exc:
                row[peer.name] = {"skip": f"failed: {type(exc).__name__}: {exc}"}
        for name, timed in measure_group(calls, repeat, budget).items():
            row[name] = {**row[name], **timed} if "skip" not in timed else timed
        for peer in peers:
            rec = row[peer.name]
            if "median" in rec:
                if case != "paper":
                    history[peer.name].append((segments, rec["median"]))
                print(
                    f"  {key!s:>8} {peer.name:<22} {fmt_time(rec['median'])}"
                    f" (median of {rec['samples']} x {rec['number']})",
                    flush=True,
                )
        del waypoints, times, calls
        gc.collect()
    return records


def probe_run(index, case, segments, est, budget, memory) -> dict:
    """One run in a subprocess with a timeout of ``budget``, for its memory, or when the
    estimate is within a factor 10 of the budget: a slow run is stopped, not waited for."""
    risky = est is not None and est > budget / 10
    if case == "paper" or not (memory or risky):
        return {}
    rec = memory_run(index, case, segments, timeout=budget)
    if not memory and "error" not in rec:
        rec = {"seconds": rec["seconds"]}
    return rec


def run_batch(peers, repeat, budget, memory) -> dict:
    """``plan_batch`` on 10^4 paper-size problems, against a loop of single calls."""
    waypoints = paper_batch()
    out = {"batch": measure(lambda a: ours_batch(*a), (waypoints, PAPER_TIMES), repeat, budget)}
    if memory:
        out["batch"].update(memory_run(-1, "batch", BATCH, timeout=budget))
    batch = ours_batch(waypoints, PAPER_TIMES)
    ours = peers[0]
    sub = 1000  # loops are timed on the first 1000 problems and scaled to 10^4
    single = [ours.solve(ours.prepare(w, PAPER_TIMES)) for w in waypoints[:sub:97]]
    out["agree"] = max(
        float(np.abs(s.trajectory.coefficients - batch.coefficients[97 * i]).max())
        for i, s in enumerate(single)
    )
    for peer in (peers[0], peers[-1]):
        if peer.reason:
            continue
        prepared = [peer.prepare(w, PAPER_TIMES) for w in waypoints[:sub]]
        rec = measure(lambda ps, solve=peer.solve: [solve(p) for p in ps], prepared, repeat, budget)
        rec["median"] *= BATCH / sub
        out[peer.name] = rec
    return out


def run_lanes(repeat, budget) -> dict:
    """``plan`` with and without the AVX2 node lanes (what a processor without AVX2 runs),
    round robin in one run: {case: (wide seconds, portable seconds)}; empty where the
    processor has no AVX2."""
    from quadtraj import _core

    if not _core.set_wide_nodes(True):
        return {}
    out = {}
    try:
        for case, segments in (("paper", 3), ("walk", 1000)):
            arg = make_case(case, segments)

            def wide(a):
                _core.set_wide_nodes(True)
                return plan(*a)

            def portable(a):
                _core.set_wide_nodes(False)
                return plan(*a)

            got = measure_group({"wide": (wide, arg), "portable": (portable, arg)}, repeat, budget)
            key = "paper" if case == "paper" else segments
            out[key] = (got["wide"]["median"], got["portable"]["median"])
    finally:
        _core.set_wide_nodes(True)
    return out


# ---------------------------------------------------------------------------- print
def fmt_time(seconds: float | None) -> str:
    if seconds is None or not np.isfinite(seconds):
        return "-"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds * 1e9:.3g} ns"


def cell(rec: dict, key: str = "median") -> str:
    return rec.get("skip", "-") if key not in rec else fmt_time(rec[key])


def source_info() -> str:
    """Where the timed quadtraj comes from, with its git commit and whether src/ is modified."""
    import quadtraj

    root = Path(quadtraj.__file__).resolve().parents[2]
    try:
        git = ["git", "-C", str(root)]
        head = subprocess.run(
            [*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            [*git, "status", "--porcelain", "--", "src"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        note = root / "SNAPSHOT"  # a `git archive` copy may say what it is
        what = note.read_text().strip() if note.is_file() else "not a git checkout"
        return f"quadtraj from {root} ({what})"
    return f"quadtraj from {root} at {head}" + (
        " with uncommitted changes in src/" if dirty else ""
    )


def machine_info() -> str:
    import scipy

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    threads = os.environ.get("OPENBLAS_NUM_THREADS", "default")
    return (
        f"{cpu}, {os.cpu_count()} CPUs, BLAS threads {threads}, "
        f"Python {platform.python_version()}, "
        f"numpy {np.__version__}, scipy {scipy.__version__}, "
        + ", ".join(
            f"{d} {version_of(d)}"
            for d in ("quadtraj", "minsnap-trajectories", "rotorpy", "spline-trajectory")
        )
    )


def print_tables(peers, records, batch, command) -> None:
    names = [p.name for p in peers]
    print("## Time per call (median); ratio = peer / quadtraj (> 1: quadtraj faster)\n")
    print(f"Command: `{command}`  ")
    print(f"Machine: {machine_info()}  ")
    print(f"Source: {source_info()}\n")
    head = "| segments | " + " | ".join([names[0]] + [f"{n} | ratio" for n in names[1:]]) + " |"
    print(head)
    print("|" + "---|" * (1 + 1 + 2 * (len(names) - 1)))
    for key, row in records.items():
        ours = row[names[0]].get("median")
        cells = [cell(row[names[0]])]
        for n in names[1:]:
            rec = row[n]
            ratio = f"{rec['median'] / ours:.3g}" if "median" in rec and ours else "-"
            cells += [cell(rec), ratio]
        label = "paper (3, 4 axes)" if key == "paper" else f"{key:,}"
        print(f"| {label} | " + " | ".join(cells) + " |")
    print()
    if any("peak_mb" in r for row in records.values() for r in row.values()):
        print("## Peak memory: max RSS of a fresh process (MB), and its increase during the call\n")
        print("| segments | " + " | ".join(names) + " |")
        print("|" + "---|" * (1 + len(names)))
        for key, row in records.items():
            if key == "paper":
                continue
            cells = []
            for n in names:
                r = row[n]
                cells.append(
                    f"{r['peak_mb']:.0f} (+{max(0.0, r['peak_mb'] - r['before_mb']):.0f})"
                    if "peak_mb" in r
                    else r.get("skip", "-")
                )
            print(f"| {key:,} | " + " | ".join(cells) + " |")
        print()
    print("## Scaling exponent of the time in the number of segments (log-log least squares)\n")
    for n in names:
        pts = [
            (k, row[n]["median"])
            for k, row in records.items()
            if k != "paper" and "median" in row[n]
        ]
        big = [(m, t) for m, t in pts if m >= 1000]
        e_all, e_big = fit_exponent(pts), fit_exponent(big)
        print(
            f"- {n}: {e_all:.2f} over {len(pts)} sizes" if e_all is not None else f"- {n}: -",
            end="",
        )
        print(f"; {e_big:.2f} over M >= 1000" if e_big is not None else "")
    print()
    b = batch["batch"]
    print(f"## plan_batch, {BATCH:,} paper-size problems (4 nodes, 3 axes)\n")
    print(
        f"- quadtraj.plan_batch: {fmt_time(b['median'])} ({fmt_time(b['median'] / BATCH)} per "
        f"problem)"
        + (
            f", peak RSS {b['peak_mb']:.0f} MB (+{b['peak_mb'] - b['before_mb']:.0f})"
            if "peak_mb" in b
            else ""
        )
    )
    for n in names:
        if n in batch:
            print(f"- loop of {n} calls (timed on 1,000, scaled): {fmt_time(batch[n]['median'])}")
    print(f"- batch vs single `plan`, max |coefficient difference|: {batch['agree']:.2e}\n")
    print_targets(names, records, batch)


def print_targets(names, records, batch) -> None:
    """The speed targets of the compiled planning core, checked on this run's medians."""

    def t(key, name):
        return records.get(key, {}).get(name, {}).get("median")

    ours, st = names[0], names[3]
    checks = []
    sizes = [k for k in records if t(k, ours) and t(k, st)]
    if sizes:
        worst = min(sizes, key=lambda k: t(k, st) / t(k, ours))
        ratio = t(worst, st) / t(worst, ours)
        checks.append(
            (
                "every size: spline-trajectory / quadtraj >= 1.0 (result built)",
                ratio >= 1.0,
                f"worst {ratio:.3g} at {worst}",
            )
        )
    r6 = records.get(1_000_000, {}).get(ours, {})
    if "median" in r6:
        mem = f", {r6['peak_mb']:.0f} MB peak RSS" if "peak_mb" in r6 else ""
        ok = r6["median"] < 0.5 and r6.get("peak_mb", 0) < 1024
        checks.append(("10^6 segments: < 0.5 s and < 1 GB", ok, fmt_time(r6["median"]) + mem))
    if t("paper", ours):
        checks.append(
            ("paper's case: <= 5 us per call", t("paper", ours) <= 5e-6, fmt_time(t("paper", ours)))
        )
    checks.append(
        (
            f"batch of {BATCH:,} paper-size problems: < 10 ms",
            batch["batch"]["median"] < 0.01,
            fmt_time(batch["batch"]["median"]),
        )
    )
    print("## Speed targets of the compiled core (this run)\n")
    for text, ok, value in checks:
        print(f"- [{'x' if ok else ' '}] {text}: {value}")


# ----------------------------------------------------------------------------- main
def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=list(DEFAULT_SIZES),
        help="numbers of segments of the random walks",
    )
    parser.add_argument("--repeat", type=int, default=7, help="repeats per median (default 7)")
    parser.add_argument(
        "--budget",
        type=float,
        default=60.0,
        help="skip a peer where one run is estimated to take longer (s)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="sizes 10 100 1000, 3 repeats, no memory runs"
    )
    parser.add_argument("--no-memory", action="store_true", help="skip the subprocess memory runs")
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="cap the BLAS thread pools (OPENBLAS/OMP/MKL_NUM_THREADS) at N",
    )
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        child(int(args.child[0]), args.child[1], int(args.child[2]))
        return
    if args.quick:
        args.sizes, args.repeat, args.no_memory = [10, 100, 1000], 3, True
    peers = PEERS()
    for p in peers:
        if p.reason:
            print(f"{p.name}: skipped ({p.reason})")
    given = argv if argv is not None else sys.argv[1:]
    command = "python benchmarks/bench_plan.py " + " ".join(given)
    check_same_problem(peers)
    print("## Progress")
    records = run_sizes(peers, args.sizes, args.repeat, args.budget, not args.no_memory)
    batch = run_batch(peers, args.repeat, args.budget, not args.no_memory)
    lanes = run_lanes(args.repeat, args.budget)
    print()
    print_tables(peers, records, batch, command.strip())
    if lanes:
        print("\n## The node system's lanes: AVX2 (chosen at run time) and portable SSE2\n")
        for key, (wide, portable) in lanes.items():
            label = "paper case" if key == "paper" else f"{key:,} segments"
            print(
                f"- {label}: {fmt_time(wide)} with AVX2 lanes, {fmt_time(portable)} portable"
                f" (ratio {portable / wide:.3g}; the same bits)"
            )


if __name__ == "__main__":
    main()
