"""Figures assembled for the command line and the reproduction report.

:func:`plot_comparison_grid` draws every axis of a jerk-against-snap comparison on one
figure (``quadtraj compare --figure``); :func:`plot_z_error_comparison` puts the PD
controller's height error on the course helix beside the tilt-compensated variant and
the error the tilt predicts (see :func:`quadtraj.experiments.flight.helix_pd`).
Like the other figure modules, matplotlib is imported on first use, axes may be
passed in, handles are returned and no window is shown.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError
from ._common import pyplot
from .trajectory import plot_axis_comparison

__all__ = ["plot_comparison_grid", "plot_z_error_comparison"]


def plot_comparison_grid(result, axes=None, *, unit: str = "m", title: str | None = None):
    """Every axis of a :class:`~quadtraj.experiments.comparison.ComparisonResult`.

    Parameters
    ----------
    result : ComparisonResult
        Minimum jerk and minimum snap through the same nodes.
    axes : sequence of Axes, optional
        One per axis of the trajectories (D); a new figure with a column of D axes
        is made when omitted.
    unit : str, optional
        The nodes' unit, for the axis labels (default metres); with ``"m"``, an axis
        named yaw or heading is labelled in radians.
    title : str, optional
        Figure title.

    Returns
    -------
    (Figure, ndarray of Axes)
    """
    names = tuple(getattr(result, "axis_names", ()))
    dim = result.jerk.trajectory.dimension
    plt = pyplot()
    if axes is None:
        fig, axes = plt.subplots(dim, 1, sharex=True, figsize=(6.4, 2.4 * dim), squeeze=False)
    axes = np.asarray(axes).ravel()
    if axes.size != dim:
        raise InvalidInputError(f"`axes` must hold one Axes per axis ({dim}); got {axes.size}")
    for d, ax in enumerate(axes):
        name = names[d] if d < len(names) else f"axis {d}"
        angle = name in ("yaw", "heading") and unit == "m"
        plot_axis_comparison(result, d, ax, unit="rad" if angle else unit, name=name)
        if d:
            ax.get_legend().remove()
        if d < dim - 1:
            ax.set_xlabel("")
    fig = axes[0].figure
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig, axes


def plot_z_error_comparison(pd_result, compensated=None, ax=None, *, window=(5.0, 9.0)):
    """Height error of the PD controller, its prediction from the tilt, and a variant.

    Parameters
    ----------
    pd_result : HelixPDResult
        The paper's PD controller (``helix_pd()``), with its z-error evidence.
    compensated : HelixPDResult or FlightResult, optional
        A second flight to compare (``helix_pd(tilt_compensation=True)``).
    ax : Axes, optional
    window : (float, float) or None, optional
        Time interval to shade, s (the paper's 5-9 s).

    Returns
    -------
    (Figure, Axes)
    """
    ev = getattr(pd_result, "evidence", None)
    if ev is None:
        raise InvalidInputError(
            "`pd_result` must carry z-error evidence (a HelixPDResult); "
            f"got {type(pd_result).__name__}"
        )
    plt = pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.4))
    if window is not None:
        ax.axvspan(
            *window,
            color="0.92",
            zorder=0,
            label=f"{window[0]:g}-{window[1]:g} s: where the paper reports the z error",
        )
    ax.plot(ev.time, ev.z_error, color="C0", label="PD, Eq. (8) as written")
    ax.plot(
        ev.time,
        ev.predicted_z_error,
        "--",
        color="C1",
        label="predicted from the tilt: e'' + k_d e' + k_p e = d(t)",
    )
    if compensated is not None:
        sim = compensated.simulation
        ax.plot(sim.time, sim.position_error[:, 2], color="C2", label="PD with tilt compensation")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("z error, reference - flown [m]")
    ax.grid(True, alpha=0.3)
    # below the axes, so that it never covers a curve
    ax.legend(
        loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize="small", frameon=False
    )
    return ax.figure, ax
