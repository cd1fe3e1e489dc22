"""The paper's flight experiments (Section VI-C)."""

import json

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.experiments.flight import fly_trajectory, helix_geometric, helix_pd
from quadtraj.planning import plan

HOOP_WAYPOINTS = np.column_stack(
    [[0.0426, 1.3905, 1.7822, 3.4758], [-0.0743, 1.2813, 2.3309, 3.4679], [-0.5, 0.25, 0.75, 0.0]]
)
HOOP_TIMES = [0.0, 1.9557, 3.0, 5.9999]


@pytest.fixture(scope="module")
def pd_paper():
    return helix_pd()


@pytest.fixture(scope="module")
def pd_tilt():
    return helix_pd(tilt_compensation=True)


def test_paper_pd_loses_height_between_5_and_9_s(pd_paper):
    r = pd_paper
    assert r.status == "completed" and r.saturation_count == 0
    assert 0.1 <= r.z_error_window_max_m <= 0.5
    assert 5.0 <= r.max_error_time_s[2] <= 9.0
    assert r.max_error_m[2] > max(r.max_error_m[:2])
    assert r.evidence.z_error[np.argmax(np.abs(r.evidence.z_error))] > 0  # the vehicle is low


def test_tilt_explains_the_z_error(pd_paper):
    ev = pd_paper.evidence
    assert np.degrees(ev.max_tilt_rad) > 20.0
    peak = np.max(np.abs(ev.z_error))
    assert ev.prediction_max_mismatch_m < 0.01 * peak
    assert np.corrcoef(ev.z_error, ev.predicted_z_error)[0, 1] > 0.999


def test_tilt_compensation_removes_the_z_error(pd_paper, pd_tilt):
    assert pd_tilt.tilt_compensation and not pd_paper.tilt_compensation
    assert pd_tilt.z_error_window_max_m < 0.01 * pd_paper.z_error_window_max_m
    assert np.max(np.abs(pd_tilt.evidence.vertical_deficit)) < 1e-9
    assert np.allclose(pd_tilt.max_error_m[:2], pd_paper.max_error_m[:2], rtol=0.3)


def test_geometric_controller_tracks_the_helix():
    r = helix_geometric()
    assert r.status == "completed" and np.all(r.max_error_m < 1e-3)
    assert np.all(r.rms_error_m <= r.max_error_m)


def test_both_controllers_on_the_hoop_course(pd_paper):
    traj = plan(HOOP_WAYPOINTS, HOOP_TIMES, order="snap").trajectory
    flights = fly_trajectory(traj, label="hoop course")
    for f in (flights.pd, flights.pd_tilt, flights.geometric):
        assert f.status == "completed"
        assert f.simulation.time[-1] <= traj.end_time
    assert np.all(flights.geometric.max_error_m < 1e-3)
    assert np.all(flights.pd.max_error_m < 0.2)
    summary = json.loads(json.dumps({"hoops": flights.summary(), "helix_pd": pd_paper.summary()}))
    assert set(summary["hoops"]) == {"pd", "pd_tilt", "geometric"}
    assert len(summary["helix_pd"]["max_error_m"]) == 3


def test_flight_figures(pd_paper, tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    from quadtraj.plotting.flight import plot_flight_3d, plot_position_error, plot_tracking

    fig, ax = plot_flight_3d(pd_paper)
    spans = [np.diff(lim)[0] for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    assert np.allclose(spans, spans[0])  # equal axis scales
    fig2, axes = plot_tracking(pd_paper, "velocity")
    assert len(axes) == 3
    flown = axes[2].get_lines()[1].get_ydata()
    assert np.allclose(flown, pd_paper.simulation.velocity[:, 2])
    fig3, _ = plot_position_error(pd_paper, window=(5.0, 9.0))
    with pytest.raises(InvalidInputError, match="quantity"):
        plot_tracking(pd_paper, "attitude")
    for f in (fig, fig2, fig3):
        plt.close(f)


def test_animated_gif(tmp_path):
    pytest.importorskip("matplotlib")
    PIL = pytest.importorskip("PIL.Image")
    from quadtraj.plotting.flight import animate_flight

    r = helix_geometric(control_rate=50.0)
    out = animate_flight(r, tmp_path / "helix.gif", fps=2, speed=4.0, dpi=30)
    with PIL.open(out) as im:
        assert im.n_frames == len(range(0, r.simulation.time.size, 100))  # 4 s of flight a frame


def test_helix_flights_start_at_rest_as_the_course_does(pd_paper):
    from quadtraj.references import HelixReference
    from quadtraj.vehicle.flatness import flat_to_state
    from quadtraj.vehicle.params import PAPER_VEHICLE

    x0 = pd_paper.simulation.state[0]
    np.testing.assert_array_equal(x0, [5, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0])
    flat = helix_pd(start="flat")
    helix = HelixReference()
    expected = flat_to_state(helix.sample(np.array([0.0])), PAPER_VEHICLE).state[0]
    np.testing.assert_allclose(flat.simulation.state[0], expected, atol=1e-15)
    assert np.linalg.norm(expected[10:13]) > 0.05  # the flat state turns (the jerk at t = 0)
    # the start moves the y error by millimetres, not more
    assert 1e-3 < abs(flat.max_error_m[1] - pd_paper.max_error_m[1]) < 1e-2
    with pytest.raises(InvalidInputError, match="`start` must be one of"):
        helix_geometric(start="hover")


def test_gif_draws_the_hoops(tmp_path):
    PIL = pytest.importorskip("PIL.Image")
    from quadtraj.planning.hoops import Hoop
    from quadtraj.plotting.flight import animate_flight

    r = helix_geometric(control_rate=50.0)
    plain = animate_flight(r, tmp_path / "plain.gif", fps=2, speed=4.0, dpi=60)
    hoop = Hoop([0.0, 5.0, 1.25], [1.0, 0.0, 0.0], 1.0)
    ringed = animate_flight(r, tmp_path / "hoop.gif", fps=2, speed=4.0, dpi=60, hoops=[hoop])
    with PIL.open(plain) as a, PIL.open(ringed) as b:
        fa, fb = np.asarray(a.convert("RGB")), np.asarray(b.convert("RGB"))
    dark = lambda im: np.count_nonzero(im.sum(axis=2) < 150)  # noqa: E731
    assert dark(fb) > dark(fa) + 40  # the black ring adds dark pixels (145 -> 218)
    with PIL.open(ringed) as b:  # the trail keeps its colour (C3, red) in the palette
        b.seek(b.n_frames - 1)
        last = np.asarray(b.convert("RGB")).astype(int)
    red = (last[..., 0] > 150) & (last[..., 1] < 90) & (last[..., 2] < 90)
    assert np.count_nonzero(red) > 50
