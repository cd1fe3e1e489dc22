"""A light progress bar on stderr for the command line's long runs.

Private to the command line (:mod:`quadtraj.cli` and its helper modules): it draws one
line, rewritten in place with a carriage return, only when its stream is a terminal
and it is not silenced (``--quiet``); otherwise it writes nothing at all.
"""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """``label [#####-----]  40%  4000/10000  12.3 s``, redrawn on each :meth:`update`.

    Parameters
    ----------
    total : int
        The count that means done (>= 1).
    label : str
        Text before the bar.
    stream : file, optional
        Default ``sys.stderr``.
    enabled : bool, optional
        Default: whether ``stream`` is a terminal.
    width : int, optional
        Characters of the bar.
    """

    def __init__(
        self, total: int, label: str, *, stream=None, enabled: bool | None = None, width: int = 30
    ) -> None:
        self.total, self.label, self.width = max(int(total), 1), label, width
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            enabled = bool(isatty()) if callable(isatty) else False
        self.enabled = enabled
        self.done = 0
        self._start = time.perf_counter()

    def line(self) -> str:
        """The bar's current text (without the carriage return)."""
        frac = min(self.done / self.total, 1.0)
        full = round(frac * self.width)
        elapsed = time.perf_counter() - self._start
        return (
            f"{self.label} [{'#' * full}{'-' * (self.width - full)}] {100 * frac:3.0f}%  "
            f"{self.done}/{self.total}  {elapsed:.1f} s"
        )

    def update(self, done: int, total: int | None = None) -> None:
        """Set the count done (the signature of ``monte_carlo``'s ``progress``) and redraw."""
        self.done = int(done)
        if total is not None:
            self.total = max(int(total), 1)
        if self.enabled:
            self.stream.write("\r" + self.line())
            self.stream.flush()

    def close(self) -> None:
        """End the bar's line (nothing when disabled)."""
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
