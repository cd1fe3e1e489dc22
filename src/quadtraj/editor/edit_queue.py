"""The editor's edits in arrival order: one FIFO queue, drained by one worker thread.

viser runs a page's input callbacks on the event loop (``async`` callbacks) in the
order the messages arrive, from every page. There the server captures what each edit
needs (the new value, and the waypoint or hoop it was made for) into an :class:`Edit`
and puts it in the :class:`EditQueue`; a single worker applies the edits one at a time
in that order, so every page sees the same sequence of states. Nothing an edit needs is
read later, when it runs.

A drag sends many poses of one handle: a new edit whose ``coalesce`` key equals that of
the edit just before it in the queue (not yet started) replaces it, so only the latest
pose of a run of consecutive moves is planned. An edit of anything else in between
ends the run. Every edit ends in the :attr:`EditQueue.log` exactly once: applied,
unchanged, refused (with the message), or superseded (by the next one).
"""

from __future__ import annotations

import collections
import dataclasses
import itertools
import logging
import threading
import time
from collections.abc import Callable, Hashable
from typing import Any

__all__: list[str] = []  # nothing here is user API (the names stay importable)

logger = logging.getLogger(__name__)

#: Edits kept in the log (the oldest are dropped first).
LOG_SIZE = 10_000


@dataclasses.dataclass
class Edit:
    """One edit as it arrived.

    Attributes
    ----------
    name : str
        What to do (a handler name of the server, e.g. ``"set_waypoint"``).
    args : dict
        Its arguments, captured on arrival (values, the waypoint index, ...).
    client : object or None
        The page it came from (told when it is refused), None for the server itself.
    coalesce : hashable or None
        Edits with the same key that follow each other in the queue are superseded by the
        last one (a drag's poses); None: never.
    seq : int
        Arrival number, from 1 (set by :meth:`EditQueue.put`).
    arrived : float
        ``time.perf_counter()`` on arrival, s.
    """

    name: str
    args: dict
    client: Any = None
    coalesce: Hashable | None = None
    seq: int = 0
    arrived: float = 0.0

    @property
    def client_id(self) -> int | None:
        """The id of the page it came from (None: the server)."""
        return getattr(self.client, "client_id", None)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What became of one edit (a line of :attr:`EditQueue.log`).

    Attributes
    ----------
    edit : Edit
    status : str
        ``"applied"`` (a new version), ``"unchanged"`` (accepted, nothing new),
        ``"refused"`` or ``"superseded"`` (replaced by the next edit before it ran).
    version : int or None
        The state's version after it ran (None when superseded).
    message : str
        The refusal message, else empty.
    """

    edit: Edit
    status: str
    version: int | None
    message: str = ""


class EditQueue:
    """Edits applied one at a time, in arrival order, by one worker thread.

    Parameters
    ----------
    apply : callable
        ``apply(edit) -> Outcome``, run on the worker thread; it must not raise (an
        exception is logged and recorded as a refusal).
    name : str, optional
        The worker thread's name.
    """

    def __init__(self, apply: Callable[[Edit], Outcome], name: str = "quadtraj-editor-edits"):
        self._apply = apply
        self._pending: collections.deque[Edit] = collections.deque()
        self._cond = threading.Condition()
        self._seq = itertools.count(1)
        self._busy = False
        self._stopped = False
        self.log: collections.deque[Outcome] = collections.deque(maxlen=LOG_SIZE)
        self._worker = threading.Thread(target=self._drain, name=name, daemon=True)
        self._worker.start()

    def put(self, edit: Edit) -> Edit:
        """Queue ``edit`` (numbering it) behind every edit that arrived before; returns it."""
        with self._cond:
            if self._stopped:
                raise RuntimeError("the editor is stopped")
            edit.seq = next(self._seq)
            edit.arrived = edit.arrived or time.perf_counter()
            last = self._pending[-1] if self._pending else None
            if last is not None and edit.coalesce is not None and last.coalesce == edit.coalesce:
                self._pending[-1] = edit
                self.log.append(Outcome(last, "superseded", None))
            else:
                self._pending.append(edit)
            self._cond.notify_all()
        return edit

    @property
    def pending(self) -> int:
        """Edits waiting (not counting one being applied)."""
        with self._cond:
            return len(self._pending)

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Wait until every queued edit has run; False on timeout."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._pending and not self._busy, timeout)

    def stop(self) -> None:
        """Drop the edits not yet started and end the worker (after the current edit)."""
        with self._cond:
            self._stopped = True
            self._pending.clear()
            self._cond.notify_all()

    def _drain(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending or self._stopped)
                if self._stopped:
                    return
                edit = self._pending.popleft()
                self._busy = True
            try:
                outcome = self._apply(edit)
            except Exception as exc:  # a bug, not a refusal: keep serving, say so
                logger.exception("edit %s failed", edit.name)
                outcome = Outcome(edit, "refused", None, f"internal error: {exc}")
            with self._cond:
                self.log.append(outcome)
                self._busy = False
                self._cond.notify_all()
