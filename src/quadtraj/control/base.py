"""The interface every controller implements, and the records it receives.

A controller maps the vehicle state and the reference's flat outputs at one control
instant to a commanded wrench ``[thrust (N), M_x, M_y, M_z (N m)]`` (body frame).
It is written on *components* so that one implementation serves a single vehicle
(Python floats, fast) and a batch of vehicles (numpy arrays of shape ``(N,)``):

* ``state``: a :class:`ControlState`: ``position`` (3, m, world ENU), ``velocity``
  (3, m/s), ``quaternion_xyzw`` (4), ``angular_velocity`` (body rates ``p, q, r``, 3,
  rad/s, body FLU), each a tuple of components;
* ``reference``: a :class:`ControlReference`: ``position``, ``velocity``,
  ``acceleration``, ``jerk``, ``snap`` (3 components each, world ENU, SI), ``yaw``,
  ``yaw_rate``, ``yaw_acceleration`` (rad, rad/s, rad/s^2);
* ``vehicle``: :class:`VehicleConstants` (floats, or arrays for a batch whose
  vehicles differ);
* ``xp``: a backend with ``sin, cos, sqrt, atan2, asin, clip, isfinite`` (``math``
  for floats, ``numpy`` for arrays).

Controllers hold no internal state between calls. Indexing the records by position
(``state[6]``, ``reference[15]``: the 13- and 18-entry layouts of earlier versions, the
order of :meth:`ControlState.flat` and :meth:`ControlReference.flat`) still works but
is deprecated and warns (DeprecationWarning).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .._checks import as_float_array
from ..errors import InvalidInputError
from ..vehicle import algebra as al
from ..vehicle.params import VehicleParams

__all__ = [
    "ControlReference",
    "ControlState",
    "Controller",
    "VehicleConstants",
    "evaluate_controller",
    "vehicle_constants",
]

_DEPRECATED_INDEX = (
    "indexing the controller's {what} by position is deprecated; use its named fields ({fields})"
)


def _flat_item(record, i, what: str):
    """Entry ``i`` of a record's flat layout, with a DeprecationWarning."""
    warnings.warn(
        _DEPRECATED_INDEX.format(what=what, fields=", ".join(record.__slots__)),
        DeprecationWarning,
        stacklevel=3,
    )
    return record.flat()[i]


@dataclass(frozen=True, slots=True)
class ControlState:
    """The vehicle state a controller sees at one control instant.

    Each field is a tuple of components: Python floats for one vehicle, arrays of shape
    (N,) for a batch.

    Attributes
    ----------
    position : tuple of 3
        m, world ENU.
    velocity : tuple of 3
        m/s, world ENU.
    quaternion_xyzw : tuple of 4
        Body-to-world rotation, unit, scalar last.
    angular_velocity : tuple of 3
        Body rates ``p, q, r``, rad/s, body FLU.
    """

    position: tuple
    velocity: tuple
    quaternion_xyzw: tuple
    angular_velocity: tuple

    @classmethod
    def from_flat(cls, s) -> ControlState:
        """From the 13 components ``[p (3), v (3), quat_xyzw (4), w (3)]``."""
        return cls(
            (s[0], s[1], s[2]), (s[3], s[4], s[5]), (s[6], s[7], s[8], s[9]), (s[10], s[11], s[12])
        )

    def flat(self) -> tuple:
        """The 13 components in the order of :mod:`quadtraj.vehicle.dynamics`."""
        return (*self.position, *self.velocity, *self.quaternion_xyzw, *self.angular_velocity)

    def __getitem__(self, i):
        return _flat_item(self, i, "state")

    def __len__(self) -> int:
        return 13


@dataclass(frozen=True, slots=True)
class ControlReference:
    """The reference a controller tracks at one control instant (flat outputs).

    Attributes
    ----------
    position, velocity, acceleration, jerk, snap : tuple of 3
        World ENU; m, m/s, m/s^2, m/s^3, m/s^4.
    yaw, yaw_rate, yaw_acceleration : float or ndarray
        rad, rad/s, rad/s^2.
    """

    position: tuple
    velocity: tuple
    acceleration: tuple
    jerk: tuple
    snap: tuple
    yaw: Any
    yaw_rate: Any
    yaw_acceleration: Any

    @classmethod
    def from_flat(cls, r) -> ControlReference:
        """From the 18 components of :meth:`FlatOutputs.stacked`."""
        return cls(
            (r[0], r[1], r[2]),
            (r[3], r[4], r[5]),
            (r[6], r[7], r[8]),
            (r[9], r[10], r[11]),
            (r[12], r[13], r[14]),
            r[15],
            r[16],
            r[17],
        )

    def flat(self) -> tuple:
        """The 18 components in the order of :meth:`FlatOutputs.stacked`."""
        return (
            *self.position,
            *self.velocity,
            *self.acceleration,
            *self.jerk,
            *self.snap,
            self.yaw,
            self.yaw_rate,
            self.yaw_acceleration,
        )

    def __getitem__(self, i):
        return _flat_item(self, i, "reference")

    def __len__(self) -> int:
        return 18


@dataclass(frozen=True)
class VehicleConstants:
    """What a controller may know about the vehicle.

    Attributes
    ----------
    mass : float or ndarray (N,)
        kg.
    gravity : float or ndarray (N,)
        m/s^2.
    inertia : tuple of 9
        Row-major inertia tensor entries, kg m^2 (floats or (N,) arrays).
    """

    mass: Any
    gravity: Any
    inertia: tuple


def vehicle_constants(params) -> VehicleConstants:
    """Constants of one vehicle (floats) or of a sequence of vehicles ((N,) arrays).

    Parameters
    ----------
    params : VehicleParams or sequence of VehicleParams
        The vehicle, or the N vehicles of a batch.

    Returns
    -------
    VehicleConstants
        Mass (kg), gravity (m/s^2) and the inertia's nine entries (kg m^2, row-major):
        floats for one vehicle, (N,) arrays for a sequence.

    Raises
    ------
    InvalidInputError
        ``params`` is neither a VehicleParams nor a non-empty sequence of them.
    """
    if isinstance(params, VehicleParams):
        return VehicleConstants(params.mass, params.gravity, tuple(params.inertia.ravel().tolist()))
    plist = list(params) if isinstance(params, Sequence) else []
    if not plist or not all(isinstance(p, VehicleParams) for p in plist):
        raise InvalidInputError("`params` must be a VehicleParams or a sequence of them")
    J = np.stack([p.inertia.ravel() for p in plist])
    return VehicleConstants(
        np.array([p.mass for p in plist]), np.array([p.gravity for p in plist]), tuple(J.T)
    )


@runtime_checkable
class Controller(Protocol):
    """A stateless tracking controller (see the module notes for the arguments)."""

    @property
    def name(self) -> str:
        """A short label for tables and plots (read-only, so frozen records satisfy it)."""
        ...

    def command(
        self, state: ControlState, reference: ControlReference, vehicle: VehicleConstants, xp
    ) -> tuple:
        """Commanded ``(thrust, M_x, M_y, M_z)``."""
        ...


def evaluate_controller(controller: Controller, state, reference, params: VehicleParams):
    """Evaluate a controller on arrays, for inspection and tests.

    Parameters
    ----------
    controller : Controller
    state : array_like, shape (13,) or (N, 13)
    reference : array_like, shape (18,) or (N, 18)
        Stacked flat outputs (see :meth:`FlatOutputs.stacked`).
    params : VehicleParams

    Returns
    -------
    ndarray, shape (4,) or (N, 4)
        Commanded ``[thrust, M_x, M_y, M_z]``.
    """
    x = as_float_array("state", state, ndim=(1, 2))
    r = as_float_array("reference", reference, ndim=(1, 2))
    if x.shape[-1] != 13 or r.shape[-1] != 18:
        raise InvalidInputError(
            f"`state` must end in 13 and `reference` in 18 entries; got {x.shape}, {r.shape}"
        )
    x2, r2 = np.atleast_2d(x), np.atleast_2d(r)
    state_rec, ref_rec = ControlState.from_flat(x2.T), ControlReference.from_flat(r2.T)
    out = controller.command(state_rec, ref_rec, vehicle_constants(params), al.ARRAY)
    res = np.stack(np.broadcast_arrays(*out), axis=-1).reshape(-1, 4)
    return res[0] if x.ndim == 1 and r.ndim == 1 else res
