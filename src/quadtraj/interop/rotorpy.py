"""Let RotorPy fly a quadtraj trajectory.

RotorPy (Folk et al., "RotorPy: A Python-based multirotor simulator with
aerodynamics for education and research", 2023) asks its trajectory object for
``update(t)``, a dict of flat outputs: ``x, x_dot, x_ddot, x_dddot, x_ddddot``
(shape (3,), world frame, SI) and ``yaw, yaw_dot, yaw_ddot`` (rad, rad/s, rad/s^2).
:class:`RotorPyTrajectory` provides exactly that for any quadtraj reference or
:class:`~quadtraj.polynomial.PiecewisePolynomial`. RotorPy itself is not imported.

Outside the trajectory's time range the adapter follows its outside policy,
``outside="hold"`` by default. After the end it holds the final state (final position
and yaw, every derivative zero, as the Crazyflie firmware does): RotorPy's default
termination rule asks for ``update(numpy.inf)`` to learn the final hover state. Before
the start it holds the first state (first position and yaw, every derivative zero), as
RotorPy's own trajectories do before their first waypoint time, so RotorPy's simulator,
which starts its clock at 0, flies a trajectory that starts later. ``outside="raise"``
forbids both. The deprecated keywords ``after_end=`` and ``before_start=`` still set the
policy of one end each, with a :class:`DeprecationWarning`.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from .._checks import describe, renamed_keyword
from ..errors import InvalidInputError
from ..references import as_reference

__all__ = ["RotorPyTrajectory"]

_KEYS = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")


class RotorPyTrajectory:
    """A quadtraj reference in RotorPy's trajectory interface.

    Parameters
    ----------
    reference : Reference or PiecewisePolynomial
        What to fly (3 axes, or 4 with yaw).
    outside : {"hold", "raise"}, optional
        The outside policy: for ``t`` before the start or after the end, hold the first
        or the final position and yaw with every derivative zero (default), or raise
        (see the module notes).
    after_end, before_start : {"hold", "raise"}, optional
        Deprecated (they warn): the policy after the end, or before the start, only.
    """

    def __init__(
        self,
        reference,
        *,
        outside: Literal["hold", "raise"] = "hold",
        after_end: Literal["hold", "raise"] | None = None,
        before_start: Literal["hold", "raise"] | None = None,
    ) -> None:
        where = "RotorPyTrajectory"
        after = renamed_keyword(where, "after_end", "outside", after_end, outside, "hold")
        before = renamed_keyword(where, "before_start", "outside", before_start, outside, "hold")
        for name, value in (("outside", outside), ("after_end", after), ("before_start", before)):
            if value not in ("hold", "raise"):
                raise InvalidInputError(
                    f"`{name}` must be 'hold' or 'raise'; got {describe(value)}"
                )
        self.reference = as_reference(reference)
        self._before, self._after = before, after
        self._final = self._held(self.reference.end_time)
        self._first = self._held(self.reference.start_time)

    @property
    def outside(self) -> str | tuple[str, str]:
        """The outside policy, "hold" or "raise"; ``(before start, after end)`` when the
        deprecated per-end keywords made them differ."""
        return self._after if self._before == self._after else (self._before, self._after)

    def _held(self, t: float) -> dict:
        """The state at ``t`` with every derivative zero."""
        out = self._as_dict(self.reference.sample([t]), 0)
        for key in _KEYS[1:]:
            out[key] = np.zeros(3)
        out["yaw_dot"] = out["yaw_ddot"] = 0.0
        return out

    @staticmethod
    def _as_dict(flat, i: int) -> dict:
        values = (flat.position, flat.velocity, flat.acceleration, flat.jerk, flat.snap)
        out = {k: v[i].copy() for k, v in zip(_KEYS, values, strict=True)}
        out["yaw"] = float(flat.yaw[i])
        out["yaw_dot"] = float(flat.yaw_rate[i])
        out["yaw_ddot"] = float(flat.yaw_acceleration[i])
        return out

    def update(self, t) -> dict:
        """RotorPy's flat-output dict at time ``t`` (s)."""
        try:
            t = float(t)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"`t` must be a time in seconds; got {describe(t)}") from exc
        start, end = self.reference.start_time, self.reference.end_time
        if math.isnan(t):
            raise InvalidInputError(f"`t` must be a time in seconds; got {describe(t)}")
        if t < start:
            if self._before == "raise":
                raise InvalidInputError(
                    f"`t`={describe(t)} is before the trajectory starts at {describe(start)}; use outside='hold'"
                )
            return {
                k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self._first.items()
            }
        if t > end:
            if self._after == "raise":
                raise InvalidInputError(
                    f"`t`={describe(t)} is after the trajectory ends at {describe(end)}; use outside='hold'"
                )
            return {
                k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self._final.items()
            }
        return self._as_dict(self.reference.sample([t]), 0)
