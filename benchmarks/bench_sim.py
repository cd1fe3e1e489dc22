"""Time ``quadtraj.sim.simulate`` side by side with RotorPy's simulator.

Usage::

    python benchmarks/bench_sim.py [--repeat N] [--peer-repeat N] [--batch 100] [--threads 2]
                                   [--monte-carlo 10000]

Needs the ``bench`` extra (``pip install -e '.[plot,bench]'``) for RotorPy 3.0; without
it the RotorPy rows are skipped with the reason.

Case: the course helix (radius 5 m, 2.5 m climb, one turn in 12 s), 12 s of flight, a
500 Hz control rate (the controller runs and the state is advanced once per 2 ms step
in both simulators), the flight starting at rest at (5, 0, 0).

- RotorPy: ``Environment(Multirotor(crazyflie quad_params), SE3Control(quad_params),
  trajectory, sim_rate=500, world=15 m box).run(t_final=12, terminate=False)``, the
  trajectory being the same helix through :class:`quadtraj.interop.
  RotorPyTrajectory`. The adapter's own cost (6001 ``update`` calls) is timed apart and
  printed; the ratio in the table is computed both with and without it.
- quadtraj: ``simulate`` with the geometric controller on the Crazyflie 2.x preset (the
  comparable case), and with the paper's PD controller on the paper's vehicle. ``simulate``
  keeps the settings and reference samples of a helix or polynomial reference for the next
  flight of the same reference and options (as every repeat here is);
  ``reference sampled again`` is the PD flight as a reference's first flight (the kept
  settings forgotten before each call: the helix sampled in NumPy, the start state
  computed).
- quadtraj batch: ``simulate_batch`` flying 100 helix flights at once (initial
  positions scattered with 5 cm standard deviation, seed 2024).
- native vs Python loop: the built-in PD controller flies in the compiled core; the same
  controller wrapped as a user-defined one flies in the Python loop (what any Python
  controller costs: the controller in Python each control step, the dynamics of the
  period through the native step). ``Python loop, Python dynamics`` is the same loop
  with the dynamics in Python (``quadtraj.vehicle.dynamics.rk4_step`` and
  ``actuate_components``), as the Python loop integrated before the native step. ``core
  call`` is the compiled flight alone (one ``fly_batch`` call, metrics only, one thread,
  no Python setup or result assembly) on the rows sampled by ``simulate`` and with the
  helix evaluated in the core; ``2 in lockstep`` and ``4 in lockstep`` fly two and four
  flights in that call, which the core integrates together (as it does in every batch:
  four in AVX lanes where the processor has AVX, else two in SSE2 lanes). The batch rows compare the compiled batch (``threads``
  threads, with histories and metrics only) with the batch of the wrapped controller
  (NumPy controller, native dynamics). The column ``Python/ours`` is the time per flight
  of the Python loop (single or batch) over the row's. ``monte_carlo`` flies
  ``--monte-carlo`` perturbed starts (5 cm, 5 cm/s, 0.02 rad, mass and inertia 5 %, rotor
  gains 3 % standard deviations), metrics only, once with one thread and once with
  ``--threads``; the max-error column is the median over the flights. Its totals are
  printed with the CPU / wall ratio (about 2 when both cores work for it alone; lower on
  a machine shared with other work).

The ``simulate`` rows and the core calls are timed over ten times ``--repeat`` flights (the
``simulate`` rows after one flight that samples the reference), the rest over ``--repeat``.
Times are medians over repeats, wall clock, garbage collector off while timing; the min
column is the shortest repeat (what a flight costs when the machine lets it run), the CPU
column the process CPU time per flight (all threads), which a loaded machine disturbs
less than the wall clock. This is a script, not a test: it prints a table and never
asserts on a time.
"""

from __future__ import annotations

import argparse
import gc
import importlib.metadata
import os
import platform
import statistics
import time
from dataclasses import dataclass

import numpy as np

from quadtraj.control.base import ControlReference, ControlState, vehicle_constants
from quadtraj.control.geometric import GeometricController
from quadtraj.control.pd import PDController
from quadtraj.interop import RotorPyTrajectory
from quadtraj.references import HelixReference
from quadtraj.sim import _native, monte_carlo, perturbed_initial_states, simulate, simulate_batch
from quadtraj.sim._setup import clear_reused_settings, flight_settings
from quadtraj.vehicle import algebra as al
from quadtraj.vehicle.dynamics import (
    actuate_components,
    actuator_constants,
    dynamics_constants,
    rk4_step,
)
from quadtraj.vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE

RATE = 500.0
DURATION = 12.0
SEED = 2024


_CPU = {}  # case name -> median process CPU time, s
_MIN = {}  # case name -> shortest wall time, s


def _timed(fn, repeat: int, name: str | None = None):
    """Median wall time of ``fn()`` over ``repeat`` runs, and the last result; the median
    CPU time goes to ``_CPU[name]``."""
    times, cpus, out = [], [], None
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        try:
            t0, c0 = time.perf_counter(), time.process_time()
            out = fn()
            times.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        finally:
            gc.enable()
    if name is not None:
        _CPU[name] = statistics.median(cpus)
        _MIN[name] = min(times)
    return statistics.median(times), out


def _rotorpy_runner(rate: float):
    """A function flying RotorPy once, or the reason RotorPy cannot run."""
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
        from rotorpy.world import World
    except ImportError as exc:
        return None, f"{type(exc).__name__}: {exc}"

    def run():
        start = {
            "x": np.array([5.0, 0.0, 0.0]),
            "v": np.zeros(3),
            "q": np.array([0, 0, 0, 1.0]),
            "w": np.zeros(3),
            "wind": np.zeros(3),
            "rotor_speeds": np.full(4, 1788.53),
        }
        env = Environment(
            vehicle=Multirotor(quad_params, initial_state=start),
            controller=SE3Control(quad_params),
            trajectory=RotorPyTrajectory(HelixReference()),
            sim_rate=rate,
            world=World.empty((-15, 15, -15, 15, -15, 15)),
        )
        return env.run(
            t_final=DURATION, terminate=False, plot=False, animate_bool=False, verbose=False
        )

    return run, None


def _adapter_cost(rate: float) -> float:
    adapter = RotorPyTrajectory(HelixReference())
    ts = np.arange(round(DURATION * rate) + 1) / rate
    t0 = time.perf_counter()
    for t in ts:
        adapter.update(t)
    return time.perf_counter() - t0


def _rotorpy_error(out) -> np.ndarray:
    return np.max(np.abs(out["state"]["x"] - out["flat"]["x"]), axis=0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="repeats of each quadtraj case")
    ap.add_argument("--peer-repeat", type=int, default=3, help="repeats of each RotorPy case")
    ap.add_argument("--batch", type=int, default=100, help="vehicles in the batch case")
    ap.add_argument("--threads", type=int, default=2, help="threads of the compiled batch")
    ap.add_argument(
        "--monte-carlo",
        type=int,
        default=10000,
        help="flights of the metrics-only Monte-Carlo case (0: skip)",
    )
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} at the start")

    helix = HelixReference()
    rows = []  # (name, median s, flights, max error per axis)
    run_rp, reason = _rotorpy_runner(RATE)
    adapter_s = _adapter_cost(RATE)

    def add(name, fn, repeat, flights=1, err=lambda out: out.max_error_m):
        t, out = _timed(fn, repeat, name)
        rows.append((name, t, flights, err(out)))

    if run_rp is not None:
        add("RotorPy SE3Control, Crazyflie", run_rp, args.peer_repeat, err=_rotorpy_error)
    for label, make, veh in (
        ("geometric, Crazyflie 2.x", GeometricController, CRAZYFLIE_2),
        ("PD (paper), paper vehicle", PDController, PAPER_VEHICLE),
    ):
        flight = lambda make=make, veh=veh: simulate(make(), helix, veh, control_rate=RATE)  # noqa: E731
        flight()  # the reference's first flight samples it (the row after these two)
        add(f"quadtraj {label}", flight, args.repeat * 10)
    add(
        "quadtraj PD (paper), reference sampled again",
        lambda: _first_flight(helix),
        args.repeat,
    )
    for label, ctl, veh, sampled, n in (
        ("PD, core call (rows)", PDController(), PAPER_VEHICLE, True, 1),
        ("PD, core call (helix in core)", PDController(), PAPER_VEHICLE, False, 1),
        ("PD, core call, 2 in lockstep (rows)", PDController(), PAPER_VEHICLE, True, 2),
        ("PD, core call, 4 in lockstep (rows)", PDController(), PAPER_VEHICLE, True, 4),
        ("geometric, core call (rows)", GeometricController(), CRAZYFLIE_2, True, 1),
        ("geometric, core call, 2 in lockstep", GeometricController(), CRAZYFLIE_2, True, 2),
        ("geometric, core call, 4 in lockstep", GeometricController(), CRAZYFLIE_2, True, 4),
    ):
        add(
            f"quadtraj {label}",
            _core_call(helix, ctl, veh, sampled, n),
            args.repeat * 10,
            n,
            err=lambda o: o,
        )
    add(
        "quadtraj PD, Python loop",
        lambda: simulate(_InPython(PDController()), helix, PAPER_VEHICLE, control_rate=RATE),
        max(1, args.repeat // 2),
    )
    add(
        "quadtraj PD, Python loop, Python dynamics",
        lambda: _python_dynamics_loop(helix),
        max(1, args.repeat // 2),
        err=lambda o: o,
    )
    X = perturbed_initial_states(helix, PAPER_VEHICLE, args.batch, position_std=0.05, seed=SEED)
    cases = (
        ("PD native", PDController(), True),
        ("PD native metrics", PDController(), False),
        ("PD Python loop", _InPython(PDController()), True),
        ("geometric", GeometricController(), True),
    )
    for name, ctl, keep in cases:
        batch = lambda ctl=ctl, keep=keep: simulate_batch(  # noqa: E731
            ctl, helix, PAPER_VEHICLE, X, control_rate=RATE, histories=keep, threads=args.threads
        )
        add(
            f"quadtraj batch {name} x{args.batch}",
            batch,
            max(1, args.repeat // 2),
            args.batch,
            err=lambda out: out.max_error_m.max(axis=0),
        )
    if args.monte_carlo > 0:
        perturb = {
            "position_std": 0.05,
            "velocity_std": 0.05,
            "attitude_std": 0.02,
            "mass_scale_std": 0.05,
            "inertia_scale_std": 0.05,
            "rotor_gain_std": 0.03,
        }

        for threads in sorted({1, args.threads}):
            mc = lambda threads=threads: monte_carlo(  # noqa: E731
                helix,
                PDController(),
                PAPER_VEHICLE,
                args.monte_carlo,
                perturb=perturb,
                seed=SEED,
                threads=threads,
                control_rate=RATE,
            )
            add(
                f"quadtraj monte_carlo PD x{args.monte_carlo}, {threads} thr",
                mc,
                1,
                args.monte_carlo,
                err=lambda out: np.median(out.max_error_m, axis=0),
            )
    _print(rows, run_rp is not None, reason, adapter_s, args)


@dataclass(frozen=True)
class _InPython:
    """The paper's PD controller as a user-defined controller (flies in the Python loop)."""

    inner: PDController
    name: str = "pd (Python)"

    def command(self, state, reference, vehicle, xp):
        return self.inner.command(state, reference, vehicle, xp)


def _first_flight(helix: HelixReference):
    """``simulate`` as on a reference's first flight: the kept settings forgotten first, so
    that the reference is sampled and the start state computed again."""
    clear_reused_settings()
    return simulate(PDController(), helix, PAPER_VEHICLE, control_rate=RATE)


def _core_call(helix: HelixReference, ctl, params, sampled: bool, flights: int = 1):
    """The compiled flight alone (``flights`` of them from the same start, in one call):
    returns a function giving the max |error| per axis of the first."""
    plan = flight_settings(helix, control_rate=RATE)
    x0 = simulate(ctl, helix, params, duration=1 / RATE).state[0]
    gains = _native.native_gains(ctl)
    spec = _native.sampled_spec(plan) if sampled else _native.reference_spec(helix, plan)
    X0 = np.repeat(x0[None, :], flights, axis=0)

    def run():
        out = _native.fly_batch(gains, params, plan, X0, spec, histories=False, threads=1)
        return out[4][0, 3:6]

    return run


def _python_dynamics_loop(helix: HelixReference):
    """The PD controller in the Python loop with the dynamics in Python too: the loop as
    it was before the native step (the same controller calls and records)."""
    params = PAPER_VEHICLE
    plan = flight_settings(helix, control_rate=RATE)
    veh, act, c = vehicle_constants(params), actuator_constants(params), dynamics_constants(params)
    rows = plan.ref_rows.tolist()
    refs = [ControlReference.from_flat(r) for r in rows]
    ctl = _InPython(PDController())
    s = simulate(PDController(), helix, params, duration=1 / RATE).state[0].tolist()
    states = [s]
    for k in range(len(rows) - 1):
        cmd = ctl.command(ControlState.from_flat(s), refs[k], veh, al.SCALAR)
        _, w, _ = actuate_components(cmd, act, al.SCALAR)
        for _ in range(plan.substeps):
            s = rk4_step(s, w, plan.step, c, al.SCALAR)
        states.append(s)
    return np.max(np.abs(np.array(states)[:, :3] - plan.ref_rows[:, :3]), axis=0)


def _print(rows, have_peer: bool, reason, adapter_s: float, args) -> None:
    try:
        rp_version = importlib.metadata.version("rotorpy")
    except importlib.metadata.PackageNotFoundError:
        rp_version = "not installed"
    print(
        f"Helix, {DURATION:g} s of flight at {RATE:g} Hz control; python {platform.python_version()}, "
        f"numpy {np.__version__}, rotorpy {rp_version}; {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the end"
    )
    print(
        f"repeats: quadtraj {args.repeat}, RotorPy {args.peer_repeat}; medians of wall time; "
        f"batch threads {args.threads}"
    )
    if not have_peer:
        print(f"RotorPy skipped (absent): {reason}")
    ref = rows[0][1] if have_peer else None
    per = {name: t / n for name, t, n, _ in rows}
    py = {
        False: per.get("quadtraj PD, Python loop, Python dynamics"),
        True: next(
            (v for k, v in per.items() if k.startswith("quadtraj batch PD Python loop")), None
        ),
    }
    head = (
        f"{'case':<44} {'median s':>9} {'ms/flight':>10} {'min ms/fl':>10} {'CPU ms/fl':>10} "
        f"{'RotorPy/ours':>13} "
        f"{'Python/ours':>12} {'max |e| x, y, z (m)':>30}"
    )
    print(head)
    print("-" * len(head))
    for name, t, n, err in rows:
        p = t / n
        ratio = f"{ref / p:13.1f}" if ref is not None else f"{'-':>13}"
        base = py.get(name.startswith("quadtraj batch")) if name.startswith("quadtraj") else None
        vs_py = f"{base / p:12.1f}" if base is not None else f"{'-':>12}"
        errs = ", ".join(f"{e:.2e}" for e in err)
        print(
            f"{name:<44} {t:9.4f} {1e3 * p:10.3f} {1e3 * _MIN[name] / n:10.3f} "
            f"{1e3 * _CPU[name] / n:10.3f} {ratio} {vs_py} "
            f"{errs:>30}"
        )
    for name, t, n, _ in rows:
        if "monte_carlo" in name:
            print(
                f"{name}: {n} flights in {t:.2f} s wall, {_CPU[name]:.2f} s CPU "
                f"(CPU / wall {_CPU[name] / t:.2f})"
            )
    if have_peer:
        print(
            f"RotorPy's time includes {adapter_s:.3f} s in the quadtraj trajectory adapter "
            f"(6001 update calls); without it RotorPy/ours (geometric simulate) = "
            f"{(ref - adapter_s) / per['quadtraj geometric, Crazyflie 2.x']:.1f}"
        )


if __name__ == "__main__":
    main()
