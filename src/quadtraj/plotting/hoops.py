"""3-D figure of a course: trajectories, their nodes and the hoops drawn as circles.

In the manner of the paper's Fig. 7. matplotlib is imported lazily; the functions take
``ax=None`` (a new figure with a 3-D axes is made), return the axes, and never show.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InvalidInputError
from ..planning.hoops import Hoop
from ..polynomial import PiecewisePolynomial
from ._common import pyplot, set_equal_3d

__all__ = ["hoop_circle", "plot_course"]


def hoop_circle(hoop: Hoop, points: int = 100) -> np.ndarray:
    """Points on a hoop's rim, shape (points, 3), metres.

    Parameters
    ----------
    hoop : Hoop
        The hoop.
    points : int, optional
        How many points, the first and the last equal (a closed ring).

    Returns
    -------
    ndarray, shape (points, 3)
    """
    angle = np.linspace(0.0, 2.0 * np.pi, points)
    ring = np.stack([np.cos(angle), np.sin(angle)], axis=1) * hoop.radius
    return hoop.center + ring @ hoop.basis


def course_view(hoops: Sequence[Hoop]) -> tuple[float, float]:
    """A camera ``(elevation, azimuth)`` in degrees that shows every ring open.

    55 degrees in azimuth from the hoops' mean normal and 20 degrees up: the rings are
    not seen edge-on, and the path through them (along the normals) not end-on.
    """
    n = np.mean([h.normal for h in hoops], axis=0)
    return 20.0, float(np.degrees(np.arctan2(n[1], n[0]))) - 55.0


def plot_course(
    trajectories: PiecewisePolynomial | Sequence[PiecewisePolynomial],
    hoops: Sequence[Hoop] = (),
    *,
    labels: Sequence[str] | None = None,
    waypoints: Sequence[np.ndarray] | None = None,
    ax=None,
    samples: int = 400,
    title: str | None = "Trajectory through the hoops",
    view: tuple[float, float] | None = None,
):
    """Draw trajectories through a course of hoops in 3-D with equal axes.

    Parameters
    ----------
    trajectories : PiecewisePolynomial or sequence of them
        Trajectories whose first three axes are x, y, z (metres, world ENU).
    hoops : sequence of Hoop, optional
        Drawn as circles, each with its centre marked.
    labels : sequence of str, optional
        Legend entries, one per trajectory.
    waypoints : sequence of arrays (n, 3), optional
        Nodes to mark, one array per trajectory (e.g. the paper's GUI nodes).
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Axes to draw into; a new figure is made when omitted.
    samples : int, optional
        Evaluation points per trajectory.
    title : str or None, optional
        Axes title.
    view : (elevation, azimuth) in degrees, optional
        The camera. Default with hoops: :func:`course_view`.

    Returns
    -------
    Axes3D
        The axes (``ax.figure`` is the figure).
    """
    plt = pyplot()
    trajs = _checked_trajectories(trajectories, labels)
    if ax is None:
        fig = plt.figure(figsize=(6.5, 5.5))
        ax = fig.add_subplot(projection="3d")
    extent = [
        _draw_trajectory(ax, traj, k, labels, waypoints, samples) for k, traj in enumerate(trajs)
    ]
    extent += [_draw_hoop(ax, hoop, j) for j, hoop in enumerate(hoops)]
    set_equal_3d(ax, np.vstack(extent))
    if view is None and hoops:
        view = course_view(hoops)
    if view is not None:
        ax.view_init(elev=view[0], azim=view[1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    if title:
        ax.set_title(title)
    if labels is not None or hoops or waypoints is not None:
        ax.legend(loc="upper left", fontsize=8)
    return ax


def _checked_trajectories(trajectories, labels) -> list[PiecewisePolynomial]:
    """The trajectories as a list, with one label each when labels are given."""
    trajs = [trajectories] if isinstance(trajectories, PiecewisePolynomial) else list(trajectories)
    if not trajs or not all(isinstance(t, PiecewisePolynomial) for t in trajs):
        raise InvalidInputError("`trajectories` must be PiecewisePolynomial objects")
    if labels is not None and len(labels) != len(trajs):
        raise InvalidInputError(
            f"`labels` must have one entry per trajectory ({len(trajs)}); got {len(labels)}"
        )
    return trajs


def _draw_trajectory(ax, traj, k: int, labels, waypoints, samples: int) -> np.ndarray:
    """Trajectory ``k`` as a line, with its nodes if given; returns the drawn points."""
    t = np.linspace(traj.start_time, traj.end_time, samples)
    p = traj(t)[:, :3]
    ax.plot(p[:, 0], p[:, 1], p[:, 2], label=None if labels is None else labels[k])
    if waypoints is not None and k < len(waypoints):
        w = np.asarray(waypoints[k], dtype=float)[:, :3]
        ax.scatter(
            w[:, 0],
            w[:, 1],
            w[:, 2],
            s=18,
            marker="o",
            color=f"C{k}",
            label="nodes" + ("" if labels is None else f" ({labels[k].split()[0]})"),
        )
    return p


def _draw_hoop(ax, hoop: Hoop, j: int) -> np.ndarray:
    """Hoop ``j`` as a black ring with its centre and name; returns the rim's points."""
    rim = hoop_circle(hoop)
    ax.plot(
        rim[:, 0],
        rim[:, 1],
        rim[:, 2],
        color="k",
        linewidth=2.0,
        label="hoops" if j == 0 else None,
    )
    ax.scatter(*hoop.center, color="k", marker="+", s=30)
    top = hoop.center + np.array([0.0, 0.0, 1.15 * hoop.radius])  # above the ring
    ax.text(*top, f"hoop {j + 1}", fontsize=8, ha="center")
    return rim
