"""The Monte-Carlo figure: its artists carry the study's numbers (rendered with Agg)."""

import numpy as np
import pytest

from quadtraj.control.pd import PDController
from quadtraj.errors import InvalidInputError
from quadtraj.plotting import plot_monte_carlo
from quadtraj.references import HelixReference
from quadtraj.sim import monte_carlo
from quadtraj.vehicle.params import PAPER_VEHICLE

matplotlib = pytest.importorskip("matplotlib", reason="plotting needs matplotlib (the plot extra)")
matplotlib.use("Agg")
plt = pytest.importorskip("matplotlib.pyplot")

KW = {"control_rate": 100.0, "duration": 2.0}


@pytest.fixture(scope="module")
def study():
    return monte_carlo(
        HelixReference(),
        PDController(),
        PAPER_VEHICLE,
        120,
        seed=2,
        paths=6,
        perturb={"position_std": 0.05, "attitude_std": 0.05},
        **KW,
    )


def test_histograms_count_every_completed_flight_and_mark_the_quantiles(study):
    fig, axes = plot_monte_carlo(study, quantiles=(0.1, 0.9), bins=12)
    try:
        assert axes.shape == (4, 3) and study.completed_fraction == 1.0
        for r, name in enumerate(("max_error_m", "rms_error_m")):
            for j in range(3):
                ax = axes[r, j]
                counts = np.asarray(ax.containers[0].datavalues)
                assert counts.size == 12 and counts.sum() == study.n
                values = getattr(study, name)[:, j]
                expected, edges = np.histogram(values, bins=12)
                assert np.array_equal(counts, expected)
                lefts = [p.get_x() for p in ax.containers[0].patches]
                assert np.allclose(lefts, edges[:-1], rtol=0, atol=1e-15)
                marks = sorted(ln.get_xdata()[0] for ln in ax.lines)
                assert np.allclose(marks, np.quantile(values, [0.1, 0.9]), rtol=0, atol=0)
    finally:
        plt.close(fig)


def test_the_fan_draws_each_kept_path_and_the_reference(study):
    fig, axes = plot_monte_carlo(study)
    try:
        assert axes.shape == (4, 3)
        for j in range(3):
            lines, below = axes[2, j].lines, axes[3, j].lines
            assert len(lines) == len(below) == 7  # six flights and the reference
            for i in range(6):
                assert np.array_equal(lines[i].get_ydata(), study.path_position[i, :, j])
                assert np.array_equal(lines[i].get_xdata(), study.time)
                deviation = study.path_position[i, :, j] - study.reference_position[:, j]
                assert np.array_equal(below[i].get_ydata(), deviation)
            assert np.array_equal(lines[6].get_ydata(), study.reference_position[:, j])
            assert not below[6].get_ydata().any()
        fig.canvas.draw()  # renders with Agg
    finally:
        plt.close(fig)


def test_failed_flights_are_left_out_and_said(study):
    res = monte_carlo(
        HelixReference(),
        PDController(),
        PAPER_VEHICLE,
        40,
        seed=1,
        perturb={"position_std": 0.3},
        max_position_error=0.5,
        **KW,
    )
    ok = int(np.count_nonzero(res.status == "completed"))
    assert 0 < ok < 40
    fig, axes = plot_monte_carlo(res)
    try:
        assert axes.shape == (2, 3)  # no paths kept: no fan row
        assert np.asarray(axes[0, 0].containers[0].datavalues).sum() == ok
        assert f"{40 - ok} diverged or crashed" in fig._suptitle.get_text()
    finally:
        plt.close(fig)


def test_bad_figure_arguments_raise(study):
    with pytest.raises(InvalidInputError, match="bins"):
        plot_monte_carlo(study, bins=0)
    with pytest.raises(InvalidInputError, match="MonteCarloResult"):
        plot_monte_carlo(np.zeros(3))
    with pytest.raises(InvalidInputError, match="`q`"):
        plot_monte_carlo(study, quantiles=(2.0,))
