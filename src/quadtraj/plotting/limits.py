"""Figures of a trajectory against its limits: one profile per limit, bound lines, violations shaded.

Profiles are samples for display (:func:`quadtraj.planning.limit_check.limit_profiles`);
the peak marker, the bound lines and the shaded violation intervals come from the exact
:func:`quadtraj.check_limits` report.
"""

from __future__ import annotations

import numpy as np

from ..planning.limit_check import LimitsReport, check_limits, limit_profiles
from ._common import pyplot

__all__ = ["plot_limits"]

_LABELS = {
    "speed": "speed",
    "acceleration": "|acceleration|",
    "jerk": "|jerk|",
    "velocity_box": "velocity / box",
    "acceleration_box": "acceleration / box",
    "jerk_box": "jerk / box",
    "tilt": "tilt",
    "thrust": "thrust / mass",
    "body_rate": "roll/pitch rate",
    "yaw_rate": "yaw rate",
}


def plot_limits(traj, limits, vehicle=None, *, report: LimitsReport | None = None, axes=None):
    """One panel per limit: its profile, bound(s), exact peak and violation intervals.

    Parameters
    ----------
    traj : PiecewisePolynomial
    limits, vehicle
        As in :func:`quadtraj.check_limits`.
    report : LimitsReport, optional
        A report already computed for ``traj`` (default: computed here).
    axes : sequence of matplotlib Axes, optional
        One per checked limit; default a new figure with one row per limit.

    Returns
    -------
    (figure, list of Axes)
    """
    plt = pyplot()
    report = check_limits(traj, limits, vehicle) if report is None else report
    profiles = limit_profiles(traj, limits, vehicle)
    names = list(report.checks)
    if axes is None:
        fig, axes = plt.subplots(
            len(names), 1, figsize=(6.4, 1.6 * len(names) + 0.6), sharex=True, squeeze=False
        )
        axes = list(axes[:, 0])
    fig = axes[0].figure
    for ax, name in zip(axes, names, strict=True):
        c = report[name]
        t, v = profiles[name]
        ax.plot(t, v, color="tab:blue", lw=1.2)
        ax.axhline(c.limit, color="tab:red", ls="--", lw=1.0)
        if np.isfinite(c.lower_limit) and c.lower_limit > 0:
            ax.axhline(c.lower_limit, color="tab:red", ls="--", lw=1.0)
        for a, b in c.violations:
            ax.axvspan(a, b, color="tab:red", alpha=0.2, lw=0)
        ax.plot([c.peak_time], [c.peak], "o", color="tab:red" if not c.ok else "tab:green", ms=4)
        unit = f" ({c.unit})" if c.unit else ""
        ax.set_ylabel(f"{_LABELS.get(name, name)}{unit}", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    return fig, list(axes)
