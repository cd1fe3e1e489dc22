"""Time ``quadtraj.sim.simulate`` side by side with RotorPy's simulator.

Usage::

    python benchmarks/bench_sim.py [--repeat N] [--peer-repeat N] [--batch 100]

Needs the ``bench`` extra (``pip install -e '.[plot,bench]'``) for RotorPy 3.0; without
it the RotorPy rows are skipped with the reason.

Case: the course helix (radius 5 m, 2.5 m climb, one turn in 12 s), 12 s of flight, a
500 Hz control rate (the controller runs and the state is advanced once per 2 ms step
in both simulators), the flight starting at rest at (5, 0, 0).

- RotorPy: ``Environment(Multirotor(crazyflie quad_params), SE3Control(quad_params),
  trajectory, sim_rate=500, world=15 m box).run(t_final=12, terminate=False)``, the
  trajectory being the same helix through :class:`quadtraj.io.rotorpy_adapter.
  RotorPyTrajectory`. The adapter's own cost (6001 ``update`` calls) is timed apart and
  printed; the ratio in the table is computed both with and without it.
- quadtraj: ``simulate`` with the geometric controller on the Crazyflie 2.x preset (the
  comparable case), and with the paper's PD controller on the paper's vehicle.
- quadtraj batch: ``simulate_batch`` flying 100 helix flights at once (initial
  positions scattered with 5 cm standard deviation, seed 2024).
- native vs Python loop: the built-in PD controller flies in the compiled core; the same
  controller wrapped as a user-defined one flies in the Python loop (what any Python
  controller costs). ``core call`` is the compiled flight alone (one call, the helix
  evaluated in the core, no Python setup or result assembly). The batch rows compare the
  compiled batch (``threads`` threads, with histories and metrics only) with the NumPy
  batch of the wrapped controller. The column ``Python/ours`` is the time per flight of
  the Python loop (single or batch) over the row's. ``monte_carlo`` flies ``--monte-carlo``
  perturbed starts (5 cm, 5 cm/s, 0.02 rad standard deviations), metrics only, once.

Times are medians over repeats, wall clock, garbage collector off while timing. This
is a script, not a test: it prints a table and never asserts on a time.
"""

from __future__ import annotations

import argparse
import gc
import importlib.metadata
import platform
import statistics
import time
from dataclasses import dataclass

import numpy as np

from quadtraj.control.geometric import GeometricController
from quadtraj.control.pd import PDController
from quadtraj.io.rotorpy_adapter import RotorPyTrajectory
from quadtraj.references import HelixReference
from quadtraj.sim import _native, monte_carlo, perturbed_initial_states, simulate, simulate_batch
from quadtraj.sim._setup import flight_settings
from quadtraj.vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE

RATE = 500.0
DURATION = 12.0
SEED = 2024


def _timed(fn, repeat: int):
    """Median wall time of ``fn()`` over ``repeat`` runs, and the last result."""
    times, out = [], None
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        try:
            t0 = time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t0)
        finally:
            gc.enable()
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
        start = {"x": np.array([5.0, 0.0, 0.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]),
                 "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.full(4, 1788.53)}
        env = Environment(vehicle=Multirotor(quad_params, initial_state=start),
                          controller=SE3Control(quad_params),
                          trajectory=RotorPyTrajectory(HelixReference()), sim_rate=rate,
                          world=World.empty((-15, 15, -15, 15, -15, 15)))
        return env.run(t_final=DURATION, terminate=False, plot=False, animate_bool=False,
                       verbose=False)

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
    ap.add_argument("--monte-carlo", type=int, default=1000,
                    help="flights of the metrics-only Monte-Carlo case (0: skip)")
    args = ap.parse_args()

    helix = HelixReference()
    rows = []  # (name, median s, flights, max error per axis)
    run_rp, reason = _rotorpy_runner(RATE)
    adapter_s = _adapter_cost(RATE)
    if run_rp is not None:
        t_rp, out = _timed(run_rp, args.peer_repeat)
        rows.append(("RotorPy SE3Control, Crazyflie", t_rp, 1, _rotorpy_error(out)))
    geo = lambda: simulate(GeometricController(), helix, CRAZYFLIE_2, control_rate=RATE)  # noqa: E731
    t_geo, res = _timed(geo, args.repeat)
    rows.append(("quadtraj geometric, Crazyflie 2.x", t_geo, 1, res.max_error_m))
    pd = lambda: simulate(PDController(), helix, PAPER_VEHICLE, control_rate=RATE)  # noqa: E731
    t_pd, res = _timed(pd, args.repeat)
    rows.append(("quadtraj PD (paper), paper vehicle", t_pd, 1, res.max_error_m))
    py = lambda: simulate(_InPython(PDController()), helix, PAPER_VEHICLE, control_rate=RATE)  # noqa: E731
    t_py, res = _timed(py, max(1, args.repeat // 2))
    rows.append(("quadtraj PD, Python loop", t_py, 1, res.max_error_m))
    t_core, out = _timed(_core_call(helix), args.repeat * 10)
    rows.append(("quadtraj PD, core call", t_core, 1, out))
    X = perturbed_initial_states(helix, PAPER_VEHICLE, args.batch, position_std=0.05, seed=SEED)
    cases = (("PD native", PDController(), True), ("PD native metrics", PDController(), False),
             ("PD Python loop", _InPython(PDController()), True),
             ("geometric", GeometricController(), True))  # fmt: skip
    for name, ctl, keep in cases:
        batch = lambda ctl=ctl, keep=keep: simulate_batch(  # noqa: E731
            ctl, helix, PAPER_VEHICLE, X, control_rate=RATE, histories=keep, threads=args.threads)
        t_b, res = _timed(batch, max(1, args.repeat // 2))
        rows.append((f"quadtraj batch {name} x{args.batch}", t_b, args.batch,
                     res.max_error_m.max(axis=0)))  # fmt: skip
    if args.monte_carlo > 0:
        perturb = {"position_std": 0.05, "velocity_std": 0.05, "attitude_std": 0.02}
        mc = lambda: monte_carlo(helix, PDController(), PAPER_VEHICLE, args.monte_carlo,  # noqa: E731
                                 perturb=perturb, seed=SEED, threads=args.threads, control_rate=RATE)
        t_mc, res = _timed(mc, 1)
        rows.append((f"quadtraj monte_carlo PD x{args.monte_carlo}", t_mc, args.monte_carlo,
                     res.max_error_m.max(axis=0)))  # fmt: skip
    _print(rows, run_rp is not None, reason, adapter_s, args)


@dataclass(frozen=True)
class _InPython:
    """The paper's PD controller as a user-defined controller (flies in the Python loop)."""

    inner: PDController
    name: str = "pd (Python)"

    def command(self, state, reference, vehicle, xp):
        return self.inner.command(state, reference, vehicle, xp)


def _core_call(helix: HelixReference):
    """The compiled flight alone: returns a function giving the max |error| per axis."""
    plan = flight_settings(helix, None, RATE, None, "raise", None, 100.0, 200.0)
    x0 = simulate(PDController(), helix, PAPER_VEHICLE, duration=1 / RATE).state[0]
    gains, spec = _native.native_gains(PDController()), _native.reference_spec(helix, plan)
    X0 = x0[None, :]

    def run():
        out = _native.fly_batch(gains, PAPER_VEHICLE, plan, X0, spec, histories=False, threads=1)
        return out[4][0, 3:6]

    return run


def _print(rows, have_peer: bool, reason, adapter_s: float, args) -> None:
    try:
        rp_version = importlib.metadata.version("rotorpy")
    except importlib.metadata.PackageNotFoundError:
        rp_version = "not installed"
    print(f"Helix, {DURATION:g} s of flight at {RATE:g} Hz control; python {platform.python_version()}, "
          f"numpy {np.__version__}, rotorpy {rp_version}; {platform.processor() or platform.machine()}")
    print(f"repeats: quadtraj {args.repeat}, RotorPy {args.peer_repeat}; medians of wall time")
    if not have_peer:
        print(f"RotorPy skipped: {reason}")
    ref = rows[0][1] if have_peer else None
    py = {name.startswith("quadtraj batch"): t / n for name, t, n, _ in rows if "Python loop" in name}
    head = (f"{'case':<40} {'median s':>9} {'ms/flight':>10} {'RotorPy/ours':>13} {'Python/ours':>12} "
            f"{'max |e| x, y, z (m)':>30}")
    print(head)
    print("-" * len(head))
    for name, t, n, err in rows:
        per = t / n
        ratio = f"{ref / per:13.1f}" if ref is not None else f"{'-':>13}"
        base = py.get(name.startswith("quadtraj batch")) if name.startswith("quadtraj") else None
        vs_py = f"{base / per:12.1f}" if base is not None else f"{'-':>12}"
        errs = ", ".join(f"{e:.2e}" for e in err)
        print(f"{name:<40} {t:9.4f} {1e3 * per:10.3f} {ratio} {vs_py} {errs:>30}")
    if have_peer:
        print(f"RotorPy's time includes {adapter_s:.3f} s in the quadtraj trajectory adapter "
              f"(6001 update calls); without it RotorPy/ours (geometric) = "
              f"{(ref - adapter_s) / rows[1][1]:.1f}")


if __name__ == "__main__":
    main()
