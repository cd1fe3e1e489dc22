"""The editor's side panel: its viser GUI elements, made once and refreshed per snapshot.

The panel edits one selected waypoint and one selected hoop at a time (picked by index,
or by dragging its handle in the scene); a table lists every waypoint. The elements are
shared by every page open on the server, so all pages show the same values.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .files import EXPORTS
from .flight import CONTROLLERS
from .state import Snapshot

__all__: list[str] = []  # nothing here is user API (the names stay importable)


def build_panel(gui, snap: Snapshot, export_stem: str) -> SimpleNamespace:
    """Create every element; returns them by name."""
    p = SimpleNamespace()
    p.status = gui.add_markdown("")
    p.error = gui.add_markdown("")
    _waypoint_folder(gui, p, snap)
    _table_folder(gui, p)
    _planning_folder(gui, p, snap)
    _timing_folder(gui, p, snap)
    _hoops_folder(gui, p, snap)
    _fly_folder(gui, p)
    _file_folder(gui, p, export_stem)
    return p


def _waypoint_folder(gui, p, snap: Snapshot) -> None:
    """The selected waypoint: index, position, yaw, node time and its actions."""
    with gui.add_folder("Waypoint"):
        n = len(snap.mission.waypoints)
        p.index = gui.add_number("index", 0, min=0, max=n - 1, step=1)
        p.position = gui.add_vector3("x, y, z (m)", (0.0, 0.0, 0.0), step=0.001)
        p.yaw = gui.add_number("yaw (rad)", 0.0, step=0.001, disabled=not snap.mission.has_yaw)
        p.time = gui.add_number("node time (s)", 0.0, step=0.001)
        p.waypoint_actions = gui.add_button_group("", ("insert after", "delete", "up", "down"))


def _table_folder(gui, p) -> None:
    """The table of every waypoint (collapsed at first)."""
    with gui.add_folder("Waypoints", expand_by_default=False):
        p.table = gui.add_markdown("")


def _planning_folder(gui, p, snap: Snapshot) -> None:
    """The minimised order and the legends of speed and limits."""
    with gui.add_folder("Planning"):
        p.order = gui.add_dropdown(
            "minimise",
            ("snap", "jerk"),
            initial_value="jerk" if snap.mission.order == 3 else "snap",
        )
        p.show_other = gui.add_checkbox("also show the other", True)
        p.speed_legend = gui.add_markdown("")
        p.limits = gui.add_markdown("")


def _timing_folder(gui, p, snap: Snapshot) -> None:
    """The time-allocation settings and buttons, from the mission's timing."""
    with gui.add_folder("Timing"):
        p.timing = gui.add_markdown("")
        t = snap.mission.timing
        lo = min(t.min_duration) if t.min_duration else 0.5
        hi = max(t.max_duration) if t.max_duration else 5.0
        p.k_tau = gui.add_number(
            "K_tau", t.k_tau if t.k_tau is not None else 1.0, min=0.0, step=0.01
        )
        p.min_duration = gui.add_number("min segment (s)", lo, min=0.001, step=0.01)
        p.max_duration = gui.add_number("max segment (s)", hi, min=0.001, step=0.01)
        p.tf = gui.add_number("end time tf (s, 0 = free)", t.tf or 0.0, min=0.0, step=0.01)
        p.allocate = gui.add_button("allocate times")
        p.fix_times = gui.add_button("fix these times")


def _hoops_folder(gui, p, snap: Snapshot) -> None:
    """The selected hoop: index, centre, normal, radius, actions and margins."""
    with gui.add_folder("Hoops"):
        p.hoop_index = gui.add_number(
            "hoop", 0, min=0, max=max(len(snap.mission.hoops) - 1, 0), step=1
        )
        p.hoop_center = gui.add_vector3("centre (m)", (0.0, 0.0, 0.0), step=0.001)
        p.hoop_normal = gui.add_vector3("normal", (0.0, 0.0, 1.0), step=0.001)
        p.hoop_radius = gui.add_number("radius (m)", 0.5, min=0.001, step=0.01)
        p.hoop_actions = gui.add_button_group("", ("add", "delete"))
        p.hoop_margins = gui.add_markdown("")


def _fly_folder(gui, p) -> None:
    """The controller, the fly and play buttons and the tracking-error plot."""
    with gui.add_folder("Fly"):
        p.controller = gui.add_dropdown("controller", CONTROLLERS)
        p.fly = gui.add_button("fly")
        p.play = gui.add_button("play")
        p.flight_time = gui.add_slider("t (s)", 0.0, 1.0, 0.01, 0.0)
        p.flight = gui.add_markdown("not flown yet")
        p.error_plot = gui.add_uplot(
            (np.zeros(2), np.zeros(2)),
            ({"label": "t (s)"}, {"label": "|error| (m)", "stroke": "red"}),
            title="tracking error",
            aspect=2.0,
            scales={"x": {"time": False}},
        )


def _file_folder(gui, p, export_stem: str) -> None:
    """Saving the mission and the exports."""
    with gui.add_folder("File"):
        p.file = gui.add_markdown("")
        p.save = gui.add_button("save mission")
        p.autosave = gui.add_checkbox("save after every edit", False)
        p.export_name = gui.add_text("export name", export_stem)
        p.export = gui.add_button_group("export", tuple(EXPORTS))
        p.written = gui.add_markdown("")


def waypoint_table(snap: Snapshot) -> str:
    """A markdown table of the waypoints and node times."""
    yaw = snap.mission.has_yaw
    head = "| # | x | y | z |" + (" yaw |" if yaw else "") + " t (s) |"
    rule = "|---" * (5 + yaw) + "|"
    rows = [
        f"| {i} | " + " | ".join(f"{v:.3f}" for v in w) + f" | {snap.times[i]:.3f} |"
        for i, w in enumerate(snap.mission.waypoints)
    ]
    return "\n".join([head, rule, *rows])


def refresh_panel(p: SimpleNamespace, snap: Snapshot, wp: int, hoop: int) -> None:
    """Set the elements from ``snap``, with waypoint ``wp`` and hoop ``hoop`` selected
    (all but the checks' results: :func:`refresh_checks`).

    viser sends only the elements whose value changed.
    """
    m = snap.mission
    p.index.max = len(m.waypoints) - 1
    p.index.value = wp
    p.position.value = tuple(float(v) for v in m.waypoints[wp][:3])
    if m.has_yaw:
        p.yaw.value = float(m.waypoints[wp][3])
    p.time.value = float(snap.times[wp])
    p.table.content = waypoint_table(snap)
    peak = float(snap.curve.speed.max())
    p.speed_legend.content = (
        f"path coloured by speed: blue 0 → red {peak:.2f} m/s  \n"
        f"cost ({snap.curve.name}) {snap.curve.cost:.6g}"
        + (
            f"; grey: minimum {snap.other.name}, cost {snap.other.cost:.6g}"
            if snap.other is not None
            else ""
        )
    )
    p.timing.content = (
        f"timing: **{snap.timing}**, node times " + ", ".join(f"{t:.3f}" for t in snap.times) + " s"
    )
    p.hoop_index.max = max(len(m.hoops) - 1, 0)
    if m.hoops:
        h = snap.hoops[hoop]
        p.hoop_index.value = hoop
        p.hoop_center.value = tuple(float(v) for v in h.center)
        p.hoop_normal.value = tuple(float(v) for v in h.normal)
        p.hoop_radius.value = float(h.radius)


def refresh_checks(p: SimpleNamespace, snap: Snapshot) -> None:
    """Set the limits line and the hoop margins from a checked ``snap``."""
    p.limits.content = (
        "limits: not checked (this quadtraj has no limits check)"
        if snap.limits is None
        else f"limits: {snap.limits.note} (magenta on the path)"
    )
    if snap.hoop_check is not None:
        p.hoop_margins.content = "  \n".join(
            f"hoop {j}: {'passed' if ps.passed else '**missed**'}, margin {ps.best_margin if ps.crossing is None else ps.crossing.margin:.3f} m"
            + ("" if ps.crossing is None else f" at t = {ps.crossing.time:.3f} s")
            for j, ps in enumerate(snap.hoop_check.passages)
        )
    else:
        p.hoop_margins.content = "no hoops"


def resend_inputs(p: SimpleNamespace) -> None:
    """Send the inputs' values to every page again, even those the server thinks unchanged.

    A page's own edit makes the server's copy of a field equal to what the page typed, so
    viser sends nothing back; but an update the server sent before that edit arrived can
    still reach the page after the typing and leave it showing the older value. Setting
    a different value and then the value again (inside one ``server.atomic()`` block, so
    only the last reaches the pages) sends each field's value to every page.
    """
    for h in (p.index, p.position, p.yaw, p.time, p.hoop_index, p.hoop_center, p.hoop_normal):
        value = h.value
        h.value = tuple(v + 1.0 for v in value) if isinstance(value, tuple) else value + 1
        h.value = value
    radius = p.hoop_radius.value
    p.hoop_radius.value = radius + 1.0
    p.hoop_radius.value = radius
