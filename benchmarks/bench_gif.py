"""Time ``quadtraj.plotting.animate_flight`` against a full redraw of every frame.

Usage::

    python benchmarks/bench_gif.py [--repeat N] [--fps 20] [--dpi 72]

Case: the paper's PD controller on the course helix (12 s at 500 Hz, as
``quadtraj simulate`` flies it), written as a GIF at 20 frames per second (241 frames)
and 72 dpi, the defaults of ``quadtraj simulate --gif``.

- full redraw: matplotlib's ``FuncAnimation`` saved with ``PillowWriter``, which draws
  the whole 3-D figure for every frame (how quadtraj wrote the GIF before);
- quadtraj: :func:`quadtraj.plotting.animate_flight`, which renders the static scene
  once, blits the moving trail and arms onto it and encodes the frames with one
  shared palette.

Times are medians over repeats, wall clock. This is a script, not a test: it prints a
table and never asserts on a time.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np

from quadtraj.experiments.flight import helix_pd
from quadtraj.plotting.flight import animate_flight, plot_flight_3d
from quadtraj.vehicle.rotations import quat_to_rotation


def full_redraw_gif(sim, path: Path, fps: int, dpi: int) -> None:
    """The baseline: FuncAnimation + PillowWriter, the whole figure drawn per frame."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plot_flight_3d(sim)
    p, R = sim.position, quat_to_rotation(sim.quat_xyzw)
    arm = 0.04 * float(np.max(np.ptp(np.vstack([p, sim.desired.position]), axis=0)))
    step = max(1, round(1.0 / (fps * sim.control_period)))
    (trail,) = ax.plot([], [], [], color="C3", lw=2.0)
    arms = [ax.plot([], [], [], color="k", lw=2.0)[0] for _ in range(2)]

    def draw(k):
        trail.set_data_3d(p[: k + 1, 0], p[: k + 1, 1], p[: k + 1, 2])
        for j in (0, 1):
            a = R[k][:, j] * arm
            seg = np.array([p[k] - a, p[k] + a])
            arms[j].set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        return [trail, *arms]

    anim = FuncAnimation(fig, draw, frames=range(0, p.shape[0], step), blit=False)
    anim.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)


def _time(fn, repeat: int) -> float:
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t)
    return statistics.median(runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fps", type=int, default=20)
    ap.add_argument("--dpi", type=int, default=72)
    args = ap.parse_args()
    sim = helix_pd().simulation
    frames = len(range(0, sim.time.size, max(1, round(1.0 / (args.fps * sim.control_period)))))
    with tempfile.TemporaryDirectory() as tmp:
        old, new = Path(tmp) / "old.gif", Path(tmp) / "new.gif"
        t_old = _time(lambda: full_redraw_gif(sim, old, args.fps, args.dpi), args.repeat)
        t_new = _time(lambda: animate_flight(sim, new, fps=args.fps, dpi=args.dpi), args.repeat)
        sizes = old.stat().st_size, new.stat().st_size
    print(
        f"GIF of the 12 s helix flight: {frames} frames at {args.fps} fps, {args.dpi} dpi; "
        f"median of {args.repeat}"
    )
    print("| writer | time | per frame | file | ratio |")
    print("|---|---|---|---|---|")
    print(
        f"| full redraw (FuncAnimation + PillowWriter) | {t_old:.2f} s | "
        f"{1e3 * t_old / frames:.0f} ms | {sizes[0] / 1e3:.0f} kB | 1 |"
    )
    print(
        f"| quadtraj animate_flight (blit, one palette) | {t_new:.2f} s | "
        f"{1e3 * t_new / frames:.0f} ms | {sizes[1] / 1e3:.0f} kB | {t_old / t_new:.1f} |"
    )


if __name__ == "__main__":
    main()
