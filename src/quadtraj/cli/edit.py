"""``quadtraj edit [MISSION]``: the browser editor, served until Ctrl-C."""

from __future__ import annotations

import sys

from .output import EXIT_ERROR, Output


def cmd_edit(args, out: Output) -> int:
    from ..editor import edit

    if args.host not in ("127.0.0.1", "localhost", "::1"):
        out.progress(
            f"quadtraj edit: warning: listening on {args.host}, not only this "
            "machine: anyone who can reach it can edit and save the mission"
        )
    try:
        editor = edit(
            args.mission,
            output=args.output,
            host=args.host,
            port=args.port,
            open_browser=False,
            block=False,
            autosave=args.autosave,
        )
    except ImportError as exc:  # the editor extra is not installed: say how to install it
        print(f"quadtraj edit: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    try:
        if args.port not in (0, editor.port):
            out.progress(f"quadtraj edit: port {args.port} is busy; using {editor.port}")
        out.progress(
            f"quadtraj edit: serving {editor.save_path or 'a new mission'} at "
            f"{editor.url} (Ctrl-C stops)"
        )
        if not args.no_open:
            import webbrowser

            webbrowser.open(editor.url)
        _serve_until_interrupted()
    finally:
        editor.stop()
    if editor.state.dirty:
        out.progress(
            "quadtraj edit: stopped with unsaved changes (the file on disk is the last one saved)"
        )
    return 0


def _serve_until_interrupted() -> None:
    import signal
    import threading

    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
