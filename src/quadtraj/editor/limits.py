"""Marking limit violations on the drawn path, when the library's limits check exists.

The editor does not check limits itself. When ``quadtraj.check_limits`` and
``quadtraj.Limits`` are importable, :func:`find_limits_checker` returns a checker that
runs them on each re-planned trajectory and turns the result into
:class:`LimitMarks`: the violated limits by name and their time intervals, which the
page draws in red over the path. Without them the editor shows no limit marks and
says so.

The checker expects the limits result to have ``ok`` and, per limit, an entry with
``intervals`` (pairs of start and end times, s); the limits come from the mission's
``limits`` (when missions carry them) or from ``Limits.from_vehicle`` of the mission's
vehicle. Anything else is reported as "limits unavailable" with the reason, never as
"within limits".
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable

import numpy as np

__all__ = ["LimitMarks", "find_limits_checker", "marks_from_result"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class LimitMarks:
    """Limit violations of one trajectory.

    Attributes
    ----------
    ok : bool or None
        Every limit met; None when the check could not run.
    intervals : dict of str to ndarray of shape (k, 2)
        Violation intervals per limit name, s.
    note : str
        One line for the page.
    """

    ok: bool | None
    intervals: dict
    note: str

    def violated_at(self, times) -> np.ndarray:
        """Whether each time (s) lies in a violation interval, boolean array like ``times``."""
        t = np.asarray(times, dtype=float)
        out = np.zeros(t.shape, dtype=bool)
        for iv in self.intervals.values():
            for a, b in np.asarray(iv, dtype=float).reshape(-1, 2):
                out |= (t >= a) & (t <= b)
        return out


def marks_from_result(result) -> LimitMarks:
    """:class:`LimitMarks` from a limits result (``ok`` and per-limit ``intervals``)."""
    entries = getattr(result, "limits", None) or getattr(result, "entries", None) or {}
    if not hasattr(entries, "items"):
        entries = {getattr(e, "name", str(i)): e for i, e in enumerate(entries)}
    intervals = {}
    for name, entry in entries.items():
        iv = np.asarray(getattr(entry, "intervals", ()), dtype=float).reshape(-1, 2)
        if iv.size:
            intervals[str(name)] = iv
    ok = bool(result.ok)
    note = "within limits" if ok else "limits exceeded: " + ", ".join(sorted(intervals))
    return LimitMarks(ok, intervals, note)


def find_limits_checker() -> Callable | None:
    """The library's limits check as ``checker(trajectory, mission) -> LimitMarks``, or None."""
    try:
        from .. import Limits, check_limits  # type: ignore[attr-defined]
    except ImportError:
        return None
    from ..missions import mission_vehicle

    def checker(trajectory, mission) -> LimitMarks:
        try:
            limits = getattr(mission, "limits", None)
            vehicle = mission_vehicle(mission)
            if limits is None:
                limits = Limits.from_vehicle(vehicle)
            return marks_from_result(check_limits(trajectory, limits, vehicle=vehicle))
        except Exception as exc:  # a limits API other than the one expected: say so
            logger.warning("limits check unavailable: %s", exc)
            return LimitMarks(None, {}, f"limits unavailable: {exc}")

    return checker
