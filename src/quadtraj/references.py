"""Reference trajectories for the controllers: anything that yields flat outputs.

A reference has a time range and samples position derivatives up to snap and yaw
up to its second derivative (:class:`~quadtraj.vehicle.flatness.FlatOutputs`). Two
kinds are provided: any :class:`~quadtraj.polynomial.PiecewisePolynomial` (three axes
x, y, z, optionally a fourth for yaw), and the helix of the UPenn "Aerial Robotics"
course simulator that the paper flies in Section VI-C.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from ._checks import as_float_array, describe, require_positive
from .errors import InvalidInputError
from .planning.problem import MAX_DURATION, MIN_DURATION
from .polynomial import PiecewisePolynomial
from .vehicle.flatness import FlatOutputs

__all__ = ["HelixReference", "PolynomialReference", "Reference"]

#: Largest helix radius and height, m, and number of turns: far beyond any flight,
#: small enough that every derivative up to snap stays finite at the shortest duration.
_MAX_LENGTH = 1e6
_MAX_TURNS = 1e6


@runtime_checkable
class Reference(Protocol):
    """What the simulator and the controllers need from a reference.

    ``sample(t)`` takes times (s), shape (n,), inside ``[start_time, end_time]`` and
    returns their :class:`FlatOutputs`.
    """

    @property
    def start_time(self) -> float: ...

    @property
    def end_time(self) -> float: ...

    def sample(self, t) -> FlatOutputs: ...


def _check_times(t, start: float, end: float) -> np.ndarray:
    t = as_float_array("t", t, ndim=(0, 1)).reshape(-1)
    tol = 1e-9 * max(1.0, abs(end))
    bad = (t < start - tol) | (t > end + tol)
    if np.any(bad):
        raise InvalidInputError(
            f"`t`={describe(float(t[bad][0]))} is outside the reference's time range [{describe(start)}, {describe(end)}]"
        )
    return np.clip(t, start, end)


class PolynomialReference:
    """A :class:`PiecewisePolynomial` used as a reference.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        Three axes (x, y, z; m) or four (x, y, z, yaw; m and rad).
    yaw : float or PiecewisePolynomial, optional
        Yaw when ``trajectory`` has three axes: a constant (rad, default 0) or a
        one-axis polynomial over the same time range. Not allowed with four axes.
    """

    def __init__(self, trajectory: PiecewisePolynomial, yaw=None) -> None:
        if not isinstance(trajectory, PiecewisePolynomial):
            raise InvalidInputError(
                f"`trajectory` must be a PiecewisePolynomial; got {type(trajectory).__name__}"
            )
        if trajectory.dimension not in (3, 4):
            raise InvalidInputError(
                f"`trajectory` must have 3 axes (x, y, z) or 4 (x, y, z, yaw); "
                f"got {trajectory.dimension}"
            )
        if trajectory.dimension == 4 and yaw is not None:
            raise InvalidInputError("`yaw` must be None when `trajectory` has a yaw axis")
        if isinstance(yaw, PiecewisePolynomial):
            if yaw.dimension != 1:
                raise InvalidInputError(f"`yaw` must have 1 axis; got {yaw.dimension}")
            if not np.allclose(
                [yaw.start_time, yaw.end_time], [trajectory.start_time, trajectory.end_time]
            ):
                raise InvalidInputError(
                    f"`yaw` spans [{yaw.start_time}, {yaw.end_time}] but `trajectory` spans "
                    f"[{trajectory.start_time}, {trajectory.end_time}]"
                )
        elif yaw is not None:
            yaw = float(as_float_array("yaw", yaw, ndim=0))
        self.trajectory = trajectory
        self.yaw = 0.0 if yaw is None else yaw

    @property
    def start_time(self) -> float:
        return self.trajectory.start_time

    @property
    def end_time(self) -> float:
        return self.trajectory.end_time

    def sample(self, t) -> FlatOutputs:
        """Flat outputs at times ``t`` (s), shape (n,)."""
        t = _check_times(t, self.start_time, self.end_time)
        d = [self.trajectory(t, derivative=k, outside="hold") for k in range(5)]
        if self.trajectory.dimension == 4:
            yaw = [d[k][:, 3] for k in range(3)]
        elif isinstance(self.yaw, PiecewisePolynomial):
            yaw = [self.yaw(t, derivative=k, outside="hold")[:, 0] for k in range(3)]
        else:
            yaw = [np.full(t.shape, self.yaw), np.zeros(t.shape), np.zeros(t.shape)]
        xyz = [dk[:, :3] for dk in d]
        return FlatOutputs(t, *xyz, *yaw)


def _quintic(tau: np.ndarray) -> list[np.ndarray]:
    """Rest-to-rest quintic ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` and 4 derivatives in tau."""
    t2 = tau * tau
    return [
        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2),
        60.0 * tau - 180.0 * t2 + 120.0 * t2 * tau,
        60.0 - 360.0 * tau + 360.0 * t2,
        -360.0 + 720.0 * tau,
    ]


class HelixReference:
    """The course simulator's helix: one climbing turn, angle and height rest-to-rest.

    ``x = R cos(theta)``, ``y = R sin(theta)``, ``z = H s``, ``theta = 2 pi n s`` with
    ``s(t)`` the quintic ``10 tau^3 - 15 tau^4 + 6 tau^5``, ``tau = t / T``; yaw 0. The
    defaults (radius 5 m, height 2.5 m, one turn, 12 s, start at (5, 0, 0)) are the
    helix of the UPenn "Robotics: Aerial Robotics" course that the paper flies.

    Parameters
    ----------
    radius, height : float, optional
        m.
    duration : float, optional
        s.
    turns : float, optional
        Number of turns.
    """

    def __init__(
        self, radius: float = 5.0, height: float = 2.5, duration: float = 12.0, turns: float = 1.0
    ) -> None:
        self.radius = _bounded("radius", require_positive("radius", radius), _MAX_LENGTH, "m")
        self.height = float(as_float_array("height", height, ndim=0))
        _bounded("height", abs(self.height), _MAX_LENGTH, "m")
        self.duration = require_positive("duration", duration)
        if not MIN_DURATION <= self.duration <= MAX_DURATION:
            raise InvalidInputError(
                f"`duration` must be between {MIN_DURATION:g} and {MAX_DURATION:g} s; "
                f"got {describe(self.duration)}"
            )
        self.turns = _bounded("turns", require_positive("turns", turns), _MAX_TURNS, "turns")

    @property
    def start_time(self) -> float:
        return 0.0

    @property
    def end_time(self) -> float:
        return self.duration

    def sample(self, t) -> FlatOutputs:
        """Flat outputs at times ``t`` (s), shape (n,)."""
        t = _check_times(t, 0.0, self.duration)
        T = self.duration
        s = _quintic(t / T)
        s = [sk / T**k for k, sk in enumerate(s)]
        th = [2.0 * math.pi * self.turns * sk for sk in s]
        # derivatives of R exp(i theta): coefficient P_k with z^(k) = P_k z (Faa di Bruno)
        w1, w2, w3, w4 = th[1], th[2], th[3], th[4]
        P = [
            1.0 + 0j,
            1j * w1,
            1j * w2 - w1**2,
            1j * w3 - 3.0 * w1 * w2 - 1j * w1**3,
            1j * w4 - 4.0 * w1 * w3 - 3.0 * w2**2 - 6j * w1**2 * w2 + w1**4,
        ]
        z = self.radius * np.exp(1j * th[0])
        zk = [Pk * z for Pk in P]
        out = [np.column_stack([zk[k].real, zk[k].imag, self.height * s[k]]) for k in range(5)]
        zeros = np.zeros(t.shape)
        pos, vel, acc, jerk, snap = out
        return FlatOutputs(t, pos, vel, acc, jerk, snap, zeros, zeros, zeros)


def _bounded(name: str, value: float, limit: float, unit: str) -> float:
    if value > limit:
        raise InvalidInputError(f"`{name}` must be at most {limit:g} {unit}; got {describe(value)}")
    return value


def as_reference(reference) -> Reference:
    """``reference`` itself, or a :class:`PolynomialReference` around a trajectory."""
    if isinstance(reference, PiecewisePolynomial):
        return PolynomialReference(reference)
    if isinstance(reference, Reference):
        return reference
    raise InvalidInputError(
        "`reference` must be a PiecewisePolynomial or have start_time, end_time and "
        f"sample(t); got {type(reference).__name__}"
    )
