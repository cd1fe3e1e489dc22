"""One simulated flight on plain Python floats."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from .._checks import as_float_array, renamed_keyword, scaled_norm
from ..control.base import Controller, ControlReference, ControlState, vehicle_constants
from ..errors import InvalidInputError
from ..vehicle import algebra as al
from ..vehicle.dynamics import STATE_SIZE
from ..vehicle.flatness import FlatOutputs
from ..vehicle.params import VehicleParams
from ..vehicle.rotations import euler_zxy_from_rotation, quat_to_rotation
from ._native import STATUS_REASONS, flight_model, native_gains, sampled_spec
from ._native import fly as fly_native
from ._setup import (
    ZERO_QUATERNION,
    FlightSettings,
    TrackingMetrics,
    call_controller,
    check_controller,
    check_params,
    flight_settings,
    native_step,
    start_state,
)

__all__ = ["SimulationResult", "simulate"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimulationResult:
    """One simulated flight, sampled at the control instants ``t_0, t_0 + T, ...``.

    Attributes
    ----------
    time : ndarray, shape (n + 1,)
        s; shorter than requested if the flight ended early.
    state : ndarray, shape (n + 1, 13)
        Position, velocity, quaternion ``xyzw``, body rates (see
        :mod:`quadtraj.vehicle.dynamics`).
    desired : FlatOutputs
        The reference at ``time``.
    command : ndarray, shape (n, 4)
        Commanded ``[thrust, M_x, M_y, M_z]`` at each control instant (N, N m).
    wrench : ndarray, shape (n, 4)
        Wrench applied after clamping the rotors.
    rotor_forces : ndarray, shape (n, 4)
        Clamped rotor forces, N.
    saturated : ndarray of bool, shape (n,)
        Whether any rotor was clamped in that period.
    status : {"completed", "diverged", "crashed"}
    message : str
        Why the flight ended.
    metrics : TrackingMetrics
    controller : str
    vehicle : str
    control_period, integration_step : float
        s.
    """

    time: np.ndarray
    state: np.ndarray
    desired: FlatOutputs
    command: np.ndarray
    wrench: np.ndarray
    rotor_forces: np.ndarray
    saturated: np.ndarray
    status: str
    message: str
    metrics: TrackingMetrics
    controller: str
    vehicle: str
    control_period: float
    integration_step: float

    @property
    def position(self) -> np.ndarray:
        """Actual position, shape (n + 1, 3), m."""
        return self.state[:, 0:3]

    @property
    def velocity(self) -> np.ndarray:
        """Actual velocity, shape (n + 1, 3), m/s."""
        return self.state[:, 3:6]

    @property
    def quat_xyzw(self) -> np.ndarray:
        """Attitude quaternions, shape (n + 1, 4)."""
        return self.state[:, 6:10]

    @property
    def body_rates(self) -> np.ndarray:
        """Body rates ``[p, q, r]``, shape (n + 1, 3), rad/s."""
        return self.state[:, 10:13]

    @property
    def euler_zxy(self) -> np.ndarray:
        """Roll, pitch, yaw (ZXY convention), shape (n + 1, 3), rad."""
        return euler_zxy_from_rotation(quat_to_rotation(self.quat_xyzw))

    @property
    def position_error(self) -> np.ndarray:
        """Reference minus actual position, shape (n + 1, 3), m."""
        return self.desired.position - self.position

    @property
    def velocity_error(self) -> np.ndarray:
        """Reference minus actual velocity, shape (n + 1, 3), m/s."""
        return self.desired.velocity - self.velocity

    @property
    def rms_error_m(self) -> np.ndarray:
        """Per-axis RMS position error, shape (3,), m."""
        return self.metrics.rms_error_m

    @property
    def max_error_m(self) -> np.ndarray:
        """Per-axis largest absolute position error, shape (3,), m."""
        return self.metrics.max_error_m

    @property
    def saturation_count(self) -> int:
        """Number of control periods in which a rotor was clamped."""
        return int(np.count_nonzero(self.saturated))


class _Flight(NamedTuple):
    """What one flight produced, before it becomes a :class:`SimulationResult`."""

    state: np.ndarray
    command: np.ndarray
    wrench: np.ndarray
    rotor_forces: np.ndarray
    saturated: np.ndarray
    status: str
    message: str
    metrics: TrackingMetrics


def _start_state(initial_state, settings: FlightSettings, params: VehicleParams) -> np.ndarray:
    """``initial_state`` checked, its quaternion made unit; default the flat state at the
    reference's start."""
    if initial_state is None:
        return start_state(settings, params)
    x0 = as_float_array("initial_state", initial_state, shape=(STATE_SIZE,)).copy()
    n = float(scaled_norm(x0[6:10]))
    if n == 0:
        raise InvalidInputError("`initial_state` has a zero quaternion (entries 6:10)")
    x0[6:10] /= n
    return x0


def _head(flat: FlatOutputs, n: int) -> FlatOutputs:
    """The first ``n`` samples of ``flat`` (``flat`` itself when it has ``n``)."""
    if flat.time.size == n:
        return flat
    return FlatOutputs(*(getattr(flat, f)[:n] for f in FlatOutputs.__dataclass_fields__))


def _verdict(s, r, settings: FlightSettings, xp):
    """Whether the state is valid; else ("diverged"|"crashed", reason)."""
    if not all(xp.isfinite(v) for v in s):
        return "diverged", "the state is not finite"
    ex, ey, ez = s[0] - r[0], s[1] - r[1], s[2] - r[2]
    if ex * ex + ey * ey + ez * ez > settings.max_position_error**2:
        return (
            "diverged",
            f"position error exceeds max_position_error={settings.max_position_error} m",
        )
    if s[10] * s[10] + s[11] * s[11] + s[12] * s[12] > settings.max_body_rate**2:
        return "diverged", f"body rate exceeds max_body_rate={settings.max_body_rate} rad/s"
    if settings.ground_height is not None and s[2] < settings.ground_height:
        return "crashed", f"altitude below ground_height={settings.ground_height} m"
    return None


def simulate(
    controller: Controller,
    reference,
    params: VehicleParams,
    *,
    duration=None,
    control_rate: float = 500.0,
    integration_step=None,
    initial_state=None,
    outside: Literal["raise", "hold"] = "raise",
    ground_height=None,
    max_position_error: float = 100.0,
    max_body_rate: float = 200.0,
    controller_params: VehicleParams | None = None,
    after_end: Literal["raise", "hold"] | None = None,
) -> SimulationResult:
    """Fly one vehicle along a reference with a fixed-rate controller.

    Parameters
    ----------
    controller : Controller
        E.g. :class:`~quadtraj.control.pd.PDController`.
    reference : Reference or PiecewisePolynomial
        What to track; the flight starts at its ``start_time``.
    params : VehicleParams
    duration : float, optional
        s; must be a multiple of the control period. Default: the reference's
        duration, ending at the last control instant at or before its end.
    control_rate : float, optional
        Hz (default 500).
    integration_step : float, optional
        RK4 step, s; at most the control period and dividing it (default: equal).
    initial_state : array_like, shape (13,), optional
        Default: the flat state of the reference at its start (on the trajectory).
    outside : {"raise", "hold"}, optional
        What a ``duration`` beyond the reference's end means: an error (default) or
        holding the final position with zero derivatives.
    ground_height : float, optional
        z (m) below which the flight ends as ``"crashed"``; default no ground.
    max_position_error : float, optional
        Distance from the reference (m) beyond which the flight is ``"diverged"``.
    max_body_rate : float, optional
        Body-rate norm (rad/s) beyond which the flight is ``"diverged"``.
    controller_params : VehicleParams, optional
        The vehicle the controller is given (its model: mass, gravity, inertia), when it
        differs from the one flown, ``params`` (a perturbed copy in a robustness study);
        default ``params``.
    after_end : {"raise", "hold"}, optional
        Deprecated alias of ``outside`` (warns).

    Returns
    -------
    SimulationResult
        Its ``time`` and ``desired`` arrays are read-only (shared by the flights of the
        same reference and settings).

    Raises
    ------
    Exception
        Whatever a user-defined controller raises propagates unchanged, with a note
        naming the control step and time; a failed flight is decided from the state only.
    """
    check_controller(controller)
    check_params(params)
    model = params if controller_params is None else controller_params
    check_params(model, "controller_params")
    settings = flight_settings(
        reference,
        duration=duration,
        control_rate=control_rate,
        integration_step=integration_step,
        outside=renamed_keyword("simulate", "after_end", "outside", after_end, outside, "raise"),
        ground_height=ground_height,
        max_position_error=max_position_error,
        max_body_rate=max_body_rate,
    )
    x0 = _start_state(initial_state, settings, params)
    gains = native_gains(controller)
    if gains is not None:
        flight = _fly_native(gains, params, settings, x0, model)
    else:
        flight = _fly_python(controller, params, settings, x0, model)
    return _result(flight, settings, controller.name, params.name)


def _result(flight: _Flight, settings: FlightSettings, controller: str, vehicle: str):
    """The :class:`SimulationResult` of ``flight``."""
    n = flight.command.shape[0]
    logger.debug("flight %s/%s: %s after %d steps", controller, vehicle, flight.status, n)
    return SimulationResult(
        settings.time[: n + 1],
        flight.state,
        _head(settings.desired, n + 1),
        flight.command,
        flight.wrench,
        flight.rotor_forces,
        flight.saturated,
        flight.status,
        flight.message,
        flight.metrics,
        controller,
        vehicle,
        settings.period,
        settings.step,
    )


def _fly_native(gains, params, settings: FlightSettings, x0, model: VehicleParams) -> _Flight:
    """The compiled loop on the rows sampled in ``settings`` (the same arithmetic as the Python
    loop); the metrics are the loop's own (the same operations as
    :meth:`TrackingMetrics.from_errors`)."""
    code, n, state, cmds, wrenches, forces, sats, met = fly_native(
        gains, params, settings, x0, sampled_spec(settings), model
    )
    if code == 0:
        status, message = "completed", "reached the end of the requested duration"
    else:
        status, reason = STATUS_REASONS[code]
        reason = reason.format(
            max_position_error=settings.max_position_error,
            max_body_rate=settings.max_body_rate,
            ground_height=settings.ground_height,
        )
        message = f"{reason} at t={settings.time[n + 1]:.6g} s"
    metrics = TrackingMetrics(met[0:3], met[3:6], met[6:9])
    return _Flight(state, cmds, wrenches, forces, sats, status, message, metrics)


def _fly_python(controller, params, settings: FlightSettings, x0, model: VehicleParams) -> _Flight:
    """The Python loop, its histories as arrays."""
    states, cmds, wrenches, forces, sats, status, message = _loop_single(
        controller, params, settings, x0, model
    )
    n = len(cmds)
    as4 = lambda rows: np.array(rows, dtype=float).reshape(n, 4)  # noqa: E731
    state = np.array(states)
    error = settings.desired.position[: n + 1] - state[:, :3]
    return _Flight(
        state,
        as4(cmds),
        as4(wrenches),
        as4(forces),
        np.array(sats, dtype=bool),
        status,
        message,
        TrackingMetrics.from_errors(settings.time[: n + 1], error),
    )


def _loop_single(controller, params, settings: FlightSettings, x0, believed: VehicleParams):
    """The inner loop: the controller in Python (given the vehicle ``believed``), the
    dynamics of each period native."""
    veh, xp, command = vehicle_constants(believed), al.SCALAR, controller.command
    model = flight_model(params, settings)
    rows = settings.ref_rows.tolist()
    refs = [ControlReference.from_flat(r) for r in rows]
    s = x0.tolist()
    states, cmds, wrenches, forces, sats = [s], [], [], [], []
    status, message = "completed", "reached the end of the requested duration"
    for k in range(len(rows) - 1):
        state = ControlState.from_flat(s)
        cmd = call_controller(controller, command, state, refs[k], veh, xp, k, settings.time[k])
        nxt, f, w, sat, code = native_step(model.step, s, cmd, controller, k)
        bad = ZERO_QUATERNION if code else _verdict(nxt, rows[k + 1], settings, xp)
        if bad is not None:
            status, reason = bad
            message = f"{reason} at t={settings.time[k + 1]:.6g} s"
            break
        s = nxt
        states.append(s)
        cmds.append(cmd)
        wrenches.append(w)
        forces.append(f)
        sats.append(sat)
    return states, cmds, wrenches, forces, sats, status, message
