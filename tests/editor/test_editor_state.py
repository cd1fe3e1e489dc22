"""The editor's model without a browser: edits, live re-planning, files, scene maths."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np
import pytest

import quadtraj
from quadtraj.editor import editor_mission
from quadtraj.editor import mission_edits as edits
from quadtraj.editor.files import atomic_write, export, export_path, save_mission
from quadtraj.editor.limits import LimitMarks, marks_from_result
from quadtraj.editor.scene import SPEED_COLORS, speed_colors, wxyz_from_z_axis, z_axis_from_wxyz
from quadtraj.editor.state import EditorState
from quadtraj.io.formats import read_as
from quadtraj.io.mission_file import load_mission, mission_from_dict
from quadtraj.io.mission_spec import MissionError

MISSIONS = Path(__file__).resolve().parents[2] / "examples" / "missions"


@pytest.fixture
def nodes():
    return load_mission(MISSIONS / "paper_nodes_0231.yaml")


def _same_plan(snap, order="snap"):
    ref = quadtraj.plan(snap.mission.waypoint_array, snap.times, order)
    np.testing.assert_allclose(
        snap.curve.trajectory.coefficients, ref.trajectory.coefficients, rtol=1e-10, atol=1e-10
    )
    np.testing.assert_allclose(snap.curve.trajectory.breaks, ref.trajectory.breaks)
    assert snap.curve.cost == pytest.approx(ref.cost, rel=1e-12)
    return ref


def test_drag_replans_like_plan_and_draws_its_samples(nodes):
    st = EditorState(nodes)
    snap = st.set_waypoint(1, position=[2.5, 1.5, 2.0])
    assert snap.version == 1
    assert snap.mission.waypoints[1] == (2.5, 1.5, 2.0, 2.0)
    ref = _same_plan(snap)
    np.testing.assert_allclose(snap.curve.position, ref.trajectory(snap.curve.time)[:, :3])
    v = ref.trajectory(snap.curve.time, 1)[:, :3]
    np.testing.assert_allclose(snap.curve.speed, np.sqrt((v**2).sum(axis=1)))
    other = quadtraj.plan(snap.mission.waypoint_array, snap.times, "jerk")
    np.testing.assert_allclose(
        snap.other.trajectory.coefficients, other.trajectory.coefficients, rtol=1e-10, atol=1e-10
    )


def test_refused_edits_change_nothing(nodes):
    st = EditorState(nodes)
    before = st.snapshot
    with pytest.raises(
        MissionError, match=r"timing\.times\[2\]: times must be strictly increasing"
    ):
        st.set_waypoint(2, time=0.5)
    with pytest.raises(
        MissionError, match=r"waypoints\[1\]\[0\]: expected a finite number, got nan"
    ):
        st.set_waypoint(1, position=[np.nan, 0, 0])
    with pytest.raises(quadtraj.InvalidInputError, match="at least 2 waypoints"):
        EditorState(
            mission_from_dict({"waypoints": [[0, 0, 0], [1, 0, 0]], "times": [0, 1]})
        ).delete_waypoint(0)
    assert st.snapshot is before
    # the same message as loading a file with that content
    data = edits.mission_to_dict(nodes)
    data["timing"]["times"][2] = 0.5
    with pytest.raises(MissionError) as from_file:
        mission_from_dict(data, source=nodes.source)
    with pytest.raises(MissionError) as from_editor:
        st.set_waypoint(2, time=0.5)
    assert str(from_file.value) == str(from_editor.value)


def test_same_value_is_no_new_version(nodes):
    st = EditorState(nodes)
    assert st.set_waypoint(0, time=0.0).version == 0
    assert st.set_waypoint(1, position=nodes.waypoints[1][:3]).version == 0
    assert not st.dirty


def test_insert_delete_reorder_and_constraints_travel(nodes):
    data = edits.mission_to_dict(nodes)
    data["derivatives"] = {2: {"velocity": [0.5, 0, 0, 0]}}
    st = EditorState(mission_from_dict(data, source="m.yaml"))
    snap = st.insert_waypoint(0)
    np.testing.assert_allclose(snap.mission.waypoints[1], [1, 1, 1, 1])
    np.testing.assert_allclose(snap.times, [0, 0.5, 1, 3, 5])
    assert dict(snap.mission.derivatives) == {3: {1: (0.5, 0.0, 0.0, 0.0)}}
    _same_constrained(snap)
    snap = st.insert_waypoint(4)  # past the end: one segment on
    np.testing.assert_allclose(snap.mission.waypoints[-1], [-1, -1, -1, -1])
    np.testing.assert_allclose(snap.times[-1], 7.0)
    snap = st.move_waypoint(3, 2)
    assert dict(snap.mission.derivatives) == {2: {1: (0.5, 0.0, 0.0, 0.0)}}
    np.testing.assert_allclose(snap.mission.waypoints[2], [3, 3, 3, 3])
    _same_constrained(snap)
    with pytest.raises(MissionError, match=r"derivatives\.2: waypoints\[2\] has fixed"):
        st.delete_waypoint(2)
    snap = st.delete_waypoint(0)
    assert dict(snap.mission.derivatives) == {1: {1: (0.5, 0.0, 0.0, 0.0)}}
    np.testing.assert_allclose(snap.times, [0.5, 1, 3, 5, 7])


def _same_constrained(snap):
    m = snap.mission
    ref = quadtraj.plan(
        m.waypoint_array,
        snap.times,
        "snap",
        derivatives={n: dict(d) for n, d in m.derivatives.items()},
    )
    np.testing.assert_allclose(
        snap.curve.trajectory.coefficients, ref.trajectory.coefficients, rtol=1e-10, atol=1e-10
    )


def test_allocate_times_is_eq4_and_follows_edits():
    mission = load_mission(MISSIONS / "paper_hoops.yaml")
    st = EditorState(mission)
    snap = st.allocate(k_tau=2.0, min_duration=0.5, max_duration=4.0)
    assert snap.mission.timing.mode == "optimize"
    ref = quadtraj.allocate_times(mission.waypoint_array, "snap", 2.0, 0.5, 4.0)
    np.testing.assert_allclose(snap.times, ref.times, atol=1e-6)
    snap = st.set_waypoint(2, position=[1.9, 2.2, 0.9])  # re-allocated, warm-started
    cold = quadtraj.allocate_times(snap.mission.waypoint_array, "snap", 2.0, 0.5, 4.0)
    np.testing.assert_allclose(snap.times, cold.times, atol=1e-5)
    assert snap.curve.cost == pytest.approx(cold.energy, rel=1e-6)
    snap = st.set_waypoint(1, time=1.5)  # a node time: the timing becomes fixed
    assert snap.mission.timing.mode == "fixed"
    np.testing.assert_allclose(snap.times, [cold.times[0], 1.5, *cold.times[2:]])
    _same_plan(snap)


def test_hoops_move_resize_and_their_margins(nodes):
    mission = load_mission(MISSIONS / "paper_hoops.yaml")
    st = EditorState(mission)
    m0 = st.snapshot.hoop_check.margins.copy()
    snap = st.set_hoop(0, radius=0.7)
    assert snap.hoop_check.margins[0] == pytest.approx(m0[0] + 0.2, abs=1e-12)
    snap = st.set_hoop(1, center=[3.0, 3.0, 0.6], normal=[1.0, 0.0, 0.0])
    hoops = [quadtraj.Hoop(h.center, h.normal, h.radius) for h in snap.mission.hoops]
    check = quadtraj.check_hoops(snap.curve.trajectory, hoops)
    np.testing.assert_allclose(snap.hoop_check.margins, check.margins)
    snap = st.add_hoop([1.5, 1.5, 0.5], 0.3)
    assert len(snap.hoops) == 3
    snap = st.delete_hoop(2)
    assert len(snap.hoops) == 2 and snap.mission.hoops == st.mission.hoops


def test_edits_from_threads_apply_one_at_a_time(nodes):
    st = EditorState(nodes)
    seen = []
    st.on_change(lambda s: seen.append((s.version, s.checked)))
    go = threading.Barrier(4)

    def work(k):
        go.wait()
        st.set_waypoint(k % 4, position=[k + 5, k, k])

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert seen == [(v, checked) for v in (1, 2, 3, 4) for checked in (False, True)]
    np.testing.assert_allclose(st.mission.positions, [[k + 5, k, k] for k in range(4)])
    _same_plan(st.snapshot)


def test_save_is_lossless_and_atomic(tmp_path):
    mission = load_mission(MISSIONS / "paper_hoops.yaml")
    target = tmp_path / "course.yaml"
    save_mission(mission, target)
    assert load_mission(target) == mission
    before = target.read_bytes()

    def broken(tmp):
        tmp.write_text("half a fi")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, broken)
    assert target.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["course.yaml"]
    save_mission(mission, tmp_path / "course.json")
    assert load_mission(tmp_path / "course.json") == mission


@pytest.mark.parametrize(
    "name, expected",
    [
        ("../../evil", "evil.csv"),
        ("/etc/passwd", "passwd.csv"),
        ("..\\x.csv", "x.csv"),
        ("a b;c", "a_b_c.csv"),
        ("ok.csv", "ok.csv"),
    ],
)
def test_export_names_stay_in_the_folder(tmp_path, name, expected):
    path = export_path(tmp_path, name, ".csv")
    assert path == (tmp_path / expected).resolve()


@pytest.mark.parametrize("name", ["..", "", "...", "/"])
def test_export_names_without_a_name_are_refused(tmp_path, name):
    with pytest.raises(quadtraj.InvalidInputError, match="export name"):
        export_path(tmp_path, name, ".csv")


def test_exports_hold_the_planned_trajectory(tmp_path, nodes):
    snap = EditorState(nodes).snapshot
    traj = snap.curve.trajectory
    path = export(traj, tmp_path, "nodes", "Crazyflie CSV")
    back = read_as(path, "crazyflie-csv")
    np.testing.assert_allclose(
        back(snap.curve.time - traj.start_time), traj(snap.curve.time), atol=1e-9
    )
    back = read_as(export(traj, tmp_path, "nodes", "poly4d"), "poly4d")
    np.testing.assert_allclose(back(snap.curve.time), traj(snap.curve.time), atol=1e-5)
    assert export(traj, tmp_path, "nodes", "setpoints").read_text().count("\n") > 400
    with pytest.raises(quadtraj.InvalidInputError, match="export must be one of"):
        export(traj, tmp_path, "nodes", "gcode")


def test_new_file_starts_from_the_paper_case(tmp_path):
    mission, save = editor_mission(tmp_path / "new.yaml")
    assert save == tmp_path / "new.yaml" and not save.exists()
    np.testing.assert_allclose(mission.waypoint_array[:, 0], [0, 2, 3, 1])
    mission, save = editor_mission(MISSIONS / "crazyflie_waypoints.csv")
    assert save is None  # a CSV is not overwritten with YAML
    with pytest.raises(quadtraj.InvalidInputError, match="--output must end in"):
        editor_mission(None, tmp_path / "x.csv")


def test_speed_colours_and_orientations():
    c = speed_colors(np.array([0.0, 0.5, 1.0, 2.0]), peak=1.0)
    np.testing.assert_array_equal(c[[0, 2, 3]], SPEED_COLORS[[0, -1, -1]].astype(np.uint8))
    np.testing.assert_array_equal(c[1], SPEED_COLORS[2].astype(np.uint8))
    rng = np.random.default_rng(0)
    from scipy.spatial.transform import Rotation

    for n in [*rng.normal(size=(20, 3)), [0, 0, 1.0], [0, 0, -2.0]]:
        q = wxyz_from_z_axis(n)
        np.testing.assert_allclose(z_axis_from_wxyz(q), n / np.linalg.norm(n), atol=1e-12)
        r = Rotation.from_quat([q[1], q[2], q[3], q[0]])  # scipy's order is x, y, z, w
        np.testing.assert_allclose(r.apply([0, 0, 1.0]), n / np.linalg.norm(n), atol=1e-12)


def test_limit_marks_from_a_limits_result(nodes):
    from types import SimpleNamespace

    def check(iv):
        return SimpleNamespace(violations=np.array(iv, dtype=float).reshape(-1, 2))

    result = SimpleNamespace(
        ok=False,
        checks={"speed": check([[1.0, 2.0]]), "tilt": check([]), "thrust": check([[4.0, 4.5]])},
    )
    marks = marks_from_result(result)
    assert marks.ok is False and sorted(marks.intervals) == ["speed", "thrust"]
    np.testing.assert_array_equal(
        marks.violated_at([0.5, 1.5, 4.2, 5.0]), [False, True, True, False]
    )
    calls = []

    def checker(traj, mission):
        calls.append(traj.duration)
        return marks

    snap = EditorState(nodes, limits_checker=checker).snapshot
    assert snap.limits is marks and calls == [pytest.approx(5.0)]


def test_fly_tracks_and_reports_the_error(nodes):
    from quadtraj.editor.flight import fly

    mission = load_mission(MISSIONS / "paper_sine_cosine.yaml")
    snap = EditorState(mission).snapshot
    flight = fly(snap, "pd")
    r = flight.result
    assert r.status == "completed"
    ref = snap.curve.trajectory(r.time)[:, :3]
    np.testing.assert_allclose(
        flight.error_norm, np.linalg.norm(ref - r.state[:, :3], axis=1), atol=1e-12
    )
    assert "max error" in flight.summary()
    with pytest.raises(quadtraj.InvalidInputError, match="`controller` must be one of"):
        fly(snap, "lqr")
    assert isinstance(LimitMarks(None, {}, "x").violated_at([1.0]), np.ndarray)
