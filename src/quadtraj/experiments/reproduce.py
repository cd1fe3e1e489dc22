"""Every experiment of the paper's Section VI in one call, with a report beside the paper.

:func:`reproduce` runs the jerk-against-snap comparisons (Sec. VI-A, Figs. 2-6), the
time-allocation course through two hoops (Sec. VI-B, Fig. 7) with the gate-aware plan,
and the flights of Sec. VI-C (Figs. 8-10: the paper's PD controller on the course
helix, the tilt-compensated variant, the geometric controller, and all of them on the
hoop course), and writes into one folder:

* the figures as PNG files (:data:`FIGURES`),
* ``results.json``: every number (see :func:`reproduce` for the keys),
* ``report.md``: each figure and number beside what the paper says, with where we
  agree, where we differ and why (the explanations are the experiments' own).

The paper is "Trajectory Generation, Comparison and Control for Quadcopters" (minimum
jerk and minimum snap by quadratic programming, time allocation with fmincon, a
near-hover PD controller); its claims are quoted in :data:`PAPER`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np

from .._json import dumps_strict
from ..control.pd import PDGains
from ..io.files import atomic_path, atomic_write
from ..planning.plan import plan
from ..references import HelixReference
from ..vehicle.params import PAPER_VEHICLE
from .comparison import ComparisonResult, compare_orders, paper_comparison_cases
from .flight import fly_trajectory, helix_geometric, helix_pd
from .hoop_course import PAPER_NODE_TIMES, PAPER_WAYPOINTS
from .paper import FIGURES, PAPER
from .report import render_report
from .time_allocation import time_allocation

__all__ = ["FIGURES", "PAPER", "reproduce"]

logger = logging.getLogger(__name__)

_STEPS = 8


class _Steps:
    """Numbered progress messages ``[k/N] text`` to an optional callable."""

    def __init__(self, progress: Callable[[str], object] | None, total: int) -> None:
        self.progress, self.total, self.k = progress, total, 0

    def __call__(self, text: str) -> None:
        self.k += 1
        logger.info("[%d/%d] %s", self.k, self.total, text)
        if self.progress is not None:
            self.progress(f"[{self.k}/{self.total}] {text}")


def _save(fig, out: Path, name: str, files: list[str]) -> None:
    import matplotlib.pyplot as plt

    try:
        with atomic_path(out / name, "figure") as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format=Path(name).suffix[1:])
    finally:
        plt.close(fig)
    files.append(name)


def _comparison_numbers(result: ComparisonResult) -> dict:
    """Per axis: cost and overshoot of both orders; plus the full summary."""
    axes = {}
    for d, name in enumerate(result.axis_names):
        row = {}
        for order in ("jerk", "snap"):
            s = getattr(result, order)
            row[order] = {
                "cost": float(s.cost_per_axis[d]),
                "overshoot": s.overshoot[:, d].tolist(),
                "max_overshoot": float(s.overshoot[:, d].max()),
            }
        row["snap_overshoots_more"] = row["snap"]["max_overshoot"] > row["jerk"]["max_overshoot"]
        axes[name] = row
    return {"axes": axes, "summary": result.summary()}


def _comparison_figures(cases: dict[str, ComparisonResult], out: Path, files: list[str]) -> None:
    from ..plotting.trajectory import plot_axis_comparison, plot_paths_3d

    first, second = cases["nodes_0231"], cases["sine_cosine"]
    fig, ax = plot_axis_comparison(first, 0, name="x (= y = z = heading)", unit="m or rad")
    ax.set_title("Nodes [0, 2, 3, 1] at t = [0, 1, 3, 5]")
    _save(fig, out, "fig02_nodes_0231.png", files)
    for d, (name, nodes) in enumerate(
        (("x", "[0, 2, 0, -2]"), ("y", "[0, 1, 0, -1]"), ("z", "[1, 0, -1, 0]"))
    ):
        fig, ax = plot_axis_comparison(second, d, name=name)
        ax.set_title(f"{name} nodes {nodes} at t = [0, 1.5, 4.5, 6]")
        _save(fig, out, f"fig0{3 + d}_sine_cosine_{name}.png", files)
    fig, ax = plot_paths_3d(second, unit="m")
    ax.set_title("Minimum jerk and minimum snap, Eq. 11 nodes")
    _save(fig, out, "fig06_paths_3d.png", files)


def _course_figures(ta, paper_traj, out: Path, files: list[str]) -> None:
    from ..plotting.hoops import plot_course

    ax = plot_course(
        [paper_traj, ta.allocation.trajectory],
        ta.hoops,
        labels=[
            f"paper's times {list(PAPER_NODE_TIMES)} s",
            f"our optimum {np.round(ta.node_times, 4).tolist()} s",
        ],
        waypoints=[PAPER_WAYPOINTS, PAPER_WAYPOINTS],
        title="Minimum snap through the hoops (the paper's nodes)",
    )
    _save(ax.figure, out, "fig07_hoop_course.png", files)
    ax = plot_course(
        [ta.gate.trajectory, ta.allocation.trajectory],
        ta.hoops,
        labels=["gate-aware plan (crossings optimised)", "paper's nodes, our times"],
        waypoints=[ta.gate.waypoints, PAPER_WAYPOINTS],
        title="Gate-aware plan: start, goal and the hoops only",
    )
    _save(ax.figure, out, "fig07b_hoop_course_gates.png", files)


def _flight_figures(pd, pd_tilt, out: Path, files: list[str]) -> None:
    from ..plotting.flight import plot_flight_3d, plot_tracking
    from ..plotting.report import plot_z_error_comparison

    fig, ax = plot_flight_3d(pd, equal=False)
    ax.set_title(
        "PD controller (Eq. 13 gains) on the course helix\n(z axis stretched: the "
        "height error shows)"
    )
    _save(fig, out, "fig08_helix_3d.png", files)
    lo, hi = PAPER["z_error_window_s"]
    figures: tuple[tuple[str, Literal["position", "velocity"]], ...] = (
        ("fig09_position.png", "position"),
        ("fig10_velocity.png", "velocity"),
    )
    for name, quantity in figures:
        fig, axes = plot_tracking(pd, quantity)
        for a in axes:
            a.axvspan(
                lo,
                hi,
                color="0.93",
                zorder=0,
                label=f"{lo:g}-{hi:g} s: where the paper reports the z error",
            )
        axes[0].legend(
            loc="lower center", bbox_to_anchor=(0.5, 1.02), ncol=3, fontsize="small", frameon=False
        )  # above the plot, clear of the curves
        _save(fig, out, name, files)
    fig, ax = plot_z_error_comparison(pd, pd_tilt, window=tuple(PAPER["z_error_window_s"]))
    ax.set_title("Height error on the helix: cause and remedy")
    _save(fig, out, "fig11_z_error.png", files)


def _z_error_budget(pd) -> dict:
    """How large a tilt the paper's 0.1 m would need under the same error dynamics."""
    kp = PDGains().kp_position[2]
    g = PAPER_VEHICLE.gravity
    deficit = float(pd.evidence.vertical_deficit.max())
    needed = PAPER["z_error_m"] * kp  # static part of e'' + kd e' + kp e = d is d / kp
    return {
        "kp_z": kp,
        "max_vertical_deficit_mps2": deficit,
        "static_error_m": deficit / kp,
        "deficit_for_paper_error_mps2": needed,
        "tilt_for_paper_error_deg": float(np.degrees(np.arccos(1.0 - needed / g))),
    }


def _write_json(path: Path, data: dict) -> None:
    """Strict JSON: an undefined number (the paper's KKT residual, say) is ``null``."""
    atomic_write(path, dumps_strict(data, indent=1) + "\n")


def _flights(step, ta, paper_traj, out: Path, files: list[str]) -> dict:
    """Section VI-C and the hoop-course flights, their figures and their numbers."""
    step("flying the helix with the paper's PD controller, as written and tilt-compensated")
    helix = HelixReference()
    pd = helix_pd(reference=helix)  # at rest, as the course simulator starts
    pd_flat = helix_pd(reference=helix, start="flat")
    pd_tilt = helix_pd(tilt_compensation=True, reference=helix)
    step("flying the helix with the geometric controller")
    geo = helix_geometric(reference=helix)
    step("flying the hoop course: paper's times, our optimum, the gate-aware plan")
    course = {
        "paper_times": fly_trajectory(paper_traj, label="hoop course (paper's times)"),
        "optimum": fly_trajectory(ta.allocation.trajectory, label="hoop course (our times)"),
        "gate": fly_trajectory(ta.gate.trajectory, label="hoop course (gate-aware)"),
    }
    step("figures 8-11, results.json and report.md")
    _flight_figures(pd, pd_tilt, out, files)
    return {
        "helix_pd": pd.summary(),
        "helix_pd_flat_start": pd_flat.summary(),
        "helix_pd_tilt": pd_tilt.summary(),
        "helix_geometric": geo.summary(),
        "helix": {
            "radius_m": helix.radius,
            "height_m": helix.height,
            "duration_s": helix.duration,
            "turns": helix.turns,
        },
        "z_error_budget": _z_error_budget(pd),
        "hoop_course_flights": {k: v.summary() for k, v in course.items()},
    }


def reproduce(out_dir, *, progress: Callable[[str], object] | None = None) -> dict:
    """Run Section VI's experiments and write figures, ``results.json`` and ``report.md``.

    Parameters
    ----------
    out_dir : str or Path
        Folder to write into (made if missing; files of the same names are replaced).
    progress : callable, optional
        Called with one line of text (``"[3/9] ..."``) before each step.

    Returns
    -------
    dict
        The content of ``results.json``: ``paper`` (the quoted claims),
        ``comparison.<case>.axes.<axis>.{jerk,snap}.{cost, overshoot, max_overshoot}``
        for the cases ``nodes_0231`` and ``sine_cosine``, ``time_allocation`` (with
        ``node_times``), ``helix_pd``, ``helix_pd_tilt`` and ``helix_geometric``
        (each with ``max_error_m`` and ``rms_error_m``, [x, y, z] m),
        ``helix_pd_flat_start`` (the PD flight started in the flat state instead of at
        rest), ``z_error_budget``, ``hoop_course_flights`` (per trajectory and controller),
        ``files`` and ``run`` (wall and CPU seconds).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall, cpu = time.perf_counter(), time.process_time()
    files: list[str] = []
    step = _Steps(progress, _STEPS)
    step("minimum jerk against minimum snap on the paper's nodes (Eqs. 9-11)")
    cases = {k: compare_orders(w, t) for k, (w, t) in paper_comparison_cases().items()}
    step("figures 2-6")
    _comparison_figures(cases, out, files)
    step("time allocation through the hoops, hypotheses and the gate-aware plan (Sec. VI-B)")
    ta = time_allocation()
    paper_traj = plan(PAPER_WAYPOINTS, PAPER_NODE_TIMES, "snap").trajectory
    step("figure 7")
    _course_figures(ta, paper_traj, out, files)
    results = {
        "paper": PAPER,
        "comparison": {k: _comparison_numbers(r) for k, r in cases.items()},
        "time_allocation": ta.summary(),
        **_flights(step, ta, paper_traj, out, files),
        "files": [*files, "results.json", "report.md"],
        "run": {"wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu},
    }
    text = render_report(results, ta.explanation())
    _write_json(out / "results.json", results)
    atomic_write(out / "report.md", text)
    return results
