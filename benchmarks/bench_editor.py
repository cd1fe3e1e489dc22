"""Editor round trip: from an edit to the new curve in the scene, server side, by size.

For each number of waypoints, one waypoint is moved ``--repeat`` times and these
stages are timed (medians, ms):

* ``plan``: :class:`quadtraj.editor.EditorState` alone, the first step of a version
  (validate the edited mission, plan minimum snap, plan minimum jerk beside it, sample
  both), which is all the page needs to draw the new curve;
* ``+checks``: the whole edit in the state (the plan, then the hoop crossings and
  margins and the limits check);
* ``curve out``: through a running viser server, from the edit's arrival (queued as a
  page's edit is) to the flush of the new curve and panel, with no page open;
* ``curve out, 1 page`` and ``checks out, 1 page``: the same with one websocket client
  connected, which receives every message (a plain client from the ``websockets``
  package, viser's own dependency, that reads and discards; no browser), to the flush
  of the curve and to the later flush of the checks.

The time to the new curve on a page in Chromium is measured by
``tests/editor/test_editor_browser.py::test_round_trip_20_waypoints`` (printed with ``-s``).

    python benchmarks/bench_editor.py [--repeat 30] [--sizes 5 20 50]
"""

from __future__ import annotations

import argparse
import asyncio
import threading
import time

import numpy as np

from quadtraj.editor.state import EditorState
from quadtraj.io.mission_file import mission_from_dict


def mission(n: int, seed: int = 0):
    w = np.cumsum(np.random.default_rng(seed).uniform(-1, 1, size=(n, 3)), axis=0)
    return mission_from_dict(
        {
            "waypoints": w.tolist(),
            "times": np.arange(n, dtype=float).tolist(),
            "hoops": [{"center": w[n // 2].tolist(), "radius": 0.5}],
        }
    )


def time_state(n: int, repeat: int) -> tuple[float, float]:
    st = EditorState(mission(n))
    out, plan = [], []
    for k in range(repeat):
        start = time.perf_counter()
        snap = st.set_waypoint(
            n // 2, position=st.mission.positions[n // 2] + [0, 0, 0.01 * (k + 1)]
        )
        out.append(time.perf_counter() - start)
        plan.append(snap.plan_seconds)
    return 1e3 * float(np.median(plan)), 1e3 * float(np.median(out))


def _listen(url: str, stop: threading.Event) -> threading.Thread:
    import websockets.asyncio.client as wsc
    from websockets.exceptions import ConnectionClosed

    async def run():
        async with wsc.connect(
            url, subprotocols=["viser-v" + _viser_version()], max_size=None
        ) as ws:
            while not stop.is_set():
                try:
                    await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    pass
                except ConnectionClosed:  # the server stopped
                    return

    t = threading.Thread(target=lambda: asyncio.run(run()), daemon=True)
    t.start()
    return t


def _viser_version() -> str:
    import viser

    return viser.__version__


def time_server(n: int, repeat: int, client: bool) -> tuple[float, float]:
    from quadtraj.editor.server import Editor

    ed = Editor(EditorState(mission(n)), save_path=None, port=0)
    stop = threading.Event()
    try:
        if client:
            _listen(f"ws://127.0.0.1:{ed.port}", stop)
            time.sleep(1.0)
        for k in range(repeat):
            p = ed.state.mission.positions[n // 2] + [0, 0, 0.01 * (k + 1)]
            ed.arrive("set_waypoint", None, index=n // 2, position=p)
            assert ed.wait_idle(60)
        return float(np.median(ed.round_trips_ms)), float(np.median(ed.check_trips_ms))
    finally:
        stop.set()
        ed.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 20, 50])
    args = ap.parse_args()
    print(f"median of {args.repeat} edits, ms (target < 50 ms at 20 waypoints)")
    print(
        f"{'waypoints':>9}  {'plan':>7}  {'+checks':>7}  {'curve out':>9}"
        f"  {'curve out, 1 page':>17}  {'checks out, 1 page':>18}  {'curve/checks':>12}"
    )
    for n in args.sizes:
        plan, whole = time_state(n, args.repeat)
        curve, _ = time_server(n, args.repeat, client=False)
        curve1, checks1 = time_server(n, args.repeat, client=True)
        print(
            f"{n:>9}  {plan:>7.2f}  {whole:>7.2f}  {curve:>9.2f}  {curve1:>17.2f}"
            f"  {checks1:>18.2f}  {curve1 / checks1:>12.2f}"
        )


if __name__ == "__main__":
    main()
