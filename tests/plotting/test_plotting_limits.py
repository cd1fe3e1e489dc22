"""The limits figure: one panel per limit, bound lines, shaded violations, profiles below the peaks."""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj import CRAZYFLIE_2_LIMITS, check_limits, plan
from quadtraj.planning.limit_check import limit_profiles

pytest.importorskip("matplotlib", reason="plotting needs matplotlib (the plot extra)")


def _traj():
    w = np.array([[0, 0, 0, 0], [1, 1, 0.5, 1], [2, 0, 1, 0], [3, 1, 0.5, 1]], float)
    return plan(w, [0, 1, 2, 3]).trajectory


def test_one_panel_per_limit_with_shaded_violations():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quadtraj.plotting import plot_limits

    limits = CRAZYFLIE_2_LIMITS.replace(max_speed=2.0, max_tilt=0.6)
    report = check_limits(_traj(), limits)
    fig, axes = plot_limits(_traj(), limits)
    assert len(axes) == len(report.checks)
    for ax, (name, c) in zip(axes, report.checks.items(), strict=True):
        assert len(ax.patches) == c.violations.shape[0], name  # one axvspan per interval
        hlines = [ln for ln in ax.lines if np.allclose(ln.get_ydata(), c.limit)]
        assert hlines, name
    assert not report["speed"].ok and not report["tilt"].ok
    plt.close(fig)


def test_profiles_stay_below_the_exact_peaks():
    traj = _traj()
    limits = CRAZYFLIE_2_LIMITS.replace(max_speed=2.0)
    report = check_limits(traj, limits)
    for name, (t, v) in limit_profiles(traj, limits, samples_per_segment=500).items():
        assert t.shape == v.shape == (3 * 500,)
        assert v.max() <= report[name].peak * (1 + 1e-12)
        assert v.max() == pytest.approx(report[name].peak, rel=1e-4)
