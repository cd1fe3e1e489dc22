"""The editor's server wiring without a browser: drags, refusals, save, export, flight."""

from __future__ import annotations

import asyncio
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("viser", reason="the editor extra (viser) is not installed")

import quadtraj
from quadtraj.editor.scene import wxyz_from_z_axis
from quadtraj.io.mission_file import load_mission

MISSIONS = Path(__file__).resolve().parents[2] / "examples" / "missions"


class Client:
    """Stands in for a page: records the notifications it is sent."""

    def __init__(self) -> None:
        self.notes = []

    def add_notification(self, title, body, **_):
        self.notes.append((title, body))


@pytest.fixture
def editor(tmp_path):
    shutil.copy(MISSIONS / "paper_hoops.yaml", tmp_path / "course.yaml")
    ed = quadtraj.edit(tmp_path / "course.yaml", port=0, open_browser=False, block=False)
    yield ed
    ed.stop()


def _drag(editor, handle, client, position, wxyz=(1.0, 0.0, 0.0, 0.0)):
    """What viser does with a pose from the page: await the handle's callbacks; then wait
    for the editor to apply the queued edit."""
    event = SimpleNamespace(
        client=client,
        phase="update",
        target=SimpleNamespace(position=np.asarray(position, float), wxyz=np.asarray(wxyz, float)),
    )
    for cb in handle._impl_aux.update_cb:
        asyncio.run(cb(event))
    assert editor.wait_idle(60)


def test_binds_localhost_and_a_free_port(editor):
    assert editor.host == "127.0.0.1" and editor.port > 0
    assert editor.url == f"http://127.0.0.1:{editor.port}/"


def test_dragging_a_handle_replans(editor):
    c = Client()
    assert editor._wp_handle.name == "/waypoints/0"  # the selected waypoint's handle
    editor.arrive("select_wp", c, select=("wp", 2), index=2)
    assert editor.wait_idle(60)
    assert editor._wp_handle.name == "/waypoints/2"
    np.testing.assert_allclose(editor._wp_handle.position, editor.state.mission.positions[2])
    _drag(editor, editor._wp_handle, c, [1.8, 2.4, 0.9])
    snap = editor.state.snapshot
    assert snap.version == 1 and snap.mission.waypoints[2] == (1.8, 2.4, 0.9)
    ref = quadtraj.plan(snap.mission.waypoint_array, snap.times, "snap")
    np.testing.assert_allclose(
        snap.curve.trajectory.coefficients, ref.trajectory.coefficients, rtol=1e-9, atol=1e-9
    )
    assert editor.panel.position.value == pytest.approx((1.8, 2.4, 0.9))
    normal = np.array([0.0, 1.0, 0.0])
    _drag(editor, editor._hoop_handle, c, [1.0, 1.2, 0.0], wxyz_from_z_axis(normal))
    hoop = editor.state.mission.hoops[0]
    np.testing.assert_allclose(hoop.center, [1.0, 1.2, 0.0])
    np.testing.assert_allclose(hoop.normal, normal, atol=1e-12)
    assert len(editor.round_trips_ms) == 2 and not c.notes
    assert editor.selected_waypoint == 2


def test_a_refused_edit_is_shown_and_the_panel_restored(editor):
    c = Client()
    before = editor.state.snapshot
    editor.arrive("select_wp", c, select=("wp", 2), index=2)
    editor.arrive("set_waypoint", c, index=editor.arrival_selection("wp"), time=-1.0)
    assert editor.wait_idle(60)
    assert editor.queue.log[-1].status == "refused"
    assert editor.state.snapshot is before
    assert "strictly increasing" in c.notes[0][1]
    assert "refused:" in editor.panel.error.content
    assert editor.panel.time.value == pytest.approx(before.times[2])


def test_save_export_and_fly(editor, tmp_path):
    editor.state.set_waypoint(1, position=[1.3, 1.2, 0.3])
    assert editor.state.dirty
    assert editor.save() == (tmp_path / "course.yaml").resolve()
    assert load_mission(tmp_path / "course.yaml") == editor.state.mission
    assert not editor.state.dirty
    path = editor.export("../up/../../x", "poly4d")
    assert path == (tmp_path / "x.bin").resolve()
    flight = editor.fly("geometric")
    assert flight.result.status == "completed" and flight.version == 1
    assert editor.panel.flight_time.max == pytest.approx(float(flight.time[-1]))


def test_no_file_means_no_save(tmp_path):
    ed = quadtraj.edit(None, port=0, open_browser=False, block=False)
    try:
        with pytest.raises(quadtraj.InvalidInputError, match="no mission file to save to"):
            ed.save()
    finally:
        ed.stop()
    assert list(tmp_path.iterdir()) == []


def test_autosave_writes_every_accepted_edit(tmp_path):
    shutil.copy(MISSIONS / "paper_nodes_0231.yaml", tmp_path / "nodes.yaml")
    ed = quadtraj.edit(
        tmp_path / "nodes.yaml", port=0, open_browser=False, block=False, autosave=True
    )
    try:
        ed.state.set_waypoint(2, position=[3.0, 2.5, 3.0])
        assert load_mission(tmp_path / "nodes.yaml") == ed.state.mission
        assert not ed.state.dirty
        before = (tmp_path / "nodes.yaml").read_bytes()
        ed.arrive("set_waypoint", Client(), index=2, time=0.1)  # refused
        assert ed.wait_idle(60) and ed.queue.log[-1].status == "refused"
        assert (tmp_path / "nodes.yaml").read_bytes() == before
    finally:
        ed.stop()
