"""The browser editor: waypoints and hoops in 3-D, re-planned live (server side).

``quadtraj edit MISSION.yaml`` (or :func:`edit`) serves a page, built with viser, that
shows the mission's minimum-snap (or minimum-jerk) trajectory coloured by speed, with
the other order beside it, the waypoints as handles to drag, the hoops as rings with
their margins, the node times and the time allocation of the paper's Eq. 4, a
simulated flight with its tracking error, and Save and export buttons.

viser is an optional dependency (``pip install 'quadtraj[editor]'``): it ships its
built web client inside its wheel, so nothing is compiled or downloaded at run time.
The model (:class:`EditorState`), the mission edits and the file writes work without it.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from .._checks import describe
from ..errors import InvalidInputError
from ..io.mission_file import load_mission, mission_from_dict
from ..io.mission_spec import Mission
from .state import EditorState, Snapshot

__all__ = ["DEFAULT_MISSION", "EditorState", "Snapshot", "edit", "editor_mission"]

logger = logging.getLogger(__name__)

#: The mission a new file starts from: the paper's first case (Eqs. 9-10).
DEFAULT_MISSION = {
    "version": 1,
    "name": "new_mission",
    "waypoints": [
        [0.0, 0.0, 0.0, 0.0],
        [2.0, 2.0, 2.0, 2.0],
        [3.0, 3.0, 3.0, 3.0],
        [1.0, 1.0, 1.0, 1.0],
    ],
    "times": [0.0, 1.0, 3.0, 5.0],
    "order": "snap",
}

_LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
_INSTALL_HINT = "the editor needs viser: pip install 'quadtraj[editor]' (or pip install viser)"


def editor_mission(mission=None, output=None) -> tuple[Mission, Path | None]:
    """The mission to edit and the one file Save may write.

    Parameters
    ----------
    mission : path, Mission or None
        A mission file (YAML, JSON or a waypoint CSV); a ``.yaml``/``.yml``/``.json``
        path that does not exist yet starts from :data:`DEFAULT_MISSION` and is created
        on Save; None starts from it with no file unless ``output`` is given.
    output : path, optional
        Save here instead (needed to save a mission read from a waypoint CSV).
    """
    save = None if output is None else Path(output)
    if save is not None and save.suffix.lower() not in (".yaml", ".yml", ".json"):
        raise InvalidInputError(
            f"--output must end in .yaml, .yml or .json; got {describe(str(save))}"
        )
    if isinstance(mission, Mission):
        return mission, save
    if mission is None:
        return mission_from_dict(DEFAULT_MISSION, source=str(save or "<new mission>")), save
    path = Path(mission)
    suffix = path.suffix.lower()
    if not path.exists() and suffix in (".yaml", ".yml", ".json"):
        return mission_from_dict(DEFAULT_MISSION, source=str(path)), save or path
    loaded = load_mission(path)
    if save is None and suffix != ".csv":
        save = path
    return loaded, save


def edit(
    mission=None,
    *,
    output=None,
    host: str = "127.0.0.1",
    port: int = 8080,
    open_browser: bool = True,
    block: bool = True,
    autosave: bool = False,
):
    """Serve the editor for a mission; by default until interrupted (Ctrl-C).

    Parameters
    ----------
    mission : path, Mission or None
        See :func:`editor_mission`.
    output : path, optional
        The file Save writes, instead of ``mission``'s own.
    host : str, optional
        Address to bind. Default 127.0.0.1 (this machine only); any other address
        exposes the editor, and its files, to the network, with a logged warning.
    port : int, optional
        Port (default 8080; 0 picks a free one; a busy one makes viser try the next).
    open_browser : bool, optional
        Open the page in the default web browser.
    autosave : bool, optional
        Save the mission file after every accepted edit (default: only on Save).
    block : bool, optional
        Serve until interrupted and then stop; False returns the running
        :class:`~quadtraj.editor.server.Editor` (call ``.stop()``).

    Returns
    -------
    Editor
        The editor (already stopped when ``block``).
    """
    try:
        import viser  # noqa: F401
    except ImportError:
        raise ImportError(_INSTALL_HINT) from None
    from .server import Editor

    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise InvalidInputError(f"`port` must be an integer in [0, 65535]; got {describe(port)}")
    start, save = editor_mission(mission, output)
    if host not in _LOCAL_HOSTS:
        logger.warning(
            "the editor listens on %s: anyone who can reach it can edit and save %s",
            host,
            save or "the mission",
        )
    editor = Editor(EditorState(start), save_path=save, host=host, port=port, autosave=autosave)
    if port not in (0, editor.port):
        logger.warning("port %d is busy; the editor listens on %d", port, editor.port)
    logger.info("editor at %s", editor.url)
    if open_browser:
        import webbrowser

        webbrowser.open(editor.url)
    if not block:
        return editor
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        editor.stop()
    return editor
