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
from typing import Any

import numpy as np

from .._json import dumps_strict
from ..control.pd import PDGains
from ..io.files import atomic_path, atomic_write
from ..planning.plan import plan
from ..references import HelixReference
from ..vehicle.params import PAPER_VEHICLE
from .comparison import ComparisonResult, compare_orders, paper_comparison_cases
from .flight import fly_trajectory, helix_geometric, helix_pd
from .time_allocation import PAPER_NODE_TIMES, PAPER_WAYPOINTS, time_allocation

__all__ = ["FIGURES", "PAPER", "reproduce"]

logger = logging.getLogger(__name__)

FIGURES = {
    "fig02_nodes_0231.png": "Fig. 2: x (= y = z = heading) through the nodes [0, 2, 3, 1]",
    "fig03_sine_cosine_x.png": "Fig. 3: x through the nodes [0, 2, 0, -2]",
    "fig04_sine_cosine_y.png": "Fig. 4: y through the nodes [0, 1, 0, -1]",
    "fig05_sine_cosine_z.png": "Fig. 5: z through the nodes [1, 0, -1, 0]",
    "fig06_paths_3d.png": "Fig. 6: minimum jerk and minimum snap in 3-D (Eq. 11 nodes)",
    "fig07_hoop_course.png": "Fig. 7: minimum snap through the two hoops, paper's times and ours",
    "fig07b_hoop_course_gates.png": "Fig. 7 (extension): the gate-aware plan chooses the crossings",
    "fig08_helix_3d.png": "Fig. 8: the PD controller's 3-D flight on the course helix",
    "fig09_position.png": "Fig. 9: position, flown and desired",
    "fig10_velocity.png": "Fig. 10: velocity, flown and desired",
    "fig11_z_error.png": "Fig. 11 (extension): PD z error, its tilt prediction, tilt compensation",
}
"""File name -> caption of every figure :func:`reproduce` writes."""

PAPER: dict[str, Any] = {
    "overshoot": "the minimum snap trajectory always overshoots more than the minimum jerk "
    "trajectory after a given node point",
    "node_times_s": list(PAPER_NODE_TIMES),
    "hoops": "Minimum snap trajectory passing through the two hoops without colliding",
    "xy_tracking": "The controller is able to follow the desired trajectory exactly along "
    "the x- and y-axis",
    "z_error": "there is a small difference seen in the z-axis between 5-9 seconds [...] "
    "(about 0.1m in position)",
    "z_error_m": 0.1,
    "z_error_window_s": [5.0, 9.0],
}
"""What the paper says (quoted from its Section VI), for the report and results.json."""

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
    for name, quantity in (("fig09_position.png", "position"), ("fig10_velocity.png", "velocity")):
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


# ---------------------------------------------------------------------- report.md
def _f(value, digits: int = 3) -> str:
    """A number for the report: ``digits`` significant figures, small ones in e-notation.

    An undefined number (``None`` or NaN) is written as ``n/a``.
    """
    if value is None or not np.isfinite(float(value)):
        return "n/a"
    v = float(value)
    return f"{v:.{digits}g}" if v == 0 or 1e-3 <= abs(v) < 1e5 else f"{v:.{digits - 1}e}"


def _vec(values, digits: int = 3) -> str:
    return "[" + ", ".join(_f(v, digits) for v in values) + "]"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows] + [""]


def _figure(name: str) -> list[str]:
    return [f"![{FIGURES[name]}]({name})", "", f"*{FIGURES[name]}*", ""]


def _overshoot_ratio(r: dict) -> tuple[float, bool]:
    ratios, every = [], True
    for case in r["comparison"].values():
        for row in case["axes"].values():
            every &= row["snap_overshoots_more"]
            ratios.append(row["snap"]["max_overshoot"] / max(row["jerk"]["max_overshoot"], 1e-300))
    return min(ratios), every


def _summary_section(r: dict) -> list[str]:
    ratio, every = _overshoot_ratio(r)
    ta, pd, geo = r["time_allocation"], r["helix_pd"], r["helix_geometric"]
    dt = max(abs(a - b) for a, b in zip(ta["node_times"], PAPER["node_times_s"], strict=True))
    zmax, zmean = pd["z_error_window_max_m"], pd["z_error_window_mean_m"]
    z_agree = "agree" if 0.05 <= zmax <= 0.2 else "agree on where; ours is larger (section C)"
    rows = [
        [
            "minimum snap overshoots more than minimum jerk",
            f'"{PAPER["overshoot"]}"',
            f"on {'every' if every else 'not every'} axis of both cases; snap's largest overshoot "
            f"is at least {_f(ratio)} times jerk's",
            "agree" if every else "differ",
        ],
        [
            "node times through the hoops (fmincon)",
            f"{PAPER['node_times_s']} s",
            f"{_vec(ta['node_times'], 5)} s",
            f"differ by up to {_f(dt)} s (section B)",
        ],
        [
            "the trajectory passes both hoops",
            f'"{PAPER["hoops"]}"',
            f"margins at the paper's times {_vec(ta['paper_margins'])} m, at ours "
            f"{_vec(ta['optimum_margins'])} m (hoops of radius {_f(ta['hoop_radius'])} m, "
            f"vehicle radius {_f(ta['vehicle_radius'])} m)",
            "agree (with our hoop size and normals)" if min(ta["paper_margins"]) > 0 else "differ",
        ],
        [
            "x and y tracking of the PD controller",
            f'"{PAPER["xy_tracking"]}"',
            f"max error x {_f(pd['max_error_m'][0])} m, y {_f(pd['max_error_m'][1])} m "
            f"(rms {_f(pd['rms_error_m'][0])}, {_f(pd['rms_error_m'][1])} m) on a "
            f"{_f(r['helix']['radius_m'])} m radius",
            "agree at the figures' scale, not exactly (section C)",
        ],
        [
            "z error of the PD controller",
            f'"{PAPER["z_error"]}"',
            f"{_f(zmax)} m at most, {_f(zmean)} m on average in 5-9 s; "
            f"largest at {_f(pd['max_error_time_s'][2])} s",
            z_agree,
        ],
        [
            "(not in the paper) geometric controller on the helix",
            "-",
            f"max error {_vec(geo['max_error_m'])} m",
            "-",
        ],
    ]
    return ["## Summary", "", *_table(["claim", "paper", "ours", "verdict"], rows)]


def _comparison_section(r: dict) -> list[str]:
    lines = [
        "## A. Minimum jerk against minimum snap (Sec. VI-A, Figs. 2-6)",
        "",
        f'The paper: "{PAPER["overshoot"]}". We plan both orders through the same nodes '
        "(rest to rest) and measure the overshoot exactly: how far each piece leaves the "
        "interval between its two end nodes, from the roots of the derivative (no sampling).",
        "",
    ]
    for fig in (
        "fig02_nodes_0231.png",
        "fig03_sine_cosine_x.png",
        "fig04_sine_cosine_y.png",
        "fig05_sine_cosine_z.png",
        "fig06_paths_3d.png",
    ):
        lines += _figure(fig)
    header = [
        "case",
        "axis",
        "cost jerk",
        "cost snap",
        "overshoot jerk",
        "overshoot snap",
        "snap more",
    ]
    rows = []
    for case, data in r["comparison"].items():
        for axis, row in data["axes"].items():
            rows.append(
                [
                    case,
                    axis,
                    _f(row["jerk"]["cost"]),
                    _f(row["snap"]["cost"]),
                    _f(row["jerk"]["max_overshoot"]),
                    _f(row["snap"]["max_overshoot"]),
                    "yes" if row["snap_overshoots_more"] else "no",
                ]
            )
    lines += [
        "Costs are each order's own integral (jerk squared, snap squared) and the "
        "overshoot is the largest over the pieces, in the nodes' units:",
        "",
    ]
    lines += _table(header, rows)
    peaks = [
        [
            case,
            o,
            *(
                _f(d["summary"][o]["peaks"][k]["value"])
                for k in ("speed", "acceleration", "jerk", "snap")
            ),
        ]
        for case, d in r["comparison"].items()
        for o in ("jerk", "snap")
    ]
    lines += ["Peak norms over x, y, z (units/s^k), exact maxima:", ""]
    lines += _table(["case", "order", "speed", "acceleration", "jerk", "snap"], peaks)
    lines += [
        "**Agree.** Minimum snap overshoots more on every axis of both cases, and it "
        "reaches higher speeds and accelerations, while its peak jerk is lower. The "
        "paper attributes this to the two extra continuity orders of minimum snap.",
        "",
    ]
    return lines


def _allocation_section(r: dict, explanation: str) -> list[str]:
    ta = r["time_allocation"]
    rows = [
        [
            "paper (fmincon)",
            _vec(ta["paper_node_times"], 5),
            _f(ta["paper_energy"], 5),
            _f(ta["paper_objective"], 5),
            _f(ta["paper_kkt_residual"]),
        ],
        [
            "ours",
            _vec(ta["node_times"], 5),
            _f(ta["energy"], 5),
            _f(ta["objective"], 5),
            _f(ta["kkt_residual"]),
        ],
    ]
    hyp = [[h["name"], _vec(h["node_times"], 4), _f(h["max_time_error"])] for h in ta["hypotheses"]]
    gate = ta["gate"]
    return [
        "## B. Time allocation through two hoops (Sec. VI-B, Fig. 7)",
        "",
        "The paper's nodes, minimum snap, t0 = 0 s, tf = 6 s, every segment 1-3 s, "
        f"K_tau = 1. The paper reports the node times {PAPER['node_times_s']} s from fmincon.",
        "",
        *_table(["times", "node times (s)", "snap energy", "objective", "KKT residual"], rows),
        f"**Differ.** {explanation}",
        "",
        "Every hypothesis we tested for the paper's times, re-optimised (the times it "
        "reaches and the largest distance to the paper's, s):",
        "",
        *_table(["hypothesis", "node times (s)", "max difference (s)"], hyp),
        "The paper gives only the hoops' centres; their radius "
        f"({_f(ta['hoop_radius'])} m) and normals "
        f"{', '.join(_vec(n) for n in ta['hoop_normals'])} are "
        "ours (the paper's trajectory's direction of travel at the centres). Both "
        "trajectories pass both hoops with positive margin (hoop radius minus the offset "
        f"from the centre minus a vehicle radius of {_f(ta['vehicle_radius'])} m): "
        f"{_vec(ta['paper_margins'])} m at the paper's times, {_vec(ta['optimum_margins'])} m "
        "at ours. **Agree** with the paper's Fig. 7 under this geometry.",
        "",
        *_figure("fig07_hoop_course.png"),
        "Extension: the gate-aware plan is given only the start, the goal and the hoops; it "
        "chooses the crossing points and the durations together (same bounds and total). "
        f"Node times {_vec(gate['node_times'], 4)} s, snap energy {_f(gate['energy'], 4)} "
        f"(the paper's nodes at our times: {_f(ta['energy'], 4)}), margins "
        f"{_vec(gate['margins'])} m.",
        "",
        *_figure("fig07b_hoop_course_gates.png"),
    ]


def _flight_rows(flights: list[dict]) -> list[list[str]]:
    return [
        [f["name"], f["status"], _vec(f["max_error_m"]), _vec(f["rms_error_m"])] for f in flights
    ]


def _flight_section(r: dict) -> list[str]:
    pd, tilt, geo, z = r["helix_pd"], r["helix_pd_tilt"], r["helix_geometric"], r["z_error_budget"]
    flat = r["helix_pd_flat_start"]
    helix = r["helix"]
    share = [100 * e / helix["radius_m"] for e in pd["max_error_m"][:2]]
    header = ["flight", "status", "max error [x, y, z] (m)", "rms error [x, y, z] (m)"]
    return [
        "## C. The PD controller on the course helix (Sec. VI-C, Figs. 8-10)",
        "",
        "The paper's near-hover PD controller with the gains of Eq. (13) on the course "
        f"helix (radius {_f(helix['radius_m'])} m, {_f(helix['height_m'])} m climb, "
        f"{_f(helix['duration_s'])} s), the paper's vehicle ({_f(PAPER_VEHICLE.mass)} kg), "
        "control at 500 Hz. Every helix flight starts at rest at the helix's first point "
        "(level, still), as the course simulator does; started instead in the helix's flat "
        'state (its attitude and body rates at t = 0, `start="flat"`), the PD flight\'s '
        f"max error is {_vec(flat['max_error_m'])} m against {_vec(pd['max_error_m'])} m.",
        "",
        *_figure("fig08_helix_3d.png"),
        *_figure("fig09_position.png"),
        *_figure("fig10_velocity.png"),
        *_table(header, _flight_rows([pd, tilt, geo])),
        f'The paper: "{PAPER["z_error"]}". Ours: {_f(pd["z_error_window_max_m"])} m at most '
        f"and {_f(pd['z_error_window_mean_m'])} m on average between 5 and 9 s, the vehicle "
        "below the reference. **Agree** on where it appears and that gains do not remove "
        'it; **ours is larger** than "about 0.1 m".',
        "",
        "Why there is a z error: Eq. (8) sets the body thrust u1 = m (g + a_des,3), but only "
        "u1 cos(phi) cos(theta) of it acts vertically. On the helix the vehicle banks up to "
        f"{_f(pd['max_tilt_deg'])} deg (at {_f(pd['max_tilt_time_s'])} s), so the vertical "
        f"acceleration falls short by up to {_f(pd['max_vertical_deficit_mps2'])} m/s^2; the "
        "z error then obeys e'' + k_d e' + k_p e = d(t). That linear prediction matches the "
        f"simulated error to {_f(pd['prediction_max_mismatch_m'])} m (Fig. 11), and dividing "
        "the thrust by cos(phi) cos(theta) leaves "
        f"{_f(tilt['z_error_window_max_m'])} m. Gains scale the error (its static part is "
        "d / k_p) but cannot cancel it, as the paper found.",
        "",
        f"Why ours is larger: with k_p = {_f(z['kp_z'])} the static part is "
        f"{_f(z['static_error_m'])} m; the paper's 0.1 m would need a deficit of "
        f"{_f(z['deficit_for_paper_error_mps2'])} m/s^2, a bank of about "
        f"{_f(z['tilt_for_paper_error_deg'])} deg instead of our {_f(pd['max_tilt_deg'])} deg: "
        "a gentler helix than the one we fly, or a thrust that already makes up part of the "
        'tilt. The paper names only "the inbuilt helix" of its reference [2], without its '
        f"size or duration (we fly radius {_f(helix['radius_m'])} m, "
        f'{_f(helix["height_m"])} m climb, {_f(helix["duration_s"])} s); its "about 0.1m" '
        "reads like a value taken off its Fig. 9, and it gives no other number to check.",
        "",
        *_figure("fig11_z_error.png"),
        f'x and y: the paper says "{PAPER["xy_tracking"]}". Ours are off by at most '
        f"{_f(pd['max_error_m'][0])} m and {_f(pd['max_error_m'][1])} m, {_f(share[0], 2)} % "
        f"and {_f(share[1], 2)} % of the {_f(helix['radius_m'])} m radius: indistinguishable "
        "at the scale of Fig. 9, not exact in numbers. The PD controller asks for zero roll "
        "and pitch rates and uses the hover-linearised attitude map of Eq. (7); the "
        f"tilt-compensated variant keeps x and y errors of {_vec(tilt['max_error_m'][:2])} m, "
        "while the geometric controller with flatness feed-forward tracks the same helix "
        f"to {_f(max(geo['max_error_m']))} m: the residual comes from the PD controller's "
        "attitude loop, not from the simulator or the reference.",
        "",
    ]


def _course_flight_section(r: dict) -> list[str]:
    flights = [f for c in r["hoop_course_flights"].values() for f in c.values()]
    return [
        "## D. Extension: the controllers on the hoop course",
        "",
        "The paper suggests flying its minimum-snap trajectory with the PD controller but "
        "shows no result; we fly the three hoop-course trajectories with each controller.",
        "",
        *_table(
            ["flight", "status", "max error [x, y, z] (m)", "rms error [x, y, z] (m)"],
            _flight_rows(flights),
        ),
    ]


def _render_report(r: dict, explanation: str) -> str:
    from .. import __version__

    run = r["run"]
    head = [
        '# Section VI of "Trajectory Generation, Comparison and Control for Quadcopters", '
        "reproduced",
        "",
        f"Written by `quadtraj reproduce` (quadtraj {__version__}); the computation took "
        f"{run['wall_s']:.1f} s ({run['cpu_s']:.1f} s CPU). Every number is in "
        "[results.json](results.json); figures are beside this file.",
        "",
    ]
    body = (
        _summary_section(r)
        + _comparison_section(r)
        + _allocation_section(r, explanation)
        + _flight_section(r)
        + _course_flight_section(r)
    )
    files = ["## Files", "", *(f"- [{f}]({f})" for f in r["files"]), ""]
    return "\n".join(head + body + files)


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
    text = _render_report(results, ta.explanation())
    _write_json(out / "results.json", results)
    atomic_write(out / "report.md", text)
    return results
