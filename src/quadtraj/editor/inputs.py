"""What the page sends, turned into edits on arrival.

Every callback here is ``async``: viser awaits it on its event loop as the page's
message arrives (a plain callback would run later, on a thread pool, in any order). It
only reads what the edit needs, the new value and the waypoint or hoop selected at that
moment, and queues an :class:`~.edit_queue.Edit`; the server's worker applies the edits
one at a time, in the order they arrived from every page.
"""

from __future__ import annotations

import numpy as np

from .scene import z_axis_from_wxyz

__all__: list[str] = []  # nothing here is user API (the names stay importable)


def wire_panel(editor) -> None:
    """Connect the panel's inputs and buttons to ``editor.arrive`` (see :class:`Editor`)."""
    p, arrive = editor.panel, editor.arrive

    def field(handle, name, key, cast, *, coalesce=True, kind: str | None = "wp"):
        @handle.on_update
        async def _(event) -> None:
            if event.client is None:  # the server's own refresh
                return
            index = editor.arrival_selection(kind) if kind is not None else None
            args = {key: cast(event.target.value)}
            if kind is not None:
                args["index"] = index
            arrive(name, event.client, (name, key, index) if coalesce else None, **args)

    def vector(v):
        return tuple(float(x) for x in v)

    field(p.position, "set_waypoint", "position", vector)
    field(p.yaw, "set_waypoint", "yaw", float)
    field(p.time, "set_waypoint", "time", float)
    field(p.hoop_center, "set_hoop", "center", vector, kind="hoop")
    field(p.hoop_normal, "set_hoop", "normal", vector, kind="hoop")
    field(p.hoop_radius, "set_hoop", "radius", float, kind="hoop")
    field(p.order, "set_order", "order", str, coalesce=False, kind=None)
    field(p.show_other, "show_other", "on", bool, coalesce=False, kind=None)
    field(p.autosave, "autosave", "on", bool, coalesce=False, kind=None)

    def select(handle, kind):
        @handle.on_update
        async def _(event) -> None:
            if event.client is not None:
                index = int(event.target.value)
                arrive(f"select_{kind}", event.client, None, select=(kind, index), index=index)

    select(p.index, "wp")
    select(p.hoop_index, "hoop")
    _wire_buttons(editor)


def _wire_buttons(editor) -> None:
    p, arrive = editor.panel, editor.arrive

    def button(handle, make_args):
        @handle.on_click
        async def _(event) -> None:
            name, args = make_args(event.target.value)
            arrive(name, event.client, None, **args)

    button(
        p.waypoint_actions,
        lambda v: ("waypoint_action", {"action": v, "index": editor.arrival_selection("wp")}),
    )
    button(
        p.hoop_actions,
        lambda v: (
            "hoop_action",
            {
                "action": v,
                "hoop": editor.arrival_selection("hoop"),
                "waypoint": editor.arrival_selection("wp"),
            },
        ),
    )
    button(
        p.allocate,
        lambda _: (
            "allocate",
            {
                "k_tau": float(p.k_tau.value),
                "min_duration": float(p.min_duration.value),
                "max_duration": float(p.max_duration.value),
                "tf": float(p.tf.value) or None,
            },
        ),
    )
    button(p.fix_times, lambda _: ("fix_times", {}))
    button(p.save, lambda _: ("save", {}))
    button(p.export, lambda v: ("export", {"name": str(p.export_name.value), "label": v}))
    button(p.fly, lambda _: ("fly", {"controller": str(p.controller.value)}))
    button(p.play, lambda _: ("play", {}))

    @p.flight_time.on_update
    async def _(event) -> None:
        if event.client is not None:
            arrive("show_vehicle", event.client, ("show_vehicle",), t=float(event.target.value))


def waypoint_dragged(editor, i: int):
    """The on-update callback of waypoint ``i``'s handle: a move of that waypoint."""

    async def cb(event) -> None:
        if event.client is None:
            return
        position = tuple(float(v) for v in np.asarray(event.target.position, dtype=float))
        editor.arrive(
            "set_waypoint",
            event.client,
            ("drag", "wp", i),
            select=("wp", i),
            index=i,
            position=position,
        )

    return cb


def hoop_dragged(editor, j: int):
    """The on-update callback of hoop ``j``'s handle: a move or turn of that hoop."""

    async def cb(event) -> None:
        if event.client is None:
            return
        center = tuple(float(v) for v in np.asarray(event.target.position, dtype=float))
        normal = tuple(float(v) for v in z_axis_from_wxyz(event.target.wxyz))
        editor.arrive(
            "set_hoop",
            event.client,
            ("drag", "hoop", j),
            select=("hoop", j),
            index=j,
            center=center,
            normal=normal,
        )

    return cb


def node_clicked(editor):
    """The on-click callback maker of the node spheres: a click selects waypoint ``i``."""

    def make(i: int):
        async def cb(event) -> None:
            editor.arrive("select_wp", event.client, None, select=("wp", i), index=i)

        return cb

    return make
