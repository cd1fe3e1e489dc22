"""The editor's server: a viser scene and panel wired to an :class:`EditorState`.

Every page open on the server shares one state, one scene and one panel; edits from
any page go through the state's lock and apply one at a time. A drag sends many
poses: only the latest pending one per handle is planned (the others are superseded).
A refused edit shows its message on the page and puts the panel back to the current
values. Nothing coming from the page names a file: the mission is saved to the path
the server was started with and exports go into that file's folder under a sanitised
name (:mod:`.files`).
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, QuadtrajError
from . import files
from .flight import Flight, fly
from .panel import build_panel, refresh_panel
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
        self.round_trips_ms: list[float] = []
        self._wp = 0
        self._hoop = 0
        self._flight: Flight | None = None
        self._play_stop = threading.Event()
        self._pending: dict = {}
        self._pending_lock = threading.Lock()
        self._draining = False
        self._edit_started: float | None = None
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
        self._wp_handles: list = []
        self._hoop_handles: list = []
        self._wire_panel()
        state.on_change(self._redraw)
        self._redraw(snap)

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
        """Stop playback and the server."""
        self._play_stop.set()
        self.server.stop()

    # ------------------------------------------------------------ edits
    def _run(self, client, edit) -> bool:
        """Run ``edit()``; on a refusal show the message and restore the panel."""
        self._edit_started = time.perf_counter()
        try:
            edit()
            self._edit_started = None  # an edit that changed nothing drew nothing
            self.panel.error.content = ""
            return True
        except QuadtrajError as exc:
            message = " ".join(str(exc).split())
            logger.info("edit refused: %s", message)
            self.panel.error.content = f"**refused:** {message}"
            if client is not None:
                client.add_notification(
                    "edit refused", message, color="red", auto_close_seconds=8.0
                )
            with self.state.lock:
                self._refresh(self.state.snapshot)
            self.server.flush()
            return False

    def _submit(self, key, client, edit) -> None:
        """Run ``edit`` soon; a newer edit under the same ``key`` supersedes a pending one."""
        with self._pending_lock:
            self._pending[key] = (client, edit)
            if self._draining:
                return
            self._draining = True
        while True:
            with self._pending_lock:
                if not self._pending:
                    self._draining = False
                    return
                key = next(iter(self._pending))
                client, edit = self._pending.pop(key)
            self._run(client, edit)

    # ------------------------------------------------------------ drawing
    def _redraw(self, snap: Snapshot) -> None:
        """Draw ``snap`` (called under the state's lock after every accepted edit)."""
        self._wp = min(self._wp, len(snap.mission.waypoints) - 1)
        self._hoop = min(self._hoop, max(len(snap.hoops) - 1, 0))
        with self.server.atomic():
            self.drawer.clear_hoops(len(snap.hoops))
            self.drawer.draw(snap, self._wp)
            self._sync_handles(snap)
            self._refresh(snap)
        self.server.flush()
        if self._edit_started is not None:
            self.round_trips_ms.append(1e3 * (time.perf_counter() - self._edit_started))
            self._edit_started = None
        if self.autosave and snap.version != self.state.saved_version:
            self.save()

    def _refresh(self, snap: Snapshot) -> None:
        refresh_panel(self.panel, snap, self._wp, self._hoop)
        trip = f" · edit→scene {self.round_trips_ms[-1]:.1f} ms" if self.round_trips_ms else ""
        saved = "unsaved changes" if self.state.dirty else "saved"
        self.panel.status.content = (
            f"**version {snap.version}** · minimum {snap.curve.name} · "
            f"plan {1e3 * snap.plan_seconds:.1f} ms{trip} · {saved}"
        )
        where = self.save_path or "no file (start with `quadtraj edit FILE`)"
        self.panel.file.content = f"mission file: `{where}`"

    def _sync_handles(self, snap: Snapshot) -> None:
        scene = self.server.scene
        w = snap.mission.positions
        if len(self._wp_handles) != len(w):
            for h in self._wp_handles:
                h.remove()
            self._wp_handles = []
            for i in range(len(w)):
                h = scene.add_transform_controls(
                    f"/waypoints/{i}", scale=0.3, disable_rotations=True, position=w[i]
                )
                h.on_update(self._waypoint_dragged(i))
                self._wp_handles.append(h)
        for h, p in zip(self._wp_handles, w, strict=True):
            if not np.allclose(h.position, p, rtol=0, atol=1e-9):
                h.position = p
        if len(self._hoop_handles) != len(snap.hoops):
            for h in self._hoop_handles:
                h.remove()
            self._hoop_handles = []
            for j in range(len(snap.hoops)):
                h = scene.add_transform_controls(f"/hoop_handles/{j}", scale=0.4)
                h.on_update(self._hoop_dragged(j))
                self._hoop_handles.append(h)
        for h, hoop in zip(self._hoop_handles, snap.hoops, strict=True):
            if not np.allclose(h.position, hoop.center, rtol=0, atol=1e-9):
                h.position = hoop.center
            if not np.allclose(z_axis_from_wxyz(h.wxyz), hoop.normal, rtol=0, atol=1e-9):
                h.wxyz = wxyz_from_z_axis(hoop.normal)

    # ------------------------------------------------------------ scene handles
    def _waypoint_dragged(self, i: int):
        def cb(event) -> None:
            if event.client is None:
                return
            pos = np.array(event.target.position, dtype=float)
            self._wp = i
            self._submit(("wp", i), event.client, lambda: self.state.set_waypoint(i, position=pos))

        return cb

    def _hoop_dragged(self, j: int):
        def cb(event) -> None:
            if event.client is None:
                return
            center = np.array(event.target.position, dtype=float)
            normal = z_axis_from_wxyz(event.target.wxyz)
            self._hoop = j
            self._submit(
                ("hoop", j),
                event.client,
                lambda: self.state.set_hoop(j, center=center, normal=normal),
            )

        return cb

    # ------------------------------------------------------------ panel
    def _wire_panel(self) -> None:
        p, st = self.panel, self.state

        def on(handle, make_edit, *, key=None):
            @handle.on_update
            def _(event) -> None:
                if event.client is None:  # our own refresh
                    return
                edit = make_edit(event.target.value)
                if key is None:
                    self._run(event.client, edit)
                else:
                    self._submit(key, event.client, edit)

        def select_wp(v):
            def edit():
                n = len(st.mission.waypoints)
                if not 0 <= int(v) < n:
                    raise InvalidInputError(f"`index` must be in [0, {n - 1}]; got {v!r}")
                self._wp = int(v)
                with st.lock:
                    self._redraw(st.snapshot)

            return edit

        on(p.index, select_wp)
        on(p.position, lambda v: lambda: st.set_waypoint(self._wp, position=v), key="pos")
        on(p.yaw, lambda v: lambda: st.set_waypoint(self._wp, yaw=v), key="yaw")
        on(p.time, lambda v: lambda: st.set_waypoint(self._wp, time=v), key="time")
        on(p.order, lambda v: lambda: st.set_order(v))

        def show_other(v):
            def edit():
                st.show_other = bool(v)
                st.replan()

            return edit

        on(p.show_other, show_other)
        on(p.hoop_center, lambda v: lambda: st.set_hoop(self._hoop, center=v), key="hc")
        on(p.hoop_normal, lambda v: lambda: st.set_hoop(self._hoop, normal=v), key="hn")
        on(p.hoop_radius, lambda v: lambda: st.set_hoop(self._hoop, radius=v), key="hr")

        def select_hoop(v):
            def edit():
                if not st.mission.hoops:
                    raise InvalidInputError("the mission has no hoops; add one first")
                self._hoop = min(max(int(v), 0), len(st.mission.hoops) - 1)
                with st.lock:
                    self._redraw(st.snapshot)

            return edit

        on(p.hoop_index, select_hoop)
        self._wire_buttons()

    def _wire_buttons(self) -> None:
        p, st = self.panel, self.state
        p.waypoint_actions.on_click(
            lambda e: self._run(e.client, self._waypoint_action(e.target.value))
        )
        p.hoop_actions.on_click(lambda e: self._run(e.client, self._hoop_action(e.target.value)))
        p.allocate.on_click(
            lambda e: self._run(
                e.client,
                lambda: st.allocate(
                    k_tau=p.k_tau.value,
                    min_duration=p.min_duration.value,
                    max_duration=p.max_duration.value,
                    tf=p.tf.value or None,
                ),
            )
        )
        p.fix_times.on_click(lambda e: self._run(e.client, st.fix_times))
        p.save.on_click(lambda e: self._run(e.client, self.save))

        @p.autosave.on_update
        def _(event) -> None:
            if event.client is not None:
                self.autosave = bool(event.target.value) and self.save_path is not None
                p.autosave.value = self.autosave

        p.export.on_click(
            lambda e: self._run(e.client, lambda: self.export(p.export_name.value, e.target.value))
        )
        p.fly.on_click(lambda e: self._run(e.client, lambda: self.fly(p.controller.value)))
        p.play.on_click(lambda e: self._run(e.client, self.play))

        @p.flight_time.on_update
        def _(event) -> None:
            if event.client is not None and self._flight is not None:
                self._show_vehicle(float(event.target.value))

    def _waypoint_action(self, action: str):
        st, i = self.state, self._wp

        def edit():
            if action == "insert after":
                st.insert_waypoint(i)
                self._wp = i + 1
            elif action == "delete":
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

        return edit

    def _hoop_action(self, action: str):
        st = self.state

        def edit():
            if action == "add":
                st.add_hoop(st.mission.positions[self._wp])
                self._hoop = len(st.mission.hoops) - 1
            elif action == "delete":
                if not st.mission.hoops:
                    raise InvalidInputError("the mission has no hoops to delete")
                st.delete_hoop(self._hoop)

        return edit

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
