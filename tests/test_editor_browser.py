"""The editor end to end in a real headless Chromium (Debian's package, driven by Playwright).

Skipped, with the reason, when viser, Playwright or /usr/bin/chromium is missing, or the
browser cannot start. The server runs on 127.0.0.1 on a free port; edits go through
the page's panel (typing into its inputs, clicking its buttons), and the server's
re-planned trajectory is checked against :func:`quadtraj.plan` on the edited waypoints.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("viser", reason="the editor extra (viser) is not installed")
sync_api = pytest.importorskip(
    "playwright.sync_api", reason="playwright is not installed (pip install playwright)"
)

import quadtraj  # noqa: E402
from quadtraj.editor.scene import speed_colors  # noqa: E402
from quadtraj.io.formats import read_as  # noqa: E402
from quadtraj.io.mission_file import load_mission  # noqa: E402

CHROMIUM = Path("/usr/bin/chromium")
MISSIONS = Path(__file__).resolve().parents[1] / "examples" / "missions"
VIEW = {"width": 640, "height": 480}  # small: the scene renders in software
SHOT_VIEW = {"width": 1000, "height": 700}
SCREENSHOT = os.environ.get("QUADTRAJ_EDITOR_SCREENSHOT")  # where to keep the picture


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip("no /usr/bin/chromium (apt-get install chromium)")
    pw = sync_api.sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=str(CHROMIUM))
    except Exception as exc:  # a browser that cannot start here: say why
        pw.stop()
        pytest.skip(f"chromium does not start: {' '.join(str(exc).split())[:200]}")
    yield b
    b.close()
    pw.stop()


@pytest.fixture
def editor(tmp_path):
    shutil.copy(MISSIONS / "paper_hoops.yaml", tmp_path / "course.yaml")
    ed = quadtraj.edit(tmp_path / "course.yaml", port=0, open_browser=False, block=False)
    yield ed
    ed.stop()


def _open(browser, url, view=VIEW):
    """A page on the editor, with the 3-D canvas hidden until :func:`_show_scene`.

    The scene renders in software here (SwiftShader), a frame taking up to seconds on a
    loaded machine; hidden, the page still receives and applies every scene update.
    """
    page = browser.new_page(viewport=view)
    page.set_default_timeout(120_000)  # a loaded machine: slow, but never silently skipped
    page.add_init_script(
        "document.addEventListener('DOMContentLoaded', () => {"
        "const s = document.createElement('style'); s.id = 'hide-scene';"
        "s.textContent = 'canvas { display: none !important; }';"
        "document.head.appendChild(s); });"
    )
    page.goto(url)
    _wait_text(page, "version 0", timeout=120_000)
    return page


def _show_scene(page) -> None:
    page.evaluate(
        "document.getElementById('hide-scene')?.remove();"
        "document.querySelectorAll('.mantine-Notification-closeButton')"
        ".forEach(b => b.click())"
    )


def _wait_text(page, text: str, timeout: float = 60_000):
    """Wait until the page shows ``text``; polls on a timer (frames are slow in software)."""
    return page.wait_for_function(
        "t => document.body.innerText.includes(t)", arg=text, polling=50, timeout=timeout
    )


def _inputs(page, handle, label: str | None = None) -> list:
    """The page's inputs of a panel element (a vector's are consecutive).

    Found by the element's id, or by its label's text (``label``, or the handle's: a
    server in another process, whose handles are not at hand).
    """
    index = page.evaluate(
        """([id, text]) => {
        const all = [...document.querySelectorAll('input, textarea')];
        let i = id ? all.findIndex(e => e.id === id) : -1;
        if (i < 0) {
            const l = [...document.querySelectorAll('label')].find(e => e.innerText === text);
            let box = l;  // the nearest enclosing box that holds an input
            while (box && !box.querySelector('input, textarea')) box = box.parentElement;
            i = box ? all.indexOf(box.querySelector('input, textarea')) : -1;
        }
        return i; }""",
        [handle._impl.uuid if handle is not None else "", label or handle.label],
    )
    assert index >= 0, "panel element not on the page"
    return [page.locator("input, textarea").nth(index + k) for k in range(3)]


def _type(field, value) -> None:
    field.fill(str(value), force=True)
    field.press("Enter")


def _wait_selected(editor, index: int, timeout: float = 60.0) -> None:
    """Wait until the server has applied a waypoint selection (the callbacks of two quick
    edits in different fields may run in either order)."""
    end = time.monotonic() + timeout
    while editor.selected_waypoint != index:
        assert time.monotonic() < end, f"waypoint {index} was not selected within {timeout} s"
        time.sleep(0.02)


def _wait_value(field, value: float, timeout: float = 60.0) -> None:
    """Wait until an input shows ``value`` (to the panel's step of 1e-3)."""
    end = time.monotonic() + timeout
    while True:
        try:
            if abs(float(field.input_value()) - value) <= 1e-3:
                return
        except ValueError:
            pass  # an empty or partial field
        assert time.monotonic() < end, f"the field did not show {value} within {timeout} s"
        time.sleep(0.02)


def _wait_version(page, version: int) -> None:
    _wait_text(page, f"version {version} ")


def _click(page, text: str) -> None:
    page.get_by_role("button", name=text, exact=True).click(force=True)


def test_panel_edit_replans_saves_and_draws(browser, editor, tmp_path):
    page = _open(browser, editor.url, SHOT_VIEW)
    p = editor.panel
    _type(_inputs(page, p.time)[0], 0.0)  # the time it has: no new version
    x = _inputs(page, p.index)[0]
    _type(x, 1)
    pos = _inputs(page, p.position)
    _type(pos[2], 0.4)  # z of waypoint 1
    _wait_version(page, 1)
    snap = editor.state.snapshot
    assert snap.version == 1
    assert snap.mission.waypoints[1][2] == pytest.approx(0.4)
    # the server's trajectory is quadtraj.plan's on the edited waypoints and its times
    ref = quadtraj.plan(snap.mission.waypoint_array, snap.times, "snap")
    np.testing.assert_allclose(
        snap.curve.trajectory.coefficients, ref.trajectory.coefficients, rtol=1e-9, atol=1e-9
    )
    # the allocation re-ran on the edit: it matches a cold one on the edited mission
    cold = quadtraj.allocate_times(**snap.mission.allocation_arguments())
    np.testing.assert_allclose(snap.times, cold.times, atol=1e-4)
    _check_screenshot(page, tmp_path)
    # save through the page, read the YAML back
    _click(page, "save mission")
    _wait_text(page, "saved version 1")
    assert load_mission(tmp_path / "course.yaml") == snap.mission
    # export through the page: the Crazyflie CSV holds the server's trajectory
    _click(page, "Crazyflie CSV")
    _wait_text(page, "wrote")
    cf = read_as(tmp_path / "course.csv", "crazyflie-csv")
    np.testing.assert_allclose(cf(snap.curve.time)[:, :3], snap.curve.position, atol=1e-9)
    page.close()


def _check_screenshot(page, tmp_path) -> None:
    from PIL import Image

    path = Path(SCREENSHOT) if SCREENSHOT else tmp_path / "editor.png"
    _show_scene(page)
    page.wait_for_timeout(3000)  # a few frames
    page.screenshot(path=str(path), timeout=90_000)
    img = np.asarray(Image.open(path).convert("RGB")).astype(float)
    scene = img[:, : int(0.55 * img.shape[1])]  # left of the panel
    assert scene.reshape(-1, 3).std(axis=0).max() > 10, "blank screenshot"
    # pixels of the speed colours away from green (the rings are green)
    palette = speed_colors(np.r_[np.linspace(0, 0.3, 20), np.linspace(0.65, 1, 20)], 1.0)
    d = np.linalg.norm(scene[:, :, None, :] - palette[None, None].astype(float), axis=-1)
    assert (d.min(axis=-1) < 25).sum() > 50, "no pixels of the speed-coloured path"


def test_refused_edit_changes_nothing_and_two_pages_share(browser, editor, tmp_path):
    a, b = _open(browser, editor.url), _open(browser, editor.url)
    p = editor.panel
    before = editor.state.snapshot
    _type(_inputs(a, p.index)[0], 2)
    _wait_selected(editor, 2)  # the time edit reads the selection when it runs
    _type(_inputs(a, p.time)[0], 0.5)  # before node 1's time: out of order
    _wait_text(a, "refused:")
    assert "strictly increasing" in a.inner_text("body")
    assert editor.state.snapshot.version == before.version
    assert editor.state.mission == before.mission
    # two pages edit in turn: each edit applies to the shared state, and both pages see it
    _type(_inputs(b, p.index)[0], 1)
    _wait_selected(editor, 1)
    for version, (page, z) in enumerate(((a, 0.3), (b, 0.35)), start=1):
        _type(_inputs(page, p.position)[2], z)
        _wait_version(a, version)
        _wait_version(b, version)
        assert editor.state.snapshot.version == version
        assert editor.state.mission.waypoints[1][2] == pytest.approx(z)
    for page in (a, b):
        _wait_value(_inputs(page, p.position)[2], 0.35)
    # an export name with ../ stays in the mission's folder
    name = _inputs(a, p.export_name)[0]
    name.fill("../../escape", force=True)
    _click(a, "setpoints")
    _wait_text(a, "escape.csv")
    assert (tmp_path / "escape.csv").is_file()
    assert not (tmp_path.parent / "escape.csv").exists()
    assert not (tmp_path.parent.parent / "escape.csv").exists()
    a.close()
    b.close()


_SET_INPUT = """([i, value]) => {
    const el = document.querySelectorAll('input')[i];
    const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;
    el.focus();
    window.t0 = performance.now();
    set.call(el, value);
    el.dispatchEvent(new Event('input', {bubbles: true}));
    el.dispatchEvent(new KeyboardEvent('keydown', {key: 'Enter', bubbles: true})); }"""


def test_round_trip_20_waypoints(browser, tmp_path, capsys):
    """Edit -> new curve on the page, 20 waypoints, measured in the browser (printed)."""
    rng = np.random.default_rng(3)
    w = np.cumsum(rng.uniform(-1, 1, size=(20, 3)), axis=0)
    mission = quadtraj.io.mission_file.mission_from_dict(
        {"waypoints": w.tolist(), "times": np.arange(20.0).tolist()}
    )
    ed = quadtraj.edit(mission, output=tmp_path / "m.yaml", port=0, open_browser=False, block=False)
    try:
        page = _open(browser, ed.url)
        # on the page's clock, from the input event that carries the new value (set in the
        # page, as typing does, without the driver's own round trips) to the status line
        # showing the new version, which comes in the same flushed batch as the new curve
        page.evaluate("""() => { window.seen = {}; new MutationObserver(() => {
            const m = document.body.innerText.match(/version (\\d+) /);
            if (m && !(m[1] in window.seen)) window.seen[m[1]] = performance.now(); })
            .observe(document.body, {subtree: true, childList: true, characterData: true}); }""")
        index = (
            page.evaluate(
                "id => [...document.querySelectorAll('input')].findIndex(e => e.id === id)",
                ed.panel.position._impl.uuid,
            )
            + 2
        )  # z
        trips = {"canvas hidden": [], "canvas drawn": []}
        for k in range(1, 11):
            if k == 6:
                _show_scene(page)  # the same with the scene rendered (in software) too
            page.evaluate(_SET_INPUT, [index, f"{0.1 * k:.1f}"])
            page.wait_for_function("v => v in window.seen", arg=str(k), polling=20)
            trips["canvas hidden" if k < 6 else "canvas drawn"].append(
                page.evaluate("v => window.seen[v] - window.t0", str(k))
            )
        assert ed.state.mission.waypoints[0][2] == pytest.approx(1.0)
        snap = ed.state.snapshot
        ref = quadtraj.plan(snap.mission.waypoint_array, snap.times, "snap")
        np.testing.assert_allclose(
            snap.curve.trajectory.coefficients, ref.trajectory.coefficients, rtol=1e-9, atol=1e-9
        )
        with capsys.disabled():
            print(
                "\neditor round trip, 20 waypoints, medians: "
                + ", ".join(f"page ({k}) {np.median(v):.1f} ms" for k, v in trips.items())
                + f", server plan+scene {np.median(ed.round_trips_ms):.1f} ms"
            )
        page.close()
    finally:
        ed.stop()


def _screen_point(camera, point) -> tuple[float, float]:
    """Pixel (u, v) of a world point (m) in the page's view, from the camera it reports.

    viser's camera pose maps camera to world coordinates, OpenCV-style (x right, y down,
    looking along +z); ``fov`` is vertical, in radians.
    """
    from scipy.spatial.transform import Rotation

    w, x, y, z = camera.wxyz
    p = Rotation.from_quat([x, y, z, w]).inv().apply(np.asarray(point) - camera.position)
    f = 0.5 * camera.image_height / np.tan(0.5 * camera.fov)
    return 0.5 * camera.image_width + f * p[0] / p[2], 0.5 * camera.image_height + f * p[1] / p[2]


def test_mouse_drag_moves_a_waypoint(browser, tmp_path):
    shutil.copy(MISSIONS / "paper_nodes_0231.yaml", tmp_path / "nodes.yaml")
    ed = quadtraj.edit(tmp_path / "nodes.yaml", port=0, open_browser=False, block=False)
    try:
        page = _open(browser, ed.url, SHOT_VIEW)
        _show_scene(page)
        page.wait_for_function(
            "() => document.querySelector('canvas')?.clientWidth > 0", polling=100
        )
        page.wait_for_timeout(2000)  # the page reports its camera
        (client,) = ed.server.get_clients().values()
        start = np.array(ed.state.mission.positions[1])
        # grab the handle's vertical arrow and pull it up by half a metre
        grab = _screen_point(client.camera, start + np.array([0, 0, 0.18]))
        drop = _screen_point(client.camera, start + np.array([0, 0, 0.68]))
        page.mouse.move(*grab)
        page.mouse.down()
        for k in range(1, 11):
            page.mouse.move(
                grab[0] + (drop[0] - grab[0]) * k / 10, grab[1] + (drop[1] - grab[1]) * k / 10
            )
            page.wait_for_timeout(100)
        page.mouse.up()
        page.wait_for_function("() => !document.body.innerText.includes('version 0 ')", polling=50)
        page.wait_for_timeout(1000)
        snap = ed.state.snapshot
        moved = np.array(snap.mission.positions[1]) - start
        assert moved[2] > 0.2 and np.abs(moved[:2]).max() < 1e-9, moved  # up, along z only
        ref = quadtraj.plan(snap.mission.waypoint_array, snap.times, "snap")
        np.testing.assert_allclose(
            snap.curve.trajectory.coefficients, ref.trajectory.coefficients, rtol=1e-9, atol=1e-9
        )
        page.close()
    finally:
        ed.stop()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_cli_server_killed_after_save_keeps_the_file(browser, tmp_path):
    shutil.copy(MISSIONS / "paper_nodes_0231.yaml", tmp_path / "nodes.yaml")
    port = _free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "quadtraj.cli",
            "edit",
            str(tmp_path / "nodes.yaml"),
            "--port",
            str(port),
            "--no-open",
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stderr.readline()
        assert f"http://127.0.0.1:{port}/" in line, line
        page = _open(browser, f"http://127.0.0.1:{port}/")
        x = _inputs(page, None, "x, y, z (m)")[0]
        _type(x, 0.25)
        _wait_version(page, 1)
        _click(page, "save mission")
        _wait_text(page, "saved version 1")
        _type(x, 0.75)
        _wait_version(page, 2)  # edited after the save, then killed
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        saved = load_mission(tmp_path / "nodes.yaml")
        assert saved.waypoints[0][0] == pytest.approx(0.25)
        assert [f.name for f in tmp_path.iterdir()] == ["nodes.yaml"]  # no temp file left
        page.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
