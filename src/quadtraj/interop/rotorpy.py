"""Let RotorPy fly a quadtraj trajectory.

RotorPy (Folk et al., "RotorPy: A Python-based multirotor simulator with
aerodynamics for education and research", 2023) asks its trajectory object for
``update(t)``, a dict of flat outputs: ``x, x_dot, x_ddot, x_dddot, x_ddddot``
(shape (3,), world frame, SI) and ``yaw, yaw_dot, yaw_ddot`` (rad, rad/s, rad/s^2).
:class:`RotorPyTrajectory` provides exactly that for any quadtraj reference or
:class:`~quadtraj.polynomial.PiecewisePolynomial`. RotorPy itself is not imported.

RotorPy's default termination rule asks for ``update(numpy.inf)`` to learn the
final hover state, so the adapter holds the end state after the trajectory's end by
default (``after_end="hold"``: final position and yaw, every derivative zero, as the
Crazyflie firmware does); pass ``after_end="raise"`` to forbid it. Before the
trajectory's start the adapter holds the first state (first position and yaw, every
derivative zero), as RotorPy's own trajectories do before their first waypoint time, so
RotorPy's simulator, which starts its clock at 0, flies a trajectory that starts
later; ``before_start="raise"`` forbids it.
"""

from __future__ import annotations

import math

import numpy as np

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
    after_end : {"hold", "raise"}, optional
        Behaviour for ``t`` after the end (see the module notes).
    before_start : {"hold", "raise"}, optional
        Behaviour for ``t`` before the start: hold the first position and yaw with
        every derivative zero (default), or raise.
    """

    def __init__(self, reference, *, after_end: str = "hold", before_start: str = "hold") -> None:
        for name, value in (("after_end", after_end), ("before_start", before_start)):
            if value not in ("hold", "raise"):
                raise InvalidInputError(f"`{name}` must be 'hold' or 'raise'; got {value!r}")
        self.reference = as_reference(reference)
        self.after_end = after_end
        self.before_start = before_start
        self._final = self._held(self.reference.end_time)
        self._first = self._held(self.reference.start_time)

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
            raise InvalidInputError(f"`t` must be a time in seconds; got {t!r}") from exc
        start, end = self.reference.start_time, self.reference.end_time
        if math.isnan(t):
            raise InvalidInputError(f"`t` must be a time in seconds; got {t!r}")
        if t < start:
            if self.before_start == "raise":
                raise InvalidInputError(
                    f"`t`={t!r} is before the trajectory starts at {start!r}; use "
                    "before_start='hold'"
                )
            return {
                k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self._first.items()
            }
        if t > end:
            if self.after_end == "raise":
                raise InvalidInputError(
                    f"`t`={t!r} is after the trajectory ends at {end!r}; use after_end='hold'"
                )
            return {
                k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self._final.items()
            }
        return self._as_dict(self.reference.sample([t]), 0)
