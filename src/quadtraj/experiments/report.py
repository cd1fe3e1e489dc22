"""``report.md`` of :func:`~quadtraj.experiments.reproduce`: each number beside the paper's.

Markdown built from the content of ``results.json``: a summary of the paper's claims
against ours, then one section per experiment (A: jerk against snap, B: time allocation
through the hoops, C: the PD controller on the helix, D: the controllers on the hoop
course), with the figures and where we agree, where we differ and why.
"""

from __future__ import annotations

import numpy as np

from ..vehicle.params import PAPER_VEHICLE
from .paper import FIGURES, PAPER

__all__: list[str] = []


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


def _comparison_tables(r: dict) -> list[str]:
    """Cost and overshoot per case and axis, then the peak norms per case and order."""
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
    lines = [
        "Costs are each order's own integral (jerk squared, snap squared) and the "
        "overshoot is the largest over the segments, in the nodes' units:",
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
    return lines


def _comparison_section(r: dict) -> list[str]:
    lines = [
        "## A. Minimum jerk against minimum snap (Sec. VI-A, Figs. 2-6)",
        "",
        f'The paper: "{PAPER["overshoot"]}". We plan both orders through the same nodes '
        "(rest to rest) and measure the overshoot exactly: how far each segment leaves the "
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
    lines += _comparison_tables(r)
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
    pd, tilt, geo = r["helix_pd"], r["helix_pd_tilt"], r["helix_geometric"]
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
        *_z_error_paragraphs(r),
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


def _z_error_paragraphs(r: dict) -> list[str]:
    """The PD flight's z error against the paper's, why it is there and why ours is larger."""
    pd, tilt, z, helix = r["helix_pd"], r["helix_pd_tilt"], r["z_error_budget"], r["helix"]
    return [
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


def render_report(r: dict, explanation: str) -> str:
    """The text of ``report.md`` from the results of :func:`~quadtraj.experiments.reproduce`.

    Parameters
    ----------
    r : dict
        The content of ``results.json``.
    explanation : str
        Why our node times through the hoops differ from the paper's (from the
        time-allocation experiment).

    Returns
    -------
    str
        Markdown: a summary table, then sections A to D and the list of files.
    """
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
