"""Editor round trip: from an edit to the new curve in the scene, server side, by size.

For each number of waypoints, one waypoint is moved ``--repeat`` times and three
stages are timed (medians, ms):

* ``plan``: :class:`quadtraj.editor.EditorState` alone (validate the edited mission,
  plan minimum snap, plan minimum jerk beside it, sample both, check the hoops);
* ``plan+scene``: the same through a running viser server with no page open (the
  scene and panel messages built and queued, then flushed);
* ``plan+scene, 1 page``: with one websocket client connected, which receives every
  message (a plain client from the ``websockets`` package, viser's own dependency,
  that reads and discards; no browser).

The time to the new curve on a page in Chromium is measured by
``tests/test_editor_browser.py::test_round_trip_20_waypoints`` (printed with ``-s``).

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


def time_state(n: int, repeat: int) -> float:
    st = EditorState(mission(n))
    out = []
    for k in range(repeat):
        start = time.perf_counter()
        st.set_waypoint(n // 2, position=st.mission.positions[n // 2] + [0, 0, 0.01 * (k + 1)])
        out.append(time.perf_counter() - start)
    return 1e3 * float(np.median(out))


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


def time_server(n: int, repeat: int, client: bool) -> float:
    from quadtraj.editor.server import Editor

    ed = Editor(EditorState(mission(n)), save_path=None, port=0)
    stop = threading.Event()
    try:
        if client:
            _listen(f"ws://127.0.0.1:{ed.port}", stop)
            time.sleep(1.0)
        for k in range(repeat):
            p = ed.state.mission.positions[n // 2] + [0, 0, 0.01 * (k + 1)]
            ed._run(None, lambda p=p: ed.state.set_waypoint(n // 2, position=p))
        return float(np.median(ed.round_trips_ms))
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
        f"{'waypoints':>9}  {'plan':>8}  {'plan+scene':>10}  {'plan+scene, 1 page':>18}"
        f"  {'scene share':>11}"
    )
    for n in args.sizes:
        a = time_state(n, args.repeat)
        b = time_server(n, args.repeat, client=False)
        c = time_server(n, args.repeat, client=True)
        print(f"{n:>9}  {a:>8.2f}  {b:>10.2f}  {c:>18.2f}  {(c - a) / c:>10.0%}")


if __name__ == "__main__":
    main()
