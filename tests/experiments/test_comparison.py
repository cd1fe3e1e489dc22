"""Tests of the jerk-vs-snap comparison and the trajectory figures."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from quadtraj import InvalidInputError
from quadtraj.experiments import compare_orders, paper_comparison_cases
from quadtraj.plotting import plot_axis_comparison, plot_derivatives, plot_paths_3d


@pytest.fixture(scope="module")
def cases():
    return {k: compare_orders(w, t) for k, (w, t) in paper_comparison_cases().items()}


def test_overshoot_matches_dense_sampling(cases):
    for result in cases.values():
        for s in (result.jerk, result.snap):
            traj, w = s.trajectory, result.waypoints
            for i in range(traj.num_segments):
                t = np.linspace(traj.breaks[i], traj.breaks[i + 1], 20_001)
                x = traj(t)
                hi = np.maximum(w[i], w[i + 1])
                lo = np.minimum(w[i], w[i + 1])
                sampled = np.maximum(0.0, np.maximum(x.max(axis=0) - hi, lo - x.min(axis=0)))
                np.testing.assert_allclose(s.overshoot[i], sampled, atol=1e-6)


def test_the_papers_claim_snap_overshoots_more(cases):
    # Sec. VI-A: "the minimum snap trajectory always overshoots more than the minimum jerk"
    for result in cases.values():
        assert all(result.summary()["snap_overshoots_more"].values())


def test_minimum_jerk_beats_minimum_snap_on_jerk(cases):
    # the snap trajectory also meets the jerk problem's constraints (rest: v = a = 0),
    # so it cannot have a smaller jerk integral; the converse needs zero end jerk, which
    # the jerk trajectory does not have, so no such inequality holds the other way
    for result in cases.values():
        s = result.summary()
        assert s["jerk"]["jerk_integral"] < s["snap"]["jerk_integral"]
        assert s["jerk"]["cost"] == pytest.approx(s["jerk"]["jerk_integral"], rel=1e-12)


def test_peaks_match_dense_sampling(cases):
    result = cases["sine_cosine"]
    traj = result.snap.trajectory
    t = np.linspace(traj.start_time, traj.end_time, 200_001)
    for k, name in enumerate(("speed", "acceleration", "jerk", "snap"), start=1):
        sampled = np.linalg.norm(traj(t, k)[:, :3], axis=1).max()
        assert result.snap.peaks[name][0] == pytest.approx(sampled, rel=1e-6)


def test_identical_axes_give_identical_numbers(cases):
    s = cases["nodes_0231"].summary()
    costs = list(s["snap"]["cost_per_axis"].values())
    assert costs == pytest.approx([costs[0]] * 4, rel=1e-14)


def test_figures_return_handles(cases):
    result = cases["sine_cosine"]
    fig, ax = plot_axis_comparison(result, 1)
    assert fig is ax.figure and len(ax.lines) >= 3 and ax.get_xlabel() == "time [s]"
    fig3, ax3 = plot_paths_3d(result)
    assert fig3 is ax3.figure and ax3.name == "3d"
    fig4, axes = plot_derivatives(result.snap.trajectory)
    assert fig4 is axes[0].figure and len(axes) == 5
    with pytest.raises(InvalidInputError, match="`axis` must be in"):
        plot_axis_comparison(result, 7)
    with pytest.raises(InvalidInputError, match="ComparisonResult or a mapping"):
        plot_paths_3d(42)
    import matplotlib.pyplot as plt

    plt.close("all")


def test_figure_labels_follow_the_arguments(cases):
    import matplotlib.pyplot as plt

    result = cases["nodes_0231"]  # four axes: x, y, z, heading
    _, ax = plot_axis_comparison(result, 3, name="yaw", unit="rad")
    assert ax.get_ylabel() == "yaw [rad]"  # the name held for axis 3 too
    _, ax = plot_axis_comparison(result, 3)
    assert ax.get_ylabel() == "heading [m]"  # metres by default, as every figure
    _, axes = plot_derivatives(result.snap.trajectory, 3, orders=(0, 2), unit="rad")
    assert [a.get_ylabel() for a in axes] == ["position\n[rad]", "acceleration\n[rad/s^2]"]
    with pytest.raises(InvalidInputError, match=r"`axis` must be in \[0, 4\); got 4"):
        plot_derivatives(result.snap.trajectory, 4)
    with pytest.raises(InvalidInputError, match="one Axes per derivative"):
        plot_derivatives(result.snap.trajectory, 0, axes=axes)
    plt.close("all")


def test_rounding_level_overshoots_count_as_none():
    """On the hoop course x and y only touch their nodes: excursions of 1e-14 are none."""
    from quadtraj.experiments.comparison import OVERSHOOT_RTOL
    from quadtraj.experiments.hoop_course import PAPER_WAYPOINTS

    times = np.array([0.0, 2.3898, 3.3898, 6.0])
    result = compare_orders(PAPER_WAYPOINTS, times)
    spacing = np.abs(np.diff(PAPER_WAYPOINTS, axis=0)).max(axis=0)
    np.testing.assert_allclose(result.tolerance, OVERSHOOT_RTOL * spacing)
    for s in (result.jerk, result.snap):
        for i in range(s.trajectory.num_segments):  # independent: dense sampling
            t = np.linspace(times[i], times[i + 1], 20_001)
            x = s.trajectory(t)
            w = PAPER_WAYPOINTS
            out = np.maximum(
                x.max(axis=0) - np.maximum(w[i], w[i + 1]),
                np.minimum(w[i], w[i + 1]) - x.min(axis=0),
            )
            assert np.all(out[:2] < 1e-3 * result.tolerance[:2])  # x, y: rounding only
            np.testing.assert_allclose(s.overshoot[i, 2], max(out[2], 0.0), atol=1e-6)
        assert np.all(s.overshoot[:, :2] == 0.0)
    summary = result.summary()
    assert not summary["snap_overshoots_more"]["x"] and not summary["snap_overshoots_more"]["y"]
    assert summary["overshoot_tolerance"] == dict(
        zip("xyz", result.tolerance.tolist(), strict=True)
    )


def test_overshoot_tolerance_of_a_constant_axis_uses_the_largest_step():
    from quadtraj.experiments.comparison import OVERSHOOT_RTOL, overshoot_tolerance

    w = np.array([[0.0, 1.0], [2.0, 1.0], [3.0, 1.0]])
    np.testing.assert_allclose(overshoot_tolerance(w), [2 * OVERSHOOT_RTOL, 2 * OVERSHOOT_RTOL])
    assert np.all(overshoot_tolerance(np.zeros((3, 2))) == OVERSHOOT_RTOL)
