"""The interface every controller implements, and the vehicle constants it receives.

A controller maps the vehicle state and the reference's flat outputs at one control
instant to a commanded wrench ``[thrust (N), M_x, M_y, M_z (N m)]`` (body frame).
It is written on *components* so that one implementation serves a single vehicle
(Python floats, fast) and a batch of vehicles (numpy arrays of shape ``(N,)``):

* ``state``: 13 entries, position (3, m, world ENU), velocity (3, m/s), quaternion
  ``xyzw`` (4), body rates ``p, q, r`` (3, rad/s, body FLU);
* ``reference``: 18 entries, position, velocity, acceleration, jerk, snap (3 each,
  world ENU, SI), yaw, yaw rate, yaw acceleration (rad, rad/s, rad/s^2);
* ``vehicle``: :class:`VehicleConstants` (floats, or arrays for a batch whose
  vehicles differ);
* ``xp``: a backend with ``sin, cos, sqrt, atan2, asin, clip, isfinite`` (``math``
  for floats, ``numpy`` for arrays).

Controllers hold no internal state between calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .._checks import as_float_array
from ..errors import InvalidInputError
from ..vehicle import _algebra as al
from ..vehicle.params import VehicleParams

__all__ = ["Controller", "VehicleConstants", "evaluate_controller", "vehicle_constants"]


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
    """Constants of one vehicle (floats) or of a sequence of vehicles ((N,) arrays)."""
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

    def command(self, state, reference, vehicle: VehicleConstants, xp) -> tuple:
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
    out = controller.command(tuple(x2.T), tuple(r2.T), vehicle_constants(params), al.ARRAY)
    res = np.stack(np.broadcast_arrays(*out), axis=-1).reshape(-1, 4)
    return res[0] if x.ndim == 1 and r.ndim == 1 else res
