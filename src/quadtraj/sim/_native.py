"""The compiled flight loop: which flights it can fly, and its flat-array interface.

The built-in :class:`~quadtraj.control.pd.PDController` and
:class:`~quadtraj.control.geometric.GeometricController` (exactly these classes) fly in
the compiled core, one whole flight per call; any other controller runs in the Python
loop of :mod:`.single` or :mod:`.batch`. The compiled loop computes the same operations in
the same order as the Python loop, so the states agree bit for bit (checked in the tests).
"""

from __future__ import annotations

import weakref

import numpy as np

from .. import _core
from .._checks import readonly
from ..control.geometric import GeometricController
from ..control.pd import PDController
from ..polynomial import PiecewisePolynomial
from ..references import HelixReference, PolynomialReference
from ..vehicle.params import VehicleParams
from ._setup import FlightSettings

#: (status, reason) per status code of the compiled loop (0 is "completed").
STATUS_REASONS = {
    1: ("diverged", "the state is not finite"),
    2: ("diverged", "position error exceeds max_position_error={max_position_error} m"),
    3: ("diverged", "body rate exceeds max_body_rate={max_body_rate} rad/s"),
    4: ("crashed", "altitude below ground_height={ground_height} m"),
    5: ("diverged", "numerical failure: float division by zero"),
}

_EMPTY_ROWS = np.zeros((0, 18))
_EMPTY_HELIX = np.zeros(4)
_EMPTY_BREAKS = np.zeros(2)
_EMPTY_COEF = np.zeros((1, 1, 3))


def native_gains(controller) -> tuple[int, np.ndarray] | None:
    """(controller kind, gains (13,)) when ``controller`` flies natively, else None."""
    if type(controller) is PDController:
        g = controller.gains
        return 0, np.array(
            [
                *g.kp_position,
                *g.kd_position,
                *g.kp_attitude,
                *g.kd_attitude,
                float(controller.tilt_compensation),
            ]
        )
    if type(controller) is GeometricController:
        c = controller
        return 1, np.array(
            [*c.kp_position, *c.kd_position, *c.k_attitude, *c.k_rate, float(c.feedforward)]
        )
    return None


def vehicle_array(params: VehicleParams, model: VehicleParams | None = None) -> np.ndarray:
    """The vehicle as a (69,) array (see cpp/bindings/flight.cpp): ``params`` flown, the controller
    given ``model``'s mass and inertia (default: those of ``params``). Read-only: the array
    of a vehicle alone is computed once (VehicleParams is immutable)."""
    if model is None or model is params:
        arr = _VEHICLE_ARRAYS.get(params)
        if arr is None:
            arr = readonly(_vehicle_array(params, params))
            _VEHICLE_ARRAYS[params] = arr
        return arr
    return readonly(_vehicle_array(params, model))


#: The (69,) array of each vehicle flown with its own model.
_VEHICLE_ARRAYS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _vehicle_array(params: VehicleParams, model: VehicleParams) -> np.ndarray:
    mixer, alloc = np.zeros((4, 4)), np.zeros((4, 4))
    mixer[:, : params.mixer.shape[1]] = params.mixer
    alloc[: params.allocation.shape[0]] = params.allocation
    return np.concatenate(
        [
            [params.mass, params.gravity],
            params.inertia.ravel(),
            params.inertia_inv.ravel(),
            mixer.ravel(),
            alloc.ravel(),
            [params.rotor_force_min, params.rotor_force_max, float(params.yaw_from_rotors)],
            params.rotor_gains,
            [model.mass],
            model.inertia.ravel(),
        ]
    )


def reference_spec(reference, settings: FlightSettings) -> tuple:
    """Arguments ``(kind, rows, helix, breaks, coefficients, yaw)`` of the compiled loop.

    The helix and polynomial references are evaluated in the core when the flight
    stays inside their time range; otherwise (and for other references) the rows
    sampled in ``settings`` are passed.
    """
    t_end = settings.time[-1]
    if isinstance(reference, HelixReference) and t_end <= reference.duration:
        h = np.array([reference.radius, reference.height, reference.duration, reference.turns])
        return (1, _EMPTY_ROWS, h, _EMPTY_BREAKS, _EMPTY_COEF, 0.0)
    if isinstance(reference, PiecewisePolynomial):
        reference = PolynomialReference(reference)
    if (
        isinstance(reference, PolynomialReference)
        and not isinstance(reference.yaw, PiecewisePolynomial)
        and t_end <= reference.end_time
    ):
        tr = reference.trajectory
        return (
            2,
            _EMPTY_ROWS,
            _EMPTY_HELIX,
            np.ascontiguousarray(tr.breaks),
            np.ascontiguousarray(tr.coefficients),
            float(reference.yaw),
        )
    return sampled_spec(settings)


def fly(
    gains: tuple,
    params: VehicleParams,
    settings: FlightSettings,
    x0: np.ndarray,
    ref: tuple,
    model: VehicleParams | None = None,
):
    """One compiled flight: (status code, steps, state, command, wrench, forces, saturated,
    metrics (9,): rms, max and max time per axis); the controller is given ``model``
    (default ``params``)."""
    code, n, _, state, cmd, wrench, forces, sat, metrics = _core.fly(
        np.ascontiguousarray(x0, dtype=float),
        vehicle_array(params, model),
        *gains,
        settings.array,
        *ref,
    )
    return code, n, state[: n + 1], cmd[:n], wrench[:n], forces[:n], sat[:n], metrics


def sampled_spec(settings: FlightSettings) -> tuple:
    """Arguments ``(kind, rows, helix, breaks, coefficients, yaw)`` of the compiled loop on
    the rows sampled in ``settings``."""
    return (0, settings.ref_rows, _EMPTY_HELIX, _EMPTY_BREAKS, _EMPTY_COEF, 0.0)


def vehicle_arrays(params, model: VehicleParams | None = None) -> np.ndarray:
    """One VehicleParams as (1, 69), or a sequence of them as (N, 69) ((1, 69) if all the
    same); the controller is given ``model`` (default: each flight's own vehicle)."""
    if isinstance(params, VehicleParams) or all(p is params[0] for p in params):
        one = params if isinstance(params, VehicleParams) else params[0]
        return vehicle_array(one, model)[None, :]
    return np.stack([vehicle_array(p, model) for p in params])


def scaled_vehicle_arrays(
    params: VehicleParams, mass_scale, inertia_scale, rotor_gains
) -> np.ndarray:
    """(N, 69) arrays of ``params`` with the mass and the inertia tensor scaled per flight
    ((N,) factors) and the rotor gains (N, 4) replaced, without building N VehicleParams
    (the same numbers as ``params.replace(mass=..., inertia=..., rotor_gains=...)``); the
    controller keeps the model of ``params`` itself (it does not know the perturbation)."""
    n = len(mass_scale)
    V = np.repeat(vehicle_array(params)[None, :], n, axis=0)  # a writable copy
    V[:, 0] = params.mass * np.asarray(mass_scale)
    J = params.inertia[None, :, :] * np.asarray(inertia_scale)[:, None, None]
    V[:, 2:11] = J.reshape(n, 9)
    V[:, 11:20] = np.linalg.inv(J).reshape(n, 9)
    V[:, 55:59] = rotor_gains
    return V


def flight_model(params, settings: FlightSettings):
    """The native dynamics of one control period for the Python loops (``step``, ``step_batch``)."""
    vehicles = params if isinstance(params, np.ndarray) else vehicle_arrays(params)
    return _core.FlightModel(vehicles, settings.step, settings.substeps)


def fly_batch(
    gains,
    params,
    settings,
    X0,
    ref,
    *,
    histories: bool,
    threads: int,
    stride: int = 1,
    lanes: int = 0,
):
    """N compiled flights: (codes, steps, saturation counts, final states, metrics (N, 9), states).

    ``lanes`` flights fly in lockstep: 0 (default) four where the processor has AVX, else two;
    1, 2 or 4 (with AVX) forces the grouping, which changes no result (for the tests).

    ``gains`` is ``(kind, gains)`` with gains of shape (13,) for all flights or (N, 13), one
    row per flight. ``params`` is one VehicleParams for all flights, a sequence of N, one
    per flight, or their arrays ((1, 69) or (N, 69), see :func:`vehicle_arrays`).
    """
    kind, g = gains
    vehicles = params if isinstance(params, np.ndarray) else vehicle_arrays(params)
    return _core.fly_batch(
        np.ascontiguousarray(X0, dtype=float),
        vehicles,
        kind,
        np.ascontiguousarray(np.atleast_2d(g), dtype=float),
        settings.array,
        *ref,
        histories,
        threads,
        stride,
        lanes,
    )
