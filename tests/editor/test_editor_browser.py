"""The editor end to end in a real headless Chromium (Debian's package, driven by Playwright).

Skipped, with the reason, when viser, Playwright or /usr/bin/chromium is missing, or the
browser cannot start. The server runs on 127.0.0.1 on a free port; edits go through
the page's panel (typing into its inputs, clicking its buttons), and the server's
re-planned trajectory is checked against :func:`quadtraj.plan` on the edited waypoints.
"""

from __future__ import annotations

import itertools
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

import quadtraj
from quadtraj.editor.scene import speed_colors
from quadtraj.io.formats import read_as
from quadtraj.io.mission_file import load_mission

CHROMIUM = Path("/usr/bin/chromium")
MISSIONS = Path(__file__).resolve().parents[2] / "examples" / "missions"
VIEW = {"width": 640, "height": 480}  # small: the scene renders in software
SHOT_VIEW = {"width": 1000, "height": 700}
SCREENSHOT = os.environ.get("QUADTRAJ_EDITOR_SCREENSHOT")  # where to keep the picture


@pytest.fixture(scope="module")
def browser():
    # skipped here, not at import: a module skipped whole collects no test, and pytest run
    # on this file alone (as `make test` does) then exits with 5 instead of 0
    pytest.importorskip("viser", reason="the editor extra (viser) is not installed")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="playwright is not installed (pip install playwright)"
    )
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


def _open(browser, url, view=VIEW, init: str | None = None):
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
    if init is not None:
        page.add_init_script(init)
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


def _wait_value(field, value: float, timeout: float = 60.0, who: str = "the page") -> None:
    """Wait until an input shows ``value`` (to the panel's step of 1e-3)."""
    end = time.monotonic() + timeout
    while True:
        try:
            if abs(float(field.input_value()) - value) <= 1e-3:
                return
        except ValueError:
            pass  # an empty or partial field
        assert time.monotonic() < end, (
            f"{who}: the field did not show {value} within {timeout} s: {field.input_value()!r}"
        )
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
    _type(x, 1)  # the next edit, not waited for, is made for waypoint 1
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


def _input_index(page, handle, k: int = 0) -> int:
    """Index in ``document.querySelectorAll('input')`` of a panel element's ``k``-th input."""
    i = page.evaluate(
        "id => [...document.querySelectorAll('input')].findIndex(e => e.id === id)",
        handle._impl.uuid,
    )
    assert i >= 0, "panel element not on the page"
    return i + k


# Types into an input as a user would (the native value setter, an input event, Enter),
# then waits until the page has handed the change to its websocket (viser's page sends
# the panel's changes through one sender that keeps only the latest of those made while
# it waits 50 ms after each send, so waiting for a page's own send keeps every edit);
# nothing waits for the server.
_WATCH_SENDS = """window.__sent = [];
const W = window.Worker;
window.Worker = class extends W { postMessage(data, ...rest) {
  if (data && data.type === 'send' && data.message.type === 'GuiUpdateMessage')
    window.__sent.push([performance.now(), data.message.uuid]);
  return super.postMessage(data, ...rest); } };"""
_DISPATCH = """async ([i, value, uuid]) => {
    const el = document.querySelectorAll('input')[i];
    const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;
    for (let attempt = 1; attempt <= 3; attempt++) {
        el.focus();
        const t0 = performance.now();
        set.call(el, value);
        el.dispatchEvent(new Event('input', {bubbles: true}));
        el.dispatchEvent(new KeyboardEvent('keydown', {key: 'Enter', bubbles: true}));
        while (performance.now() - t0 < 5000) {
            if (window.__sent.some(([t, u]) => t >= t0 && u === uuid)) return attempt;
            await new Promise(r => setTimeout(r, 5));
        }
    }
    throw new Error(`the page did not send ${value}: the input holds ${el.value}`); }"""


def _dispatch(page, i: int, value: str, handle) -> int:
    """Type ``value`` into the page's ``i``-th input (of ``handle``); returns the number of
    tries. Under load, viser's number input now and then sends nothing for a value typed
    into it while the server is updating the panel (the field then shows the server's
    value, as if the typing came first): the value is then typed again, up to 3 times."""
    return page.evaluate(_DISPATCH, [i, value, handle._impl.uuid])


def _replay(mission, outcomes):
    """The final state of applying the server's applied edits, in its order, to
    ``mission`` in a new state; checks that each is refused or accepted as it was."""
    from quadtraj.editor.state import EditorState

    st = EditorState(mission)
    for out in outcomes:
        name, args = out.edit.name, dict(out.edit.args)
        if name.startswith("select_"):
            continue  # selections change no state; the edits carry their index
        assert name == "set_waypoint", name
        try:
            st.set_waypoint(args.pop("index"), **args)
            refused = False
        except quadtraj.QuadtrajError:
            refused = True
        assert refused == (out.status == "refused"), (out, refused)
        assert st.snapshot.version == out.version, out
    return st


def test_refused_edit_changes_nothing_and_two_pages_share(browser, editor, tmp_path):
    a, b = (_open(browser, editor.url, init=_WATCH_SENDS) for _ in range(2))
    p = editor.panel
    before = editor.state.snapshot
    index, time_ = _input_index(a, p.index), _input_index(a, p.time)
    # select waypoint 2 and give it a time before node 1's, without waiting in between:
    # the time edit is made for waypoint 2, whichever thread runs what when
    _dispatch(a, index, "2", p.index)
    _dispatch(a, time_, "0.5", p.time)
    _wait_text(a, "refused:")
    assert "strictly increasing" in a.inner_text("body")
    assert editor.wait_idle(60)
    refused = editor.queue.log[-1]
    assert refused.status == "refused" and refused.edit.args == {"time": 0.5, "index": 2}
    assert editor.state.snapshot.version == before.version
    assert editor.state.mission == before.mission
    # two pages edit at once, interleaved, neither waiting for its edits to apply (each
    # value differs from any the field can hold then: viser sends only changes)
    pos = _input_index(a, p.position)
    plans = {
        a: [(index, "1"), (pos + 2, "0.31"), (pos, "1.23"), (index, "3"), (pos + 2, "0.17")],
        b: [(index, "0"), (pos + 1, "2.57"), (pos + 2, "0.93"), (index, "2"), (pos + 1, "1.41")],
    }
    start = len(editor.queue.log)
    for k in range(5):  # a, b, a, b, ...: each page's edit as soon as its page may send it
        for page, plan in plans.items():
            i, text = plan[k]
            _dispatch(page, i, text, p.index if i == index else p.position)
    _wait_log(editor, start + sum(len(plan) for plan in plans.values()))
    log = list(editor.queue.log)[start:]
    ran = [out for out in log if out.status != "superseded"]
    # one at a time, in arrival order; every arrival accounted for once
    assert [out.edit.seq for out in ran] == sorted(out.edit.seq for out in ran)
    assert sorted(out.edit.seq for out in log) == list(range(log[0].edit.seq, log[-1].edit.seq + 1))
    # each page's edits arrived in the order it made them, with the values it typed
    arrivals = [out.edit for out in sorted(log, key=lambda o: o.edit.seq)]
    ids = {a: refused.edit.client_id}
    ids[b] = next(e.client_id for e in arrivals if e.client_id != ids[a])
    for page, plan in plans.items():
        mine = [e for e in arrivals if e.client_id == ids[page]]
        assert len(mine) == len(plan)
        for (i, text), edit in zip(plan, mine, strict=True):
            if i == index:
                assert (edit.name, edit.args) == ("select_wp", {"index": int(text)})
            else:
                assert edit.name == "set_waypoint"
                assert edit.args["position"][i - pos] == pytest.approx(float(text))
    clients = [e.client_id for e in arrivals]
    assert sum(x != y for x, y in itertools.pairwise(clients)) >= 3, clients  # interleaved
    # the final state is that of applying the edits in the server's order
    replayed = _replay(
        before.mission, [out for out in editor.queue.log if out.status != "superseded"]
    )
    assert replayed.mission == editor.state.mission
    np.testing.assert_allclose(replayed.snapshot.times, editor.state.snapshot.times, atol=1e-9)
    # both pages show it
    final = editor.state.snapshot
    shown = final.mission.positions[editor.selected_waypoint]
    for who, page in (("a", a), ("b", b)):
        _wait_version(page, final.version)
        page.evaluate("document.activeElement?.blur()")  # the typing is done
        for k in range(3):
            _wait_value(_inputs(page, p.position)[k], float(shown[k]), who=f"page {who}")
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


def _wait_log(editor, count: int, timeout: float = 60.0) -> None:
    """Wait until ``count`` edits are in the server's log and none is pending."""
    end = time.monotonic() + timeout
    while len(editor.queue.log) < count or not editor.wait_idle(0):
        assert time.monotonic() < end, (
            f"{len(editor.queue.log)} of {count} edits arrived: "
            + "; ".join(f"{o.edit.name} {o.edit.args} {o.status}" for o in editor.queue.log)
        )
        time.sleep(0.02)


_SET_INPUT = """([i, value]) => {
    const el = document.querySelectorAll('input')[i];
    const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;
    el.focus();
    const t0 = performance.now();
    set.call(el, value);
    el.dispatchEvent(new Event('input', {bubbles: true}));
    el.dispatchEvent(new KeyboardEvent('keydown', {key: 'Enter', bubbles: true}));
    return t0; }"""

# On the page's clock (ms): when each batch of server messages that updates the main
# path reaches the page (from viser's websocket worker, before the page applies it)...
_WATCH_BATCHES = """window.__rt = {batches: [], renders: [], status: {}, frames: []};
const W = window.Worker;
window.Worker = class extends W { constructor(...a) { super(...a);
  this.addEventListener('message', e => {
    const m = e.data && e.data.messages;
    if (m && m.some(x => x.name === '/path/main')) window.__rt.batches.push(performance.now());
  }); } };"""
# ...when the status line shows each version (the panel's commit), the end of every frame,
# and of every frame that draws a new geometry of the main path (the 5 px line), with its
# segments.
_WATCH_PAGE = """() => {
  new MutationObserver(() => {
    const m = document.body.innerText.match(/version (\\d+) /);
    if (m && !(m[1] in window.__rt.status)) window.__rt.status[m[1]] = performance.now(); })
  .observe(document.body, {subtree: true, childList: true, characterData: true});
  const scene = window.__viserMutable.scene;
  let last = null;
  scene.onAfterRender = () => {
    window.__rt.frames.push(performance.now());
    let geo = null;
    scene.traverse(o => { if (o.type === 'LineSegments2' && o.material.linewidth === 5)
      geo = o.geometry; });
    if (geo !== null && geo !== last) {
      last = geo;
      window.__rt.renders.push([performance.now(),
        Array.from(geo.attributes.instanceStart.data.array)]);
    }
  }; }"""


def _drawn_at(page, t0: float, curve, timeout: float = 60.0) -> float:
    """Page time (ms) of the first frame after ``t0`` that drew ``curve``'s positions
    (S, 3) as the main path (to float32 precision)."""
    want = np.stack([curve[:-1], curve[1:]], axis=1).reshape(-1)
    end = time.monotonic() + timeout
    seen = 0
    while True:
        renders = page.evaluate("k => window.__rt.renders.slice(k)", seen)
        for t, points in renders:
            if t > t0 and len(points) == len(want) and np.allclose(points, want, atol=1e-4):
                return t
        seen += len(renders)
        assert time.monotonic() < end, "the new curve was not drawn"
        time.sleep(0.05)


def test_round_trip_20_waypoints(browser, tmp_path, capsys):
    """Edit -> new curve drawn on the page, 20 waypoints, measured in the browser (printed).

    On the page's clock, from the input event that carries the new value (set in the page,
    as typing does, without the driver's own round trips) to the end of the first frame
    whose main path is the server's new curve, with the canvas drawn (in software here).
    """
    rng = np.random.default_rng(3)
    w = np.cumsum(rng.uniform(-1, 1, size=(20, 3)), axis=0)
    mission = quadtraj.io.mission_file.mission_from_dict(
        {"waypoints": w.tolist(), "times": np.arange(20.0).tolist()}
    )
    ed = quadtraj.edit(mission, output=tmp_path / "m.yaml", port=0, open_browser=False, block=False)
    planned = {}
    ed.state.on_change(lambda snap: planned.setdefault(snap.version, snap.curve.position))
    try:
        page = browser.new_page(viewport=VIEW)
        page.set_default_timeout(120_000)
        page.add_init_script(_WATCH_BATCHES)
        page.goto(ed.url)
        _wait_text(page, "version 0", timeout=120_000)
        page.wait_for_function("() => window.__viserMutable?.scene", polling=50)
        page.evaluate(_WATCH_PAGE)
        page.wait_for_timeout(2000)  # the first frames
        index = _input_index(page, ed.panel.position, 2)  # z of waypoint 0
        rows = []
        for k in range(1, 25):
            t0 = page.evaluate(_SET_INPUT, [index, f"{0.05 * k:.2f}"])
            _wait_version(page, k)
            drawn = _drawn_at(page, t0, planned[k])
            rt = page.evaluate("() => window.__rt")
            batch = min(t for t in rt["batches"] if t > t0)
            rows.append((batch - t0, rt["status"][str(k)] - t0, drawn - t0))
            page.wait_for_timeout(300)  # the frames of this edit settle
        assert ed.state.mission.waypoints[0][2] == pytest.approx(1.2)
        snap = ed.state.snapshot
        ref = quadtraj.plan(snap.mission.waypoint_array, snap.times, "snap")
        np.testing.assert_allclose(
            snap.curve.trajectory.coefficients, ref.trajectory.coefficients, rtol=1e-9, atol=1e-9
        )
        gaps = np.diff(page.evaluate("() => window.__rt.frames"))
        gaps = gaps[gaps < 1000]  # within the runs of frames viser draws after a change
        med = np.median(np.array(rows), axis=0)
        with capsys.disabled():
            print(
                f"\neditor round trip, 20 waypoints, medians of {len(rows)} edits "
                f"(load average {os.getloadavg()[0]:.1f}): input -> curve drawn "
                f"{med[2]:.1f} ms (curve's message at the page {med[0]:.1f} ms, status "
                f"shown {med[1]:.1f} ms); server: arrival -> curve sent "
                f"{np.median(ed.round_trips_ms):.1f} ms, -> checks sent "
                f"{np.median(ed.check_trips_ms):.1f} ms; frames {np.median(gaps):.0f} ms "
                f"apart (median of {len(gaps)})"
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
        # a click on waypoint 1's sphere selects it, and its handle appears there
        page.mouse.click(*_screen_point(client.camera, start))
        end = time.monotonic() + 60
        while ed.selected_waypoint != 1 or not ed.wait_idle(0):
            assert time.monotonic() < end, "a click on the node did not select it"
            time.sleep(0.05)
        assert ed._wp_handle.name == "/waypoints/1"
        page.wait_for_timeout(2000)  # the handle drawn there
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
