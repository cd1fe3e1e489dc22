"""Figures of simulated flights: the 3-D path and comparisons with the reference.

The paper's Figs. 8-10 are :func:`plot_flight_3d`, :func:`plot_tracking` with
``quantity="position"`` and with ``quantity="velocity"``. Every function takes a
:class:`~quadtraj.sim.SimulationResult` (or anything with a ``simulation`` attribute
holding one, such as the experiments' results), accepts existing axes, returns its
figure and axes, and never shows a window. matplotlib is imported on first use;
:func:`animate_flight` also needs Pillow.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ..io.files import atomic_path
from ..vehicle.rotations import quat_to_rotation
from ._common import pyplot, set_equal_3d

__all__ = ["animate_flight", "plot_flight_3d", "plot_position_error", "plot_tracking"]

_AXES = ("x", "y", "z")


def _sim(result):
    sim = getattr(result, "simulation", result)
    if not hasattr(sim, "state") or not hasattr(sim, "desired"):
        raise InvalidInputError(
            f"`result` must be a SimulationResult or hold one; got {type(result).__name__}"
        )
    return sim


def plot_flight_3d(result, ax=None, *, show_reference: bool = True, hoops=(), equal: bool = True):
    """The flown path in 3-D with equal axis scales (the paper's Fig. 8).

    Parameters
    ----------
    result : SimulationResult or FlightResult
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Drawn into if given; otherwise a new figure is made.
    show_reference : bool, optional
        Also draw the reference (dashed).
    hoops : sequence of Hoop, optional
        Drawn as black rings, seen from :func:`quadtraj.plotting.hoops.course_view`.
    equal : bool, optional
        Equal scales on x, y and z (default). ``False`` fits each axis to the data
        and gives z 60 % of the box's width, so that a small height error on a wide
        path shows (the z axis is then stretched; say so in the title).

    Returns
    -------
    (Figure, Axes3D)
    """
    from .hoops import course_view, hoop_circle

    sim = _sim(result)
    plt = pyplot()
    if ax is None:
        fig = plt.figure(figsize=(6, 5))
        ax = fig.add_subplot(projection="3d")
    fig = ax.figure
    p, d = sim.position, sim.desired.position
    if show_reference:
        ax.plot(d[:, 0], d[:, 1], d[:, 2], "--", color="0.5", lw=1.0, label="reference")
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color="C0", lw=1.5, label=f"flown ({sim.controller})")
    ax.scatter(*p[0], color="C2", s=20, label="start")
    extent = [p, d]
    for j, hoop in enumerate(hoops):
        rim = hoop_circle(hoop)
        extent.append(rim)
        ax.plot(
            rim[:, 0], rim[:, 1], rim[:, 2], color="k", lw=2.0, label="hoops" if j == 0 else None
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    if equal:
        set_equal_3d(ax, np.vstack(extent))
    else:
        pts = np.vstack(extent)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.05 * np.maximum(hi - lo, 1e-3)
        ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
        ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
        ax.set_zlim(lo[2] - pad[2], hi[2] + pad[2])
        ax.set_box_aspect((1.0, 1.0, 0.6))
    if len(hoops):
        ax.view_init(*course_view(hoops))
    ax.legend(loc="upper left", fontsize="small")
    return fig, ax


def _three_axes(axes, title: str):
    plt = pyplot()
    if axes is None:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
        fig.suptitle(title)
    axes = np.asarray(axes).ravel()
    if axes.size != 3:
        raise InvalidInputError(f"`axes` must hold 3 axes (x, y, z); got {axes.size}")
    return axes[0].figure, axes


def plot_tracking(result, quantity: Literal["position", "velocity"] = "position", axes=None):
    """Desired and flown position or velocity per axis against time (Figs. 9, 10).

    Parameters
    ----------
    result : SimulationResult or FlightResult
    quantity : {"position", "velocity"}
    axes : sequence of 3 Axes, optional

    Returns
    -------
    (Figure, ndarray of 3 Axes)
    """
    if quantity not in ("position", "velocity"):
        raise InvalidInputError(
            f"`quantity` must be 'position' or 'velocity'; got {describe(quantity)}"
        )
    sim = _sim(result)
    fig, axes = _three_axes(axes, f"{quantity}: reference and flight ({sim.controller})")
    flown = sim.position if quantity == "position" else sim.velocity
    want = getattr(sim.desired, quantity)
    unit = "m" if quantity == "position" else "m/s"
    for i, ax in enumerate(axes):
        ax.plot(sim.time, want[:, i], "--", color="0.4", label="reference")
        ax.plot(sim.time, flown[:, i], color="C0", label="flown")
        ax.set_ylabel(f"{_AXES[i]} [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def plot_position_error(result, ax=None, *, window=None):
    """Reference minus flown position per axis against time.

    Parameters
    ----------
    result : SimulationResult or FlightResult
    ax : Axes, optional
    window : (float, float), optional
        A time interval to shade (e.g. the paper's 5-9 s).

    Returns
    -------
    (Figure, Axes)
    """
    sim = _sim(result)
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3))
    err = sim.position_error
    for i in range(3):
        ax.plot(sim.time, err[:, i], label=f"e_{_AXES[i]}")
    if window is not None:
        ax.axvspan(*window, color="0.9", zorder=0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return ax.figure, ax


def plot_attitude(history, axes=None):
    """Roll, pitch and yaw, flown and reference, against time.

    Parameters
    ----------
    history : quadtraj.sim.AttitudeHistory
        From :func:`quadtraj.sim.attitude_history`.
    axes : sequence of 3 Axes, optional

    Returns
    -------
    (Figure, ndarray of 3 Axes)
    """
    fig, axes = _three_axes(axes, "attitude (ZXY Euler angles): reference and flight")
    for i, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"), strict=True)):
        ax.plot(
            history.time, np.degrees(history.reference[:, i]), "--", color="0.4", label="reference"
        )
        flown = history.flown[:, i]
        if i == 2:  # the flown yaw, unwrapped next to the reference's
            flown = history.reference[:, 2] - history.yaw_error
        ax.plot(history.time, np.degrees(flown), color="C0", label="flown")
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def animate_flight(
    result, path, *, fps: int = 20, speed: float = 1.0, arm_length=None, dpi: int = 72, hoops=()
) -> Path:
    """Write an animated GIF of the flight (path so far and the vehicle's arms).

    The static scene (reference, flown path, hoops, axes) is rendered once; each
    frame restores it and draws only the moving trail and arms (matplotlib's
    blitting), and Pillow encodes the frames against one shared palette.

    Parameters
    ----------
    result : SimulationResult or FlightResult
    path : str or Path
        Output file (``.gif``).
    fps : int, optional
        Frames per second of the GIF, 1 .. 100.
    speed : float, optional
        Playback speed relative to real time.
    arm_length : float, optional
        Drawn arm length, m (default 4 % of the path's extent, for visibility).
    dpi : int, optional
    hoops : sequence of Hoop, optional
        Drawn as rings (see :func:`plot_flight_3d`).

    Returns
    -------
    Path
        The file written.
    """
    if not 1 <= fps <= 100 or not speed > 0:
        raise InvalidInputError(
            f"`fps` must be in 1..100 and `speed` > 0; got {describe(fps)}, {describe(speed)}"
        )
    sim = _sim(result)
    plt = pyplot()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig, ax = plot_flight_3d(sim, hoops=hoops)
    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    p, R = sim.position, quat_to_rotation(sim.quat_xyzw)
    extent = float(np.max(np.ptp(np.vstack([p, sim.desired.position]), axis=0)))
    arm = arm_length if arm_length is not None else 0.04 * max(extent, 1e-3)
    step = max(1, round(speed / (fps * sim.control_period)))
    (trail,) = ax.plot([], [], [], color="C3", lw=2.0, animated=True)
    arms = [ax.plot([], [], [], color="k", lw=2.0, animated=True)[0] for _ in range(2)]
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    frames, last = [], 0
    for k in range(0, p.shape[0], step):
        # the trail so far stays painted in the background: draw only its new part
        canvas.restore_region(background)
        trail.set_data_3d(p[last : k + 1, 0], p[last : k + 1, 1], p[last : k + 1, 2])
        ax.draw_artist(trail)
        background, last = canvas.copy_from_bbox(fig.bbox), k
        for j in (0, 1):
            a = R[k][:, j] * arm
            seg = np.array([p[k] - a, p[k] + a])
            arms[j].set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
            ax.draw_artist(arms[j])
        frames.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return _write_gif(frames, Path(path), fps)


def _write_gif(frames: list[np.ndarray], out: Path, fps: int) -> Path:
    """Encode RGB frames (H, W, 3) as a looping GIF with one palette, written atomically.

    The palette is the last frame's, which holds every colour (the whole trail).
    """
    from PIL import Image

    palette = Image.fromarray(frames[-1]).quantize(colors=255, dither=Image.Dither.NONE)
    images = [
        Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames
    ]
    with atomic_path(out, "animation") as tmp:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=round(1000 / fps),
            loop=0,
        )
    return out
