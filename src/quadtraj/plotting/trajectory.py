"""Figures of planned trajectories: one axis against time, derivatives, 3-D paths.

The paper's Figs. 2-5 are :func:`plot_axis_comparison` of a
:class:`~quadtraj.experiments.comparison.ComparisonResult`, and Fig. 6 is
:func:`plot_paths_3d`. Every function accepts existing axes (``ax=None`` makes a new
figure), returns ``(figure, axes)`` and never shows a window.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from ._common import pyplot, set_equal_3d

__all__ = ["plot_axis_comparison", "plot_derivatives", "plot_paths_3d"]

_STYLES = {"jerk": {"color": "tab:blue", "ls": "-"}, "snap": {"color": "tab:red", "ls": "--"}}
_DERIVATIVE_LABELS = ("position", "velocity", "acceleration", "jerk", "snap")


def _samples(traj: PiecewisePolynomial, count: int = 801) -> np.ndarray:
    return np.linspace(traj.start_time, traj.end_time, count)


def _trajectories(result) -> Mapping[str, PiecewisePolynomial]:
    if isinstance(result, Mapping):
        return result
    if hasattr(result, "jerk") and hasattr(result, "snap"):
        return {"minimum jerk": result.jerk.trajectory, "minimum snap": result.snap.trajectory}
    raise InvalidInputError(
        f"`result` must be a ComparisonResult or a mapping of label to trajectory; got {type(result).__name__}"
    )


def _style(label: str) -> dict:
    return next((v for k, v in _STYLES.items() if k in label), {})


def plot_axis_comparison(
    result, axis: int = 0, ax=None, *, unit: str = "m", name: str | None = None
):
    """One axis of several trajectories against time, with the nodes and segment breaks.

    Parameters
    ----------
    result : ComparisonResult or mapping of label -> PiecewisePolynomial
    axis : int
        Which axis to draw.
    ax : matplotlib Axes, optional
    unit, name : str
        Axis label parts: ``name [unit]`` (default metres).
    """
    plt = pyplot()
    trajs = _trajectories(result)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 3.6))
    fig = ax.figure
    first = next(iter(trajs.values()))
    if not 0 <= axis < first.dimension:
        raise InvalidInputError(f"`axis` must be in [0, {first.dimension}); got {describe(axis)}")
    for label, traj in trajs.items():
        t = _samples(traj)
        ax.plot(t, traj(t)[:, axis], label=label, **_style(label))
    ax.plot(first.breaks, first(first.breaks)[:, axis], "ko", label="nodes")
    for b in first.breaks[1:-1]:
        ax.axvline(b, color="0.8", lw=0.8, zorder=0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{name or ('xyz'[axis] if axis < 3 else 'heading')} [{unit}]")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    return fig, ax


def plot_derivatives(
    traj: PiecewisePolynomial, axis: int = 0, axes=None, *, orders=(0, 1, 2, 3, 4), unit: str = "m"
):
    """One axis and its derivatives against time, stacked, with segment breaks.

    Parameters
    ----------
    traj : PiecewisePolynomial
        The trajectory.
    axis : int, optional
        Which axis to draw.
    axes : sequence of matplotlib Axes, optional
        One per derivative in ``orders`` (default a new figure).
    orders : sequence of int, optional
        The derivatives drawn, one Axes each.
    unit : str, optional
        The axis's unit ("m" for a position, "rad" for yaw): derivative ``k`` is
        labelled in ``unit/s^k``.

    Returns
    -------
    (Figure, ndarray of Axes)
    """
    plt = pyplot()
    if not isinstance(traj, PiecewisePolynomial):
        raise InvalidInputError(f"`traj` must be a PiecewisePolynomial; got {type(traj).__name__}")
    if not 0 <= axis < traj.dimension:
        raise InvalidInputError(f"`axis` must be in [0, {traj.dimension}); got {describe(axis)}")
    if axes is None:
        _, axes = plt.subplots(len(orders), 1, sharex=True, figsize=(6.4, 1.6 * len(orders)))
    axes = np.atleast_1d(axes).ravel()
    if axes.size != len(orders):
        raise InvalidInputError(
            f"`axes` must hold one Axes per derivative in `orders` ({len(orders)}); got {axes.size}"
        )
    t = _samples(traj)
    for a, k in zip(axes, orders, strict=True):
        a.plot(t, traj(t, k)[:, axis])
        for b in traj.breaks[1:-1]:
            a.axvline(b, color="0.8", lw=0.8, zorder=0)
        label = _DERIVATIVE_LABELS[k] if k < 5 else f"d^{k}"
        a.set_ylabel(f"{label}\n[{unit}/s^{k}]" if k else f"{label}\n[{unit}]")
        a.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return axes[0].figure, axes


def plot_paths_3d(result, ax=None, *, waypoints=None, unit: str = "m"):
    """Several 3-D paths (first three axes) with equal scales and the nodes.

    Parameters
    ----------
    result : ComparisonResult or mapping of label -> PiecewisePolynomial
        The paths.
    ax : matplotlib 3-D Axes, optional
        Where to draw (default a new figure).
    waypoints : array_like, shape (n, >= 3), optional
        The nodes drawn (default the first path's values at its breaks).
    unit : str, optional
        Labels the axes (default metres).

    Returns
    -------
    (Figure, Axes)
    """
    plt = pyplot()
    trajs = _trajectories(result)
    if ax is None:
        fig = plt.figure(figsize=(6, 5.5))
        ax = fig.add_subplot(projection="3d")
    pts = []
    for label, traj in trajs.items():
        if traj.dimension < 3:
            raise InvalidInputError(f"`{label}` has {traj.dimension} axes; a 3-D path needs 3")
        p = traj(_samples(traj))[:, :3]
        pts.append(p)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label=label, **_style(label))
    nodes = np.asarray(
        waypoints
        if waypoints is not None
        else next(iter(trajs.values()))(next(iter(trajs.values())).breaks)
    )[:, :3]
    ax.scatter(nodes[:, 0], nodes[:, 1], nodes[:, 2], color="k", label="nodes")
    set_equal_3d(ax, np.vstack([*pts, nodes]))
    ax.set_xlabel(f"x [{unit}]")
    ax.set_ylabel(f"y [{unit}]")
    ax.set_zlabel(f"z [{unit}]")
    ax.legend(loc="best")
    return ax.figure, ax
