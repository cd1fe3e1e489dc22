"""Drawing a :class:`~quadtraj.editor.state.Snapshot` into a viser scene.

World frame ENU with +z up, metres. viser writes orientations as ``wxyz`` quaternions
(scalar first); they are made here, from the hoops' normals, and nowhere else. The
path of the mission's order is coloured by speed (blue slow, through green and yellow,
to red at the peak); the other order is drawn thin and grey; limit violations are
drawn over the path in magenta; hoops are rings, green when passed and red when
missed, with their margin written at the crossing point.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .state import Curve, Snapshot

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: Anchors of the speed colour scale, from 0 to the peak speed (RGB 0..255).
SPEED_COLORS = np.array(
    [[40, 70, 200], [30, 170, 200], [60, 190, 80], [240, 200, 40], [220, 40, 30]], dtype=float
)
_OTHER_COLOR = (150, 150, 150)
_LIMIT_COLOR = (230, 0, 230)
_FLIGHT_COLOR = (255, 140, 0)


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

    Parameters
    ----------
    scene : viser SceneApi
        ``server.scene``.
    """

    def __init__(self, scene) -> None:
        self.scene = scene
        self._handles: dict = {}
        self._vehicle: Any = None  # a viser frame handle, made on first use
        scene.set_up_direction("+z")
        scene.add_grid("/grid", width=10.0, height=10.0, cell_size=0.5, plane="xy")

    def _put(self, name: str, handle) -> None:
        self._handles[name] = handle

    def _drop(self, name: str) -> None:
        handle = self._handles.pop(name, None)
        if handle is not None:
            handle.remove()

    def draw(self, snap: Snapshot, selected_waypoint: int = 0) -> None:
        """Draw the path(s), limit marks, node spheres and hoops of ``snap``."""
        self._path(snap.curve, snap)
        if snap.other is not None:
            self._put(
                "/path/other",
                self.scene.add_line_segments(
                    "/path/other",
                    _segments(snap.other.position),
                    _OTHER_COLOR,
                    thickness=2.0,
                    thickness_units="screen",
                ),
            )
        else:
            self._drop("/path/other")
        self._nodes(snap, selected_waypoint)
        self._hoops(snap)

    def _path(self, curve: Curve, snap: Snapshot) -> None:
        colors = speed_colors(curve.speed)
        self.scene.add_line_segments(
            "/path/main",
            _segments(curve.position),
            _segments(colors),
            thickness=5.0,
            thickness_units="screen",
        )
        marks = snap.limits
        bad = marks.violated_at(curve.time) if marks is not None else np.zeros(0, bool)
        both = bad[:-1] & bad[1:] if bad.size else bad
        if both.any():
            self._put(
                "/path/limits",
                self.scene.add_line_segments(
                    "/path/limits",
                    _segments(curve.position)[both],
                    _LIMIT_COLOR,
                    thickness=9.0,
                    thickness_units="screen",
                ),
            )
        else:
            self._drop("/path/limits")

    def _nodes(self, snap: Snapshot, selected: int) -> None:
        w = snap.mission.positions
        colors = np.tile(np.array([[255, 255, 255]], np.uint8), (len(w), 1))
        if 0 <= selected < len(w):
            colors[selected] = (255, 80, 200)
        self.scene.add_point_cloud(
            "/nodes", w.astype(np.float32), colors, point_size=0.08, point_shape="circle"
        )

    def _hoops(self, snap: Snapshot) -> None:
        check = snap.hoop_check
        for j, hoop in enumerate(snap.hoops):
            passed = check is not None and check.passages[j].passed
            color = (40, 200, 60) if passed else (230, 40, 40)
            verts, faces = torus(hoop.radius, 0.025)
            self._put(
                f"/hoops/{j}/ring",
                self.scene.add_mesh_simple(
                    f"/hoops/{j}/ring",
                    verts,
                    faces,
                    color=color,
                    wxyz=wxyz_from_z_axis(hoop.normal),
                    position=hoop.center,
                ),
            )
            margin = check.margins[j] if check is not None else np.nan
            crossing = None if check is None else check.passages[j].crossing
            p = hoop.center if crossing is None else crossing.point  # passed: it has a crossing
            self._put(
                f"/hoops/{j}/margin",
                self.scene.add_label(
                    f"/hoops/{j}/margin",
                    f"hoop {j}: margin {margin:.3f} m",
                    position=np.asarray(p, dtype=float),
                ),
            )

    def clear_hoops(self, count: int) -> None:
        """Remove the drawings of hoops ``count`` and beyond (after a deletion)."""
        for name in list(self._handles):
            parts = name.strip("/").split("/")
            if parts[0] == "hoops" and int(parts[1]) >= count:
                self._drop(name)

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
