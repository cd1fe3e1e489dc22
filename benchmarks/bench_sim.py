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

import numpy as np

from quadtraj.control.geometric import GeometricController
from quadtraj.control.pd import PDController
from quadtraj.io.rotorpy_adapter import RotorPyTrajectory
from quadtraj.references import HelixReference
from quadtraj.sim import perturbed_initial_states, simulate, simulate_batch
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
    X = perturbed_initial_states(helix, PAPER_VEHICLE, args.batch, position_std=0.05, seed=SEED)
    for name, ctl in (("PD (paper)", PDController()), ("geometric", GeometricController())):
        batch = lambda ctl=ctl: simulate_batch(ctl, helix, PAPER_VEHICLE, X, control_rate=RATE)  # noqa: E731
        t_b, res = _timed(batch, max(1, args.repeat // 2))
        rows.append((f"quadtraj batch {name} x{args.batch}", t_b, args.batch,
                     res.max_error_m.max(axis=0)))  # fmt: skip
    _print(rows, run_rp is not None, reason, adapter_s, args)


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
    head = f"{'case':<40} {'median s':>9} {'s/flight':>9} {'RotorPy/ours':>13} {'max |e| x, y, z (m)':>30}"
    print(head)
    print("-" * len(head))
    for name, t, n, err in rows:
        per = t / n
        ratio = f"{ref / per:13.1f}" if ref is not None else f"{'-':>13}"
        errs = ", ".join(f"{e:.2e}" for e in err)
        print(f"{name:<40} {t:9.3f} {per:9.4f} {ratio} {errs:>30}")
    if have_peer:
        print(f"RotorPy's time includes {adapter_s:.3f} s in the quadtraj trajectory adapter "
              f"(6001 update calls); without it RotorPy/ours (geometric) = "
              f"{(ref - adapter_s) / rows[1][1]:.1f}")


if __name__ == "__main__":
    main()
