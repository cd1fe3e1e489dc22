"""Drawing a :class:`~quadtraj.editor.state.Snapshot` into a viser scene.

World frame ENU with +z up, metres. viser writes orientations as ``wxyz`` quaternions
(scalar first); they are made here, from the hoops' normals, and nowhere else. The
path of the mission's order is coloured by speed (blue slow, through green and yellow,
to red at the peak); the other order is drawn thin and grey; limit violations are
drawn over the path in magenta; hoops are rings, green when passed and red when
missed, with their margin written at the crossing point.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .state import Snapshot

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: Anchors of the speed colour scale, from 0 to the peak speed (RGB 0..255).
SPEED_COLORS = np.array(
    [[40, 70, 200], [30, 170, 200], [60, 190, 80], [240, 200, 40], [220, 40, 30]], dtype=float
)
_OTHER_COLOR = (150, 150, 150)
_LIMIT_COLOR = (230, 0, 230)
_FLIGHT_COLOR = (255, 140, 0)
_GRID_COLOR = (200, 200, 200)
_NODE_COLOR, _SELECTED_COLOR = (255, 255, 255), (255, 80, 200)
_PASSED, _MISSED, _UNCHECKED = (40, 200, 60), (230, 40, 40), (160, 160, 160)
_TUBE = 0.025  # ring tube radius, m


def speed_colors(speed: np.ndarray, peak: float | None = None) -> np.ndarray:
    """RGB (uint8, shape (..., 3)) for speeds (m/s) on the scale 0 .. ``peak``."""
    s = np.asarray(speed, dtype=float)
    top = float(s.max()) if peak is None else float(peak)
    u = np.clip(s / top, 0.0, 1.0) if top > 0 else np.zeros_like(s)
    x = u * (len(SPEED_COLORS) - 1)
    k = np.minimum(x.astype(int), len(SPEED_COLORS) - 2)
    f = (x - k)[..., None]
    return np.round(SPEED_COLORS[k] * (1 - f) + SPEED_COLORS[k + 1] * f).astype(np.uint8)


def wxyz_from_z_axis(normal) -> np.ndarray:
    """The quaternion (w, x, y, z) of the shortest rotation taking +z onto ``normal``."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ n)
    if c < -1 + 1e-12:  # opposite: half a turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, n)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def z_axis_from_wxyz(wxyz) -> np.ndarray:
    """The image of +z under the rotation (w, x, y, z): a hoop's normal from its handle."""
    w, x, y, z = np.asarray(wxyz, dtype=float) / np.linalg.norm(wxyz)
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def torus(radius: float, tube: float, rings: int = 48, sides: int = 8):
    """Vertices (V, 3) and triangle faces (F, 3) of a ring in the local xy-plane, m."""
    u = np.linspace(0, 2 * np.pi, rings, endpoint=False)
    v = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    r = radius + tube * np.cos(vv)
    verts = np.stack([r * np.cos(uu), r * np.sin(uu), tube * np.sin(vv)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(rings), np.arange(sides), indexing="ij")
    a, b = i * sides + j, ((i + 1) % rings) * sides + j
    c, d = ((i + 1) % rings) * sides + (j + 1) % sides, i * sides + (j + 1) % sides
    faces = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)]).reshape(-1, 3)
    return verts.astype(np.float32), faces.astype(np.uint32)


def _segments(points: np.ndarray) -> np.ndarray:
    return np.stack([points[:-1], points[1:]], axis=1)


class SceneDrawer:
    """Keeps the viser scene in step with the editor's snapshots.

    Every drawing is made once and then changed in place (its points, colours, pose or
    text), so an edit sends a few small update messages instead of new scene nodes. A
    version is drawn in two steps, like the state makes it: :meth:`draw_plan` (the
    curves, the nodes, the hoops where they now are) and :meth:`draw_checks` (limit
    marks, hoop colours and margins).

    Parameters
    ----------
    scene : viser SceneApi
        ``server.scene``.
    """

    def __init__(self, scene) -> None:
        self.scene = scene
        self._handles: dict = {}
        self._radius: dict[int, float] = {}
        self._spheres: list = []
        #: ``on_node_click(i)`` makes the click callback of waypoint ``i``'s sphere.
        self.on_node_click: Callable | None = None
        self._vehicle: Any = None  # a viser frame handle, made on first use
        scene.set_up_direction("+z")
        scene.configure_default_lights(True, cast_shadow=False)  # shadow passes cost frames
        self._grid()

    def _grid(self, half: float = 5.0, cell: float = 0.5) -> None:
        """A floor grid of thin lines in the xy-plane, m (cheaper to render than viser's
        shaded grid, which costs most of a frame in a software-rendered page)."""
        g = np.arange(-half, half + cell / 2, cell)
        ends = np.full_like(g, half)
        xs = np.stack([np.stack([g, -ends, 0 * g], -1), np.stack([g, ends, 0 * g], -1)], 1)
        ys = xs[:, :, [1, 0, 2]]
        self.scene.add_line_segments(
            "/grid",
            np.concatenate([xs, ys]).astype(np.float32),
            _GRID_COLOR,
            thickness=1.0,
            thickness_units="screen",
        )

    def _line(self, name: str, segments: np.ndarray, colors, thickness: float) -> None:
        """Line segments (K, 2, 3) under ``name``: made once, then updated in place."""
        handle = self._handles.get(name)
        if handle is None:
            self._handles[name] = self.scene.add_line_segments(
                name, segments, colors, thickness=thickness, thickness_units="screen"
            )
            return
        handle.points = segments
        handle.colors = np.broadcast_to(np.asarray(colors, np.uint8), segments.shape)
        handle.visible = True

    def _hide(self, name: str) -> None:
        handle = self._handles.get(name)
        if handle is not None:
            handle.visible = False

    def draw_plan(self, snap: Snapshot, selected_waypoint: int = 0) -> None:
        """Draw the path(s), node points and hoop rings of ``snap``."""
        curve = snap.curve
        self._line(
            "/path/main",
            _segments(curve.position),
            _segments(speed_colors(curve.speed)),
            5.0,
        )
        if snap.other is not None:
            self._line("/path/other", _segments(snap.other.position), _OTHER_COLOR, 2.0)
        else:
            self._hide("/path/other")
        self._nodes(snap, selected_waypoint)
        self._rings(snap)

    def draw_checks(self, snap: Snapshot) -> None:
        """Draw the limit marks, hoop colours and margin labels of a checked ``snap``."""
        curve, marks = snap.curve, snap.limits
        bad = marks.violated_at(curve.time) if marks is not None else np.zeros(0, bool)
        both = bad[:-1] & bad[1:] if bad.size else bad
        if both.any():
            self._line("/path/limits", _segments(curve.position)[both], _LIMIT_COLOR, 9.0)
        else:
            self._hide("/path/limits")
        check = snap.hoop_check
        for j, hoop in enumerate(snap.hoops):
            passed = check is not None and check.passages[j].passed
            self._handles[f"/hoops/{j}/ring"].color = _PASSED if passed else _MISSED
            margin = check.margins[j] if check is not None else np.nan
            crossing = None if check is None else check.passages[j].crossing
            p = hoop.center if crossing is None else crossing.point  # passed: it has a crossing
            text = f"hoop {j}: margin {margin:.3f} m"
            label = self._handles.get(f"/hoops/{j}/margin")
            if label is None:
                label = self.scene.add_label(f"/hoops/{j}/margin", text)
                self._handles[f"/hoops/{j}/margin"] = label
            label.text = text
            label.position = np.asarray(p, dtype=float)

    def _nodes(self, snap: Snapshot, selected: int) -> None:
        """A small sphere per waypoint (the selected one magenta); a click selects it."""
        w = snap.mission.positions
        while len(self._spheres) > len(w):
            self._spheres.pop().remove()
        for i in range(len(self._spheres), len(w)):
            sphere = self.scene.add_icosphere(
                f"/nodes/{i}", 0.05, _NODE_COLOR, subdivisions=1, cast_shadow=False
            )
            if self.on_node_click is not None:
                sphere.on_click(self.on_node_click(i))
            self._spheres.append(sphere)
        for i, sphere in enumerate(self._spheres):
            sphere.position = w[i]
            sphere.color = _SELECTED_COLOR if i == selected else _NODE_COLOR

    def _rings(self, snap: Snapshot) -> None:
        """Hoop rings where the hoops now are (coloured by the last check until checked)."""
        for j in [j for j in self._radius if j >= len(snap.hoops)]:  # deleted hoops
            for part in ("ring", "margin"):
                handle = self._handles.pop(f"/hoops/{j}/{part}", None)
                if handle is not None:
                    handle.remove()
            del self._radius[j]
        for j, hoop in enumerate(snap.hoops):
            name = f"/hoops/{j}/ring"
            ring = self._handles.get(name)
            if ring is None:
                verts, faces = torus(hoop.radius, _TUBE)
                ring = self.scene.add_mesh_simple(
                    name, verts, faces, color=_UNCHECKED, cast_shadow=False
                )
                self._handles[name] = ring
            elif self._radius[j] != hoop.radius:
                ring.vertices = torus(hoop.radius, _TUBE)[0]
            self._radius[j] = hoop.radius
            ring.wxyz = wxyz_from_z_axis(hoop.normal)
            ring.position = np.asarray(hoop.center, dtype=float)

    def flight(self, position: np.ndarray) -> None:
        """The flown path (S, 3), m."""
        self.scene.add_line_segments(
            "/flight/path",
            _segments(position),
            _FLIGHT_COLOR,
            thickness=3.0,
            thickness_units="screen",
        )

    def vehicle(self, position, wxyz) -> None:
        """The vehicle marker at ``position`` (m) with attitude ``wxyz``."""
        if self._vehicle is None:
            self._vehicle = self.scene.add_frame(
                "/flight/vehicle", axes_length=0.25, axes_radius=0.015
            )
        self._vehicle.position = np.asarray(position, dtype=float)
        self._vehicle.wxyz = np.asarray(wxyz, dtype=float)
