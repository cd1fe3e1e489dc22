"""Marking limit violations on the drawn path, when the library's limits check exists.

The editor does not check limits itself. When ``quadtraj.check_limits`` and
``quadtraj.missions.mission_limits`` are importable, :func:`find_limits_checker` returns
a checker that runs on each re-planned trajectory and turns the report into
:class:`LimitMarks`: the violated limits by name and their time intervals, which the
page draws in magenta over the path. Without them the page says that limits are not
checked.

The checker follows the limits API: ``check_limits(trajectory, limits, vehicle=...)``
returning a report with ``ok`` and ``checks`` (limit name -> check whose ``violations``
are (start, end) time pairs, s); the limits are the mission's own
(``missions.mission_limits``) or, without a ``limits`` block, those of its vehicle
(``check_limits`` with ``limits=None``). A check that fails is reported as "limits
unavailable" with the reason, never as "within limits".
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable

import numpy as np

__all__: list[str] = []  # nothing here is user API (the names stay importable)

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
    """:class:`LimitMarks` from a limits report (``ok``, ``checks`` with ``violations``)."""
    intervals = {}
    for name, check in result.checks.items():
        iv = np.asarray(check.violations, dtype=float).reshape(-1, 2)
        if iv.size:
            intervals[str(name)] = iv
    ok = bool(result.ok)
    note = "within limits" if ok else "limits exceeded: " + ", ".join(sorted(intervals))
    return LimitMarks(ok, intervals, note)


def find_limits_checker() -> Callable | None:
    """The library's limits check as ``checker(trajectory, mission) -> LimitMarks``, or None."""
    try:
        from .. import check_limits
        from ..missions import mission_limits
    except ImportError:
        return None
    from ..errors import QuadtrajError
    from ..missions import mission_vehicle

    def checker(trajectory, mission) -> LimitMarks:
        try:
            vehicle = mission_vehicle(mission)
            report = check_limits(trajectory, mission_limits(mission), vehicle=vehicle)
            return marks_from_result(report)
        except (QuadtrajError, AttributeError, TypeError) as exc:  # shown, not hidden
            logger.warning("limits check unavailable: %s", exc)
            return LimitMarks(None, {}, f"limits unavailable: {' '.join(str(exc).split())}")

    return checker
