"""The figure of a Monte-Carlo study: the error distribution and a fan of sampled paths.

:func:`plot_monte_carlo` takes a :class:`~quadtraj.sim.MonteCarloResult` and draws, per
axis x, y, z (one column each), a histogram of the maximum position error, a histogram
of the RMS position error (both over the completed flights, with the chosen quantiles
as vertical lines), and, when the study kept paths (``monte_carlo(..., paths=k)``), the
sampled flights' positions against time around the reference, and below them the same
flights' deviation from the reference (flown minus reference), where the fan's spread
shows at any scale of the path. It returns the figure
and the axes and never shows a window; matplotlib is imported on first use.
"""

from __future__ import annotations

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ._common import pyplot

__all__ = ["plot_monte_carlo"]

_AXES = ("x", "y", "z")
_METRICS = (("max_error_m", "max |error|"), ("rms_error_m", "RMS error"))


def plot_monte_carlo(
    result, *, quantiles=(0.05, 0.5, 0.95), bins: int = 30, fig=None, title: str | None = None
):
    """Histograms of the per-axis max and RMS errors, and the fan of sampled paths.

    Parameters
    ----------
    result : MonteCarloResult
    quantiles : sequence of float, optional
        Quantiles in [0, 1] marked on the histograms (dashed lines, labelled).
    bins : int, optional
        Histogram bins, 1 .. 1000.
    fig : matplotlib.figure.Figure, optional
        Drawn into (cleared first); otherwise a new figure is made.
    title : str, optional
        Figure title; default names the flights and how many completed.

    Returns
    -------
    (Figure, ndarray of Axes, shape (rows, 3))
        Rows: max error, RMS error, and when paths were kept, positions against time
        and their deviation from the reference.
        Histogram patches carry the counts; ``ax.containers[0].datavalues`` sums to
        the number of completed flights.
    """
    if not hasattr(result, "max_error_m") or not hasattr(result, "path_position"):
        raise InvalidInputError(f"`result` must be a MonteCarloResult; got {describe(result)}")
    if isinstance(bins, bool) or not isinstance(bins, int | np.integer) or not 1 <= bins <= 1000:
        raise InvalidInputError(f"`bins` must be an integer in [1, 1000]; got {describe(bins)}")
    qs = result.quantiles(quantiles)
    qq = np.asarray(quantiles, dtype=float)
    plt = pyplot()
    rows = 4 if result.path_position.shape[0] else 2
    if fig is None:
        fig = plt.figure(figsize=(12, 3.0 * rows))
    else:
        fig.clear()
    axes = np.array(fig.subplots(rows, 3, squeeze=False))
    ok = result.status == "completed"
    for r, (name, label) in enumerate(_METRICS):
        for j, axis in enumerate(_AXES):
            _histogram(axes[r, j], result, name, j, ok, bins, qq, qs[name][:, j])
            axes[r, j].set_xlabel(f"{label} in {axis} [m]")
        axes[r, 0].set_ylabel("flights")
    if rows == 4:
        _fan(axes[2], result, deviation=False)
        _fan(axes[3], result, deviation=True)
    failed = int(result.n - np.count_nonzero(ok))
    fig.suptitle(
        title
        if title is not None
        else f"{result.n} flights, {np.count_nonzero(ok)} completed"
        + (f" ({failed} diverged or crashed, not in the histograms)" if failed else "")
    )
    fig.tight_layout()
    return fig, axes


def _histogram(ax, result, name: str, j: int, ok, bins: int, qq, marks) -> None:
    """One histogram of ``result.<name>[:, j]`` over the completed flights, quantiles marked."""
    values = getattr(result, name)[ok, j]
    if values.size:
        ax.hist(values, bins=bins, color="C0", alpha=0.8)
    for q, v in zip(qq.tolist(), marks.tolist(), strict=True):
        if np.isfinite(v):
            ax.axvline(v, color="C3", ls="--", lw=1.0, label=f"q{100 * q:g} = {v:.3g} m")
    if values.size:
        ax.legend(fontsize=7, loc="upper right")


def _fan(axes, result, deviation: bool) -> None:
    """The kept flights (thin) against time: positions around the reference (black), or
    their deviation from it around zero."""
    t, ref = result.time, result.reference_position
    for j, axis in enumerate(_AXES):
        ax = axes[j]
        for i in range(result.path_index.size):
            y = result.path_position[i, :, j] - (ref[:, j] if deviation else 0.0)
            ax.plot(
                t,
                y,
                color="C0",
                lw=0.6,
                alpha=0.5,
                label=f"{result.path_index.size} sampled flights" if i == 0 else None,
            )
        ax.plot(
            t, np.zeros_like(t) if deviation else ref[:, j], color="k", lw=1.2, label="reference"
        )
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{axis} - {axis}_ref [m]" if deviation else f"{axis} [m]")
        ax.legend(fontsize=7, loc="best")
