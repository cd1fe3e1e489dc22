"""Limits: exact checks, time scaling and minimum-time allocation, side by side with peers.

Usage::

    python benchmarks/bench_limits.py [--repeat N] [--json PATH]

Rows:

1. ``check_limits`` on a 1000-segment minimum-snap trajectory (random 3-D walk with yaw),
   all ten limits, next to the sampled check a user would write instead (10^5 points,
   the flatness map for tilt, thrust and body rate), which can miss narrow peaks; and
   the certified per-rotor thrust check (100 and 1000 segments, Crazyflie) next to
   sampling the rotor forces.
2. ``scale_to_limits`` on 100 segments with the Crazyflie limits (gravity-dependent root
   find) and with speed/acceleration only (closed form).
3. Minimum-time allocation (``allocate_times_under_limits``) on the paper's hoop course
   with the Crazyflie limits, and with per-axis velocity and acceleration boxes, next to
   toppra's time-optimal re-timing of the same geometric path under the same boxes
   (``toppra`` 0.6, TOPP-RA with a cubic spline through 400 arc-length samples of our
   path), and to a uniform stretch.
4. A corridor QP: 100 segments of a random 3-D walk, each in the bounding box of its end
   points grown by 5 cm, with a velocity box (clarabel), next to the unconstrained plan.
5. Rest-to-rest per-axis limited motion (velocity, acceleration, jerk boxes) next to
   ruckig 0.x's time-optimal jerk-limited profile (its community version handles one
   segment; for the course it stops at every node).

The peers come from PyPI (``pip install ruckig toppra``); a missing one is reported and
skipped. Times are medians of ``--repeat`` runs, wall clock and (``ours cpu``) the
process's CPU time, which other jobs on a shared machine inflate less; BLAS is pinned to
one thread. This is a script, not a test: it prints tables and never asserts on a time.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import time

import numpy as np

from quadtraj import (
    CRAZYFLIE_2,
    CRAZYFLIE_2_LIMITS,
    PAPER_VEHICLE,
    Limits,
    allocate_times_under_limits,
    check_limits,
    plan,
    scale_to_limits,
)
from quadtraj.experiments.hoop_course import PAPER_WAYPOINTS
from quadtraj.vehicle.flatness import FlatOutputs, flat_to_state

SEED = 20261215
BOXES = Limits(velocity_box=(1.0, 1.0, 1.0), acceleration_box=(5.0, 5.0, 5.0))
ALL = CRAZYFLIE_2_LIMITS.replace(
    max_speed=2.0,
    max_acceleration=8.0,
    max_jerk=60.0,
    velocity_box=(1.5, 1.5, 1.0),
    acceleration_box=(6.0, 6.0, 4.0),
    jerk_box=(40.0, 40.0, 30.0),
)


#: Median CPU seconds of this process in the last :func:`_median` call (less sensitive than
#: the wall clock to other jobs on a shared machine).
_LAST_CPU = [float("nan")]


def _median(fn, repeat: int) -> tuple[float, object]:
    out, times, cpu = None, [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    _LAST_CPU[0] = float(np.median(cpu))
    return float(np.median(times)), out


def _walk(m: int, seed: int = SEED):
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(m, 3))
    steps *= rng.uniform(0.5, 1.5, (m, 1)) / np.linalg.norm(steps, axis=1, keepdims=True)
    pts = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    yaw = np.cumsum(np.r_[0.0, rng.uniform(-0.5, 0.5, m)])
    times = np.r_[0.0, np.cumsum(np.linalg.norm(steps, axis=1))]
    return plan(np.column_stack([pts, yaw]), times).trajectory


def _sampled_check(traj, limits, n: int = 100_000) -> dict:
    t = np.linspace(traj.start_time, traj.end_time, n)
    v, a, j = (traj(t, k)[:, :3] for k in (1, 2, 3))
    flat = FlatOutputs(
        t,
        traj(t)[:, :3],
        v,
        a,
        j,
        traj(t, 4)[:, :3],
        traj(t)[:, 3],
        traj(t, 1)[:, 3],
        traj(t, 2)[:, 3],
    )
    state = flat_to_state(flat, PAPER_VEHICLE.replace(gravity=limits.gravity))
    return {
        "speed": np.linalg.norm(v, axis=1).max(),
        "tilt": np.arccos(np.clip(state.rotation[:, 2, 2], -1, 1)).max(),
        "body_rate": np.hypot(state.body_rates[:, 0], state.body_rates[:, 1]).max(),
    }


def bench_check(repeat: int) -> list[dict]:
    traj = _walk(1000)
    t_samp, sampled = _median(lambda: _sampled_check(traj, ALL), max(1, repeat // 3))
    rows = []
    report = check_limits(traj, ALL)
    # the same ten limits set 10% above this trajectory's peaks: all met (the common case)
    loose = ALL.replace(**{f: _loosened(ALL, report, f) for f in _FIELDS})
    for label, limits in (("violated on many segments", ALL), ("all met", loose)):
        t_ours, report = _median(lambda limits=limits: check_limits(traj, limits), repeat)
        gaps = {k: report[k].peak - sampled[k] for k in sampled}
        rows.append(
            {
                "case": f"check_limits, 1000 segments, 10 limits, {label}",
                "ours_ms": 1e3 * t_ours,
                "ours_cpu_ms": 1e3 * _LAST_CPU[0],
                "peer": "10^5-point sampling + flatness map",
                "peer_ms": 1e3 * t_samp,
                "note": "exact - sampled peak: "
                + ", ".join(f"{k} {v:.1e}" for k, v in gaps.items()),
            }
        )
    return rows


_FIELDS = {
    "max_speed": "speed",
    "max_acceleration": "acceleration",
    "max_jerk": "jerk",
    "velocity_box": "velocity_box",
    "acceleration_box": "acceleration_box",
    "jerk_box": "jerk_box",
    "max_tilt": "tilt",
    "max_body_rate": "body_rate",
    "max_yaw_rate": "yaw_rate",
    "thrust_range": "thrust",
}


def _loosened(limits, report, field):
    value, peak = getattr(limits, field), report[_FIELDS[field]].peak
    if field.endswith("_box"):
        return tuple(1.1 * peak * b for b in value)
    if field == "thrust_range":
        return (0.9 * report["thrust"].trough, 1.1 * peak)
    return min(1.1 * peak, 3.14) if field == "max_tilt" else 1.1 * peak


def bench_rotors(repeat: int) -> list[dict]:
    """The certified per-rotor check against sampling the rotor forces (flatness map)."""
    rows = []
    for m in (100, 1000):
        traj = _walk(m)
        limits = Limits(rotor_thrust=True)
        t_ours, report = _median(
            lambda traj=traj, limits=limits: check_limits(traj, limits, CRAZYFLIE_2),
            max(1, repeat // 2),
        )
        c = report["rotor_thrust"]

        def sampled(traj=traj):
            t = np.linspace(traj.start_time, traj.end_time, 100_000)
            flat = FlatOutputs(
                t,
                traj(t)[:, :3],
                traj(t, 1)[:, :3],
                traj(t, 2)[:, :3],
                traj(t, 3)[:, :3],
                traj(t, 4)[:, :3],
                traj(t)[:, 3],
                traj(t, 1)[:, 3],
                traj(t, 2)[:, 3],
            )
            return flat_to_state(flat, CRAZYFLIE_2).rotor_forces.max()

        t_samp, peak_s = _median(sampled, max(1, repeat // 3))
        rows.append(
            {
                "case": f"check_limits rotor_thrust (certified), {m} segments, Crazyflie",
                "ours_ms": 1e3 * t_ours,
                "peer": "10^5-point sampling of the rotor forces",
                "peer_ms": 1e3 * t_samp,
                "note": f"peak - sampled {c.peak - peak_s:.1e} N, certified bound - peak "
                f"{c.peak_bound - c.peak:.1e} N",
            }
        )
    return rows


def bench_scale(repeat: int) -> list[dict]:
    traj = _walk(100)
    rows = []
    for label, limits in (
        ("Crazyflie limits + speed 2 m/s", CRAZYFLIE_2_LIMITS.replace(max_speed=2.0)),
        ("speed + acceleration (closed form)", Limits(max_speed=2.0, max_acceleration=5.0)),
    ):
        t, res = _median(lambda limits=limits: scale_to_limits(traj, limits), repeat)
        rows.append(
            {
                "case": f"scale_to_limits, 100 segments, {label}",
                "ours_ms": 1e3 * t,
                "ours_cpu_ms": 1e3 * _LAST_CPU[0],
                "note": f"factor {res.factor:.9g} ({res.binding}), {res.evaluations} margin checks",
            }
        )
    return rows


def _toppra_retime(traj, vbox, abox):
    """toppra's time-optimal duration along the geometric path of ``traj``, and its time."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    t = np.linspace(traj.start_time, traj.end_time, 4001)
    p = traj(t)[:, :3]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
    keep = np.r_[True, np.diff(s) > 1e-9]
    s, p = s[keep], p[keep]
    idx = np.unique(np.minimum(np.searchsorted(s, np.linspace(0, s[-1], 400)), s.size - 1))
    ss, pts = s[idx], p[idx]
    t0 = time.perf_counter()
    path = toppra.SplineInterpolator(ss, pts)
    vel = constraint.JointVelocityConstraint(np.column_stack([-np.asarray(vbox), vbox]))
    acc = constraint.JointAccelerationConstraint(np.column_stack([-np.asarray(abox), abox]))
    inst = algo.TOPPRA([vel, acc], path, parametrizer="ParametrizeConstAccel")
    out = inst.compute_trajectory(0, 0)
    return float(out.duration), time.perf_counter() - t0


def bench_min_time(repeat: int) -> list[dict]:
    rows = []
    t, res = _median(
        lambda: allocate_times_under_limits(PAPER_WAYPOINTS, CRAZYFLIE_2_LIMITS), repeat
    )
    rows.append(
        {
            "case": "min-time allocation, paper course, Crazyflie limits",
            "ours_ms": 1e3 * t,
            "ours_cpu_ms": 1e3 * _LAST_CPU[0],
            "note": f"total {res.total_time:.4f} s (uniform stretch {res.uniform_time:.4f} s), "
            f"active {list(res.active)}, KKT {res.kkt_residual:.1e}",
        }
    )
    t, res = _median(lambda: allocate_times_under_limits(PAPER_WAYPOINTS, BOXES), repeat)
    row = {
        "case": "min-time allocation, paper course, |v_i| <= 1, |a_i| <= 5",
        "ours_ms": 1e3 * t,
        "ours_cpu_ms": 1e3 * _LAST_CPU[0],
        "ours_s": res.total_time,
        "uniform_s": res.uniform_time,
    }
    try:
        dur, t_peer = _toppra_retime(res.trajectory, BOXES.velocity_box, BOXES.acceleration_box)
        row.update(
            peer="toppra re-timing of our path",
            peer_ms=1e3 * t_peer,
            peer_s=dur,
            note=f"ours {res.total_time:.4f} s, uniform {res.uniform_time:.4f} s, toppra "
            f"{dur:.4f} s: ratio ours/toppra {res.total_time / dur:.3f}",
        )
    except ImportError as exc:
        row["note"] = f"toppra not installed ({exc})"
    rows.append(row)
    return rows


def bench_corridors(repeat: int) -> list[dict]:
    from quadtraj import Box, plan_in_corridors

    rng = np.random.default_rng(SEED)
    steps = rng.normal(size=(100, 3))
    steps *= rng.uniform(0.5, 1.5, (100, 1)) / np.linalg.norm(steps, axis=1, keepdims=True)
    pts = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    times = np.r_[0.0, np.cumsum(np.linalg.norm(steps, axis=1))]
    boxes = [
        Box(np.minimum(pts[i], pts[i + 1]) - 0.05, np.maximum(pts[i], pts[i + 1]) + 0.05)
        for i in range(100)
    ]
    t, res = _median(
        lambda: plan_in_corridors(pts, times, corridors=boxes, velocity_box=[3.0] * 3), repeat
    )
    cpu = _LAST_CPU[0]
    t_free, _ = _median(lambda: plan(pts, times), repeat)
    return [
        {
            "case": "corridor QP, 100 segments, 3-D boxes + velocity box (clarabel)",
            "ours_ms": 1e3 * t,
            "ours_cpu_ms": 1e3 * cpu,
            "peer": "unconstrained plan",
            "peer_ms": 1e3 * t_free,
            "note": f"{len(res.active)} active groups, {res.iterations} iterations"
            f"{_rounds(res)}, KKT {res.kkt_residual:.1e}",
        }
    ]


def _rounds(res) -> str:
    rounds = getattr(res, "rounds", None)  # absent before constraint generation
    return "" if rounds is None else f" in {rounds} rounds"


def _ruckig_time(p0, p1, vbox, abox, jbox) -> float:
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    otg, inp, traj = Ruckig(3), InputParameter(3), Trajectory(3)
    inp.current_position, inp.target_position = list(p0), list(p1)
    inp.current_velocity = inp.current_acceleration = [0.0] * 3
    inp.target_velocity = inp.target_acceleration = [0.0] * 3
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = list(vbox), list(abox), list(jbox)
    if otg.calculate(inp, traj) not in (Result.Working, Result.Finished):
        raise RuntimeError("ruckig failed")
    return float(traj.duration)


def bench_ruckig() -> list[dict]:
    box = Limits(
        velocity_box=(1.0, 1.0, 1.0), acceleration_box=(5.0, 5.0, 5.0), jerk_box=(30.0, 30.0, 30.0)
    )
    rows = []
    try:
        seg = [
            _ruckig_time(
                PAPER_WAYPOINTS[i],
                PAPER_WAYPOINTS[i + 1],
                box.velocity_box,
                box.acceleration_box,
                box.jerk_box,
            )
            for i in range(3)
        ]
    except ImportError as exc:
        return [{"case": "ruckig", "note": f"not installed ({exc})"}]
    ours_seg = [
        scale_to_limits(plan(PAPER_WAYPOINTS[i : i + 2], [0.0, 1.0]).trajectory, box).factor
        for i in range(3)
    ]
    for i in range(3):
        rows.append(
            {
                "case": f"rest to rest, node {i} -> {i + 1}, boxes v 1, a 5, j 30",
                "ours_s": ours_seg[i],
                "peer": "ruckig",
                "peer_s": seg[i],
                "note": f"ratio ours/ruckig {ours_seg[i] / seg[i]:.3f}",
            }
        )
    course = allocate_times_under_limits(PAPER_WAYPOINTS, box)
    rows.append(
        {
            "case": "course: ours through the nodes vs ruckig stopping at each",
            "ours_s": course.total_time,
            "peer": "ruckig",
            "peer_s": sum(seg),
            "note": f"ratio ours/ruckig {course.total_time / sum(seg):.3f}",
        }
    )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    check_limits(_walk(5), ALL)  # warm imports (scipy.optimize) outside the timed region
    scale_to_limits(_walk(5), CRAZYFLIE_2_LIMITS)
    rows = bench_check(args.repeat) + bench_rotors(args.repeat) + bench_scale(args.repeat)
    rows += bench_min_time(args.repeat)
    rows += bench_corridors(args.repeat) + bench_ruckig()
    print(f"{'case':<64} {'ours':>10} {'ours cpu':>10} {'peer':>10}  peer / note")
    for r in rows:
        ours = (
            f"{r['ours_ms']:.1f} ms" if "ours_ms" in r else f"{r.get('ours_s', float('nan')):.4f} s"
        )
        cpu = f"{r['ours_cpu_ms']:.1f} ms" if "ours_cpu_ms" in r else ""
        peer = (
            f"{r['peer_ms']:.1f} ms"
            if "peer_ms" in r
            else f"{r['peer_s']:.4f} s"
            if "peer_s" in r
            else ""
        )
        print(
            f"{r['case']:<64} {ours:>10} {cpu:>10} {peer:>10}  {r.get('peer', '')} {r.get('note', '')}"
        )
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
