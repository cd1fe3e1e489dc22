"""The editor's server: a viser scene and panel wired to an :class:`EditorState`.

Every page open on the server shares one state, one scene and one panel. What a page
sends becomes an edit as it arrives (:mod:`.inputs`), carrying what it needs; one worker
thread applies the edits one at a time in arrival order (:mod:`.edit_queue`), so every
page sees the same states. A run of consecutive moves of one handle is planned once, at
its latest pose. Each version is drawn as soon as it is planned, and its checks (hoop
margins, limits) follow in a second, later message. A refused edit shows its message
on the page and puts the panel back to the current values. Nothing coming from the page names a file: the mission is saved to the path
the server was started with and exports go into that file's folder under a sanitised
name (:mod:`.files`).
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError, QuadtrajError
from . import files, inputs
from .edit_queue import Edit, EditQueue, Outcome
from .flight import Flight, fly
from .panel import build_panel, refresh_checks, refresh_panel, resend_inputs
from .scene import SceneDrawer, wxyz_from_z_axis, z_axis_from_wxyz
from .state import EditorState, Snapshot

__all__: list[str] = []  # nothing here is user API (the names stay importable)

logger = logging.getLogger(__name__)

_PLAYBACK_FPS = 30.0


class Editor:
    """A running editor server (see :func:`quadtraj.edit`).

    Parameters
    ----------
    state : EditorState
    save_path : Path or None
        The one file Save writes (None: saving is refused with a message).
    host : str
        Address to bind, default 127.0.0.1 (this machine only).
    port : int
        Port to bind; 0 picks a free one. A busy port makes viser try the next ones;
        :attr:`port` is the one bound.
    autosave : bool
        Save after every accepted edit (so stopping the server loses nothing).
    """

    def __init__(
        self,
        state: EditorState,
        *,
        save_path: Path | None,
        host: str = "127.0.0.1",
        port: int = 8080,
        autosave: bool = False,
    ) -> None:
        import viser

        self.state = state
        self.autosave = bool(autosave) and save_path is not None
        self.save_path = None if save_path is None else Path(save_path).resolve()
        self.round_trips_ms: list[float] = []  # arrival of an edit -> its curve flushed, ms
        self.check_trips_ms: list[float] = []  # arrival of an edit -> its checks flushed, ms
        self._wp = 0
        self._hoop = 0
        self._arrival = {"wp": (0, 0), "hoop": (0, 0)}  # (index, arrival number)
        self._arrival_lock = threading.Lock()
        self._flight: Flight | None = None
        self._play_stop = threading.Event()
        self._edit: Edit | None = None  # the edit being applied
        self.server = viser.ViserServer(
            host=host, port=port, label="quadtraj editor", verbose=False
        )
        self.server.gui.configure_theme(control_width="large")
        snap = state.snapshot
        self._aim_camera(snap)
        self.drawer = SceneDrawer(self.server.scene)
        stem = self.save_path.stem if self.save_path else "trajectory"
        self.panel = build_panel(self.server.gui, snap, stem)
        self.panel.autosave.value = self.autosave
        self._wp_handle: Any = None  # viser transform controls, made by _sync_handles
        self._hoop_handle: Any = None
        self.drawer.on_node_click = inputs.node_clicked(self)
        inputs.wire_panel(self)
        state.on_change(self._redraw)
        self._redraw(dataclasses.replace(snap, checked=False))
        self._redraw(snap)
        self.queue = EditQueue(self._apply)

    # ------------------------------------------------------------ lifecycle
    @property
    def host(self) -> str:
        return self.server.get_host()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def selected_waypoint(self) -> int:
        """Index of the waypoint the panel edits (the server's, shared by every page)."""
        return self._wp

    @property
    def url(self) -> str:
        host = self.host
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{shown}:{self.port}/"

    def _aim_camera(self, snap: Snapshot) -> None:
        """Start the view from above one side of the path, across its longest extent."""
        pts = snap.curve.position
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        center, size = 0.5 * (lo + hi), max(float(np.linalg.norm(hi - lo)), 1.0)
        xy = pts[:, :2] - pts[:, :2].mean(axis=0)
        along = np.linalg.svd(xy, full_matrices=False)[2][0] if np.any(xy) else np.array([1, 0])
        side = np.array([along[1], -along[0], 0.0])
        right = np.cross(-side, [0.0, 0.0, 1.0])  # on screen; the panel covers the right
        aim = center + 0.3 * size * right
        cam = self.server.initial_camera
        cam.up = (0.0, 0.0, 1.0)
        cam.look_at = aim
        cam.position = aim + size * (0.9 * side + np.array([0.0, 0.0, 0.6]))

    def stop(self) -> None:
        """Stop playback, the edits not yet applied, and the server."""
        self._play_stop.set()
        self.queue.stop()
        self.server.stop()

    # ------------------------------------------------------------ edits
    def arrive(self, name: str, client, coalesce=None, /, *, select=None, **args) -> Edit:
        """Queue the edit ``name(**args)`` behind all that arrived before (any thread).

        ``select=(kind, index)`` also makes ``index`` the selected waypoint (``"wp"``) or
        hoop (``"hoop"``) for the edits that arrive after it. Returns the queued edit.
        """
        if coalesce is not None:  # only a run of one page's own edits of one thing
            coalesce = (getattr(client, "client_id", None), coalesce)
        with self._arrival_lock:
            edit = self.queue.put(Edit(name, args, client, coalesce))
            if select is not None:
                self._arrival[select[0]] = (int(select[1]), edit.seq)
        return edit

    def arrival_selection(self, kind: str) -> int:
        """The waypoint (``"wp"``) or hoop (``"hoop"``) selected as of the last arrival."""
        with self._arrival_lock:
            return self._arrival[kind][0]

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Wait until every edit that arrived has been applied; False on timeout."""
        return self.queue.wait_idle(timeout)

    def _apply(self, edit: Edit) -> Outcome:
        """Apply one edit (on the worker thread); a refusal is shown, not raised."""
        before = self.state.snapshot.version
        selected = (self._wp, self._hoop)
        self._edit = edit
        try:
            getattr(self, "_do_" + edit.name)(**edit.args)
        except QuadtrajError as exc:
            message = " ".join(str(exc).split())
            self._wp, self._hoop = selected
            self._refused(edit.client, message)
            return Outcome(edit, "refused", self.state.snapshot.version, message)
        finally:
            self._edit = None
            with self._arrival_lock:  # the worker's selection, unless a newer one arrived
                for kind, index in (("wp", self._wp), ("hoop", self._hoop)):
                    if self._arrival[kind][1] <= edit.seq:
                        self._arrival[kind] = (index, edit.seq)
        version = self.state.snapshot.version
        if version == before and (self._wp, self._hoop) != selected:
            with self.state.lock:
                self._redraw(self.state.snapshot)  # a new selection: the same version
        if self.panel.error.content:
            self.panel.error.content = ""
            self.server.flush()
        return Outcome(edit, "applied" if version != before else "unchanged", version)

    def _refused(self, client, message: str) -> None:
        logger.info("edit refused: %s", message)
        self.panel.error.content = f"**refused:** {message}"
        if client is not None:
            client.add_notification("edit refused", message, color="red", auto_close_seconds=8.0)
        with self.state.lock, self.server.atomic():
            self._refresh(self.state.snapshot)
            resend_inputs(self.panel)
        self.server.flush()

    def _check_index(self, kind: str, index: int) -> int:
        n = len(self.state.mission.waypoints if kind == "wp" else self.state.mission.hoops)
        if n == 0:
            raise InvalidInputError("the mission has no hoops; add one first")
        if not 0 <= index < n:
            what = "waypoint" if kind == "wp" else "hoop"
            raise InvalidInputError(
                f"`{what} index` must be in [0, {n - 1}]; got {describe(index)}"
            )
        return index

    def _do_select_wp(self, index: int) -> None:
        self._wp = self._check_index("wp", index)

    def _do_select_hoop(self, index: int) -> None:
        self._hoop = self._check_index("hoop", index)

    def _do_set_waypoint(self, index: int, **change) -> None:
        self._wp = self._check_index("wp", index)
        self.state.set_waypoint(index, **change)

    def _do_set_hoop(self, index: int, **change) -> None:
        self._hoop = self._check_index("hoop", index)
        self.state.set_hoop(index, **change)

    def _do_set_order(self, order: str) -> None:
        self.state.set_order(order)

    def _do_show_other(self, on: bool) -> None:
        if bool(on) != self.state.show_other:
            self.state.show_other = bool(on)
            self.state.replan()

    def _do_autosave(self, on: bool) -> None:
        self.autosave = bool(on) and self.save_path is not None
        self.panel.autosave.value = self.autosave

    def _do_allocate(self, **bounds) -> None:
        self.state.allocate(**bounds)

    def _do_fix_times(self) -> None:
        self.state.fix_times()

    def _do_waypoint_action(self, action: str, index: int) -> None:
        st, i = self.state, self._check_index("wp", index)
        if action == "insert after":
            self._wp = i + 1  # drawn so by the edit's redraw
            st.insert_waypoint(i)
        elif action == "delete":
            self._wp = i
            st.delete_waypoint(i)
        elif action in ("up", "down"):
            j = i - 1 if action == "up" else i + 1
            if not 0 <= j < len(st.mission.waypoints):
                raise InvalidInputError(
                    f"waypoint {i} cannot move {action}: it is already "
                    f"{'first' if action == 'up' else 'last'}"
                )
            self._wp = j
            st.move_waypoint(i, j)

    def _do_hoop_action(self, action: str, hoop: int, waypoint: int) -> None:
        st = self.state
        if action == "add":
            self._hoop = len(st.mission.hoops)
            st.add_hoop(st.mission.positions[self._check_index("wp", waypoint)])
        elif action == "delete":
            if not st.mission.hoops:
                raise InvalidInputError("the mission has no hoops to delete")
            st.delete_hoop(self._check_index("hoop", hoop))

    def _do_save(self) -> None:
        self.save()

    def _do_export(self, name: str, label: str) -> None:
        self.export(name, label)

    def _do_fly(self, controller: str) -> None:
        self.fly(controller)

    def _do_play(self) -> None:
        self.play()

    def _do_show_vehicle(self, t: float) -> None:
        if self._flight is not None:
            self._show_vehicle(t)

    # ------------------------------------------------------------ drawing
    def _redraw(self, snap: Snapshot) -> None:
        """Draw ``snap`` (called under the state's lock, twice for every new version).

        A planned version: the curves, nodes, hoops, handles and panel, flushed at once
        (this is when the edit's new curve leaves for the pages). A checked one: the limit
        marks, hoop colours and margins.
        """
        self._wp = min(self._wp, len(snap.mission.waypoints) - 1)
        self._hoop = min(self._hoop, max(len(snap.hoops) - 1, 0))
        if not snap.checked:
            with self.server.atomic():
                self.drawer.draw_plan(snap, self._wp)
                self._sync_handles(snap)
                self._refresh(snap)
                if self._edit is not None and self._edit.client is not None:
                    resend_inputs(self.panel)  # the page that typed may hold an older value
            self.server.flush()
            if self._edit is not None:
                self.round_trips_ms.append(1e3 * (time.perf_counter() - self._edit.arrived))
            return
        with self.server.atomic():
            self.drawer.draw_plan(snap, self._wp)  # the selection may have changed
            self._sync_handles(snap)
            self.drawer.draw_checks(snap)
            self._refresh(snap)
        self.server.flush()
        if self._edit is not None:
            self.check_trips_ms.append(1e3 * (time.perf_counter() - self._edit.arrived))
        if self.autosave and snap.version != self.state.saved_version:
            self.save()

    def _refresh(self, snap: Snapshot) -> None:
        refresh_panel(self.panel, snap, self._wp, self._hoop)
        if snap.checked:
            refresh_checks(self.panel, snap)
        trip = f" · edit→scene {self.round_trips_ms[-1]:.1f} ms" if self.round_trips_ms else ""
        checks = f" · checks {1e3 * snap.check_seconds:.1f} ms" if snap.checked else ""
        saved = "unsaved changes" if self.state.dirty else "saved"
        self.panel.status.content = (
            f"**version {snap.version}** · minimum {snap.curve.name} · "
            f"plan {1e3 * snap.plan_seconds:.1f} ms{trip}{checks} · {saved}"
        )
        where = self.save_path or "no file (start with `quadtraj edit FILE`)"
        self.panel.file.content = f"mission file: `{where}`"

    def _sync_handles(self, snap: Snapshot) -> None:
        """A drag handle on the selected waypoint and one on the selected hoop.

        Only the selected ones carry a handle (each handle costs the page a large part of
        a frame when it renders in software); a click on a node selects it. A handle is
        named by its waypoint or hoop, so a drag always moves the one it was shown on.
        """
        scene, i = self.server.scene, self._wp
        h = self._wp_handle
        if h is None or h.name != f"/waypoints/{i}":
            if h is not None:
                h.remove()
            h = scene.add_transform_controls(
                f"/waypoints/{i}",
                scale=0.3,
                disable_rotations=True,
                position=snap.mission.positions[i],
            )
            h.on_update(inputs.waypoint_dragged(self, i))
            self._wp_handle = h
        _move([h], snap.mission.positions[i : i + 1])
        j, h = self._hoop, self._hoop_handle
        if h is not None and (not snap.hoops or h.name != f"/hoop_handles/{j}"):
            h.remove()
            h = self._hoop_handle = None
        if snap.hoops:
            hoop = snap.hoops[j]
            if h is None:
                h = scene.add_transform_controls(f"/hoop_handles/{j}", scale=0.4)
                h.on_update(inputs.hoop_dragged(self, j))
                self._hoop_handle = h
            _move([h], [hoop.center])
            if not np.allclose(z_axis_from_wxyz(h.wxyz), hoop.normal, rtol=0, atol=1e-9):
                h.wxyz = wxyz_from_z_axis(hoop.normal)

    # ------------------------------------------------------------ file and flight
    def save(self) -> Path:
        """Write the current mission to :attr:`save_path` atomically."""
        if self.save_path is None:
            raise InvalidInputError(
                "no mission file to save to: start the editor with a "
                "file name (quadtraj edit FILE.yaml) or --output FILE"
            )
        with self.state.lock:
            snap = self.state.snapshot
            files.save_mission(snap.mission, self.save_path)
            self.state.mark_saved(snap.version)
            self._refresh(snap)
        self.panel.written.content = f"saved version {snap.version} to `{self.save_path}`"
        return self.save_path

    def export(self, name: str, label: str) -> Path:
        """Export the current trajectory as ``label`` into the mission file's folder."""
        if self.save_path is None:
            raise InvalidInputError(
                "no folder to export into: start the editor with a mission file name"
            )
        traj = self.state.snapshot.curve.trajectory
        path = files.export(traj, self.save_path.parent, name, label)
        self.panel.written.content = f"wrote `{path}` ({label})"
        return path

    def fly(self, controller: str) -> Flight:
        """Simulate the current trajectory and show the flown path and tracking error."""
        self._play_stop.set()
        flight = fly(self.state.snapshot, controller)
        self._flight = flight
        p = self.panel
        with self.server.atomic():
            self.drawer.flight(flight.position)
            p.flight.content = flight.summary() + f"  \n(version {flight.version})"
            p.error_plot.data = (flight.time, flight.error_norm)
            p.flight_time.min = float(flight.time[0])
            p.flight_time.max = float(flight.time[-1])
            p.flight_time.value = float(flight.time[0])
            self._show_vehicle(float(flight.time[0]))
        self.server.flush()
        return flight

    def _show_vehicle(self, t: float) -> None:
        f = self._flight
        assert f is not None  # called only once a flight is shown
        k = int(np.clip(np.searchsorted(f.time, t), 0, len(f.time) - 1))
        self.drawer.vehicle(f.position[k], f.wxyz[k])

    def play(self) -> None:
        """Play the last flight back in real time (in a background thread)."""
        if self._flight is None:
            raise InvalidInputError("nothing to play: press fly first")
        self._play_stop.set()
        stop = self._play_stop = threading.Event()
        flight = self._flight

        def run() -> None:
            t0, start = float(flight.time[0]), time.perf_counter()
            while not stop.is_set():
                t = t0 + time.perf_counter() - start
                if t > flight.time[-1]:
                    break
                self._show_vehicle(t)
                self.panel.flight_time.value = round(t, 2)
                stop.wait(1.0 / _PLAYBACK_FPS)

        threading.Thread(target=run, name="quadtraj-editor-playback", daemon=True).start()


def _move(handles: list, positions) -> None:
    """Set the handles' positions (m) where they differ (compared all at once)."""
    if not handles:
        return
    now = np.array([h.position for h in handles], dtype=float)
    want = np.asarray(positions, dtype=float)
    for k in np.flatnonzero(np.abs(now - want).max(axis=1) > 1e-9):
        handles[k].position = want[k]
