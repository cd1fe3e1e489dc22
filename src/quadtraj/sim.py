"""Closed-loop simulation: a fixed-rate controller flying the rigid-body model.

The controller runs at ``control_rate`` (Hz); its commanded wrench goes through the
rotor mixer and clamps (:func:`quadtraj.vehicle.dynamics.actuate`) and is held
constant (zero-order hold) while the model is integrated with classical RK4 in
``integration_step`` steps (default: one step per control period). With a held input
the right-hand side is smooth inside each period, so the integration error is
``O(h^4)``; at the default 500 Hz it is about 1e-13 m over the 12 s course helix (see the
tests, which compare with ``scipy.integrate.solve_ivp`` at rtol 1e-12).

A flight ends early, with a status instead of NaNs, when the state stops being
finite or leaves the stated envelope (``"diverged"``), or goes below
``ground_height`` (``"crashed"``); otherwise its status is ``"completed"``.

:func:`simulate` flies one vehicle with plain Python floats (no array allocation in
the loop); :func:`simulate_batch` flies ``N`` vehicles at once with numpy arrays of
shape ``(N,)`` through the same equations.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._checks import as_float_array, require_nonnegative, require_positive, require_positive_int
from .control.base import Controller, vehicle_constants
from .errors import InvalidInputError
from .references import as_reference
from .vehicle import _algebra as al
from .vehicle.dynamics import STATE_SIZE, _actuate_components, _actuator_consts, _consts, _rk4
from .vehicle.flatness import FlatOutputs, flat_to_state
from .vehicle.params import VehicleParams
from .vehicle.rotations import euler_zxy_from_rotation, quat_to_rotation

__all__ = [
    "BatchSimulationResult",
    "SimulationResult",
    "TrackingMetrics",
    "perturbed_initial_states",
    "simulate",
    "simulate_batch",
]

logger = logging.getLogger(__name__)

_STATUSES = ("completed", "diverged", "crashed")


@dataclass(frozen=True)
class TrackingMetrics:
    """Per-axis position tracking error (reference minus actual) over a flight.

    Attributes
    ----------
    rms_error_m : ndarray, shape (3,)
        Root mean square over the control instants, m (x, y, z).
    max_error_m : ndarray, shape (3,)
        Largest absolute error, m.
    max_error_time_s : ndarray, shape (3,)
        When it occurs, s.
    """

    rms_error_m: np.ndarray
    max_error_m: np.ndarray
    max_error_time_s: np.ndarray

    @classmethod
    def from_errors(cls, time: np.ndarray, error: np.ndarray) -> TrackingMetrics:
        """Metrics of ``error`` (shape (n, 3)) sampled at ``time`` (n,)."""
        ab = np.abs(error)
        i = np.argmax(ab, axis=0)
        return cls(np.sqrt(np.mean(error**2, axis=0)), ab[i, [0, 1, 2]], time[i])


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


@dataclass(frozen=True)
class BatchSimulationResult:
    """``N`` flights of the same reference, sampled at the shared control instants.

    Attributes
    ----------
    time : ndarray, shape (n + 1,)
    state : ndarray, shape (N, n + 1, 13)
        After a vehicle's flight ends its state is held at its last valid value.
    desired : FlatOutputs
    saturation_count : ndarray of int, shape (N,)
    status : ndarray of str, shape (N,)
    end_time : ndarray, shape (N,)
        When each flight ended, s.
    rms_error_m, max_error_m, max_error_time_s : ndarray, shape (N, 3)
        Per vehicle and axis, over the valid part of each flight.
    """

    time: np.ndarray
    state: np.ndarray
    desired: FlatOutputs
    saturation_count: np.ndarray
    status: np.ndarray
    end_time: np.ndarray
    rms_error_m: np.ndarray
    max_error_m: np.ndarray
    max_error_time_s: np.ndarray

    @property
    def position(self) -> np.ndarray:
        """Actual positions, shape (N, n + 1, 3), m."""
        return self.state[:, :, 0:3]

    @property
    def velocity(self) -> np.ndarray:
        """Actual velocities, shape (N, n + 1, 3), m/s."""
        return self.state[:, :, 3:6]


@dataclass(frozen=True)
class _Plan:
    """Validated settings shared by the single and batch simulators."""

    time: np.ndarray
    desired: FlatOutputs
    ref_rows: np.ndarray
    substeps: int
    step: float
    period: float
    ground_height: float | None
    max_position_error: float
    max_body_rate: float


def _hold_after(flat: FlatOutputs, t: np.ndarray) -> FlatOutputs:
    """Extend ``flat`` to ``t`` holding its last position and yaw, derivatives zero."""
    k = t.size - flat.time.size
    z3, z1 = np.zeros((k, 3)), np.zeros(k)
    return FlatOutputs(
        t,
        np.vstack([flat.position, np.repeat(flat.position[-1:], k, axis=0)]),
        *(np.vstack([getattr(flat, a), z3]) for a in ("velocity", "acceleration", "jerk", "snap")),
        np.concatenate([flat.yaw, np.full(k, flat.yaw[-1])]),
        np.concatenate([flat.yaw_rate, z1]),
        np.concatenate([flat.yaw_acceleration, z1]),
    )


def _count(name: str, whole: float, part: float) -> int:
    ratio = whole / part
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise InvalidInputError(
            f"`{name}` must divide evenly: {whole!r} / {part!r} = {ratio!r} is not a positive "
            "integer"
        )
    return n


def _plan(reference, duration, control_rate, integration_step, after_end, ground_height,
          max_position_error, max_body_rate) -> _Plan:  # fmt: skip
    ref = as_reference(reference)
    t0, t_end = float(ref.start_time), float(ref.end_time)
    dur = t_end - t0 if duration is None else require_positive("duration", duration)
    period = 1.0 / require_positive("control_rate", control_rate)
    h = period if integration_step is None else require_positive("integration_step",
                                                                 integration_step)  # fmt: skip
    if h > period * (1.0 + 1e-9):
        raise InvalidInputError(
            f"`integration_step`={h!r} s is larger than the control period {period!r} s "
            f"(control_rate={control_rate!r} Hz); the input is held over a control period"
        )
    substeps = _count("integration_step", period, h)
    if duration is None:  # the last control instant at or before the reference's end
        n = max(1, math.floor(dur / period * (1.0 + 1e-12) + 1e-9))
    else:
        n = _count("duration", dur, period)
    if after_end not in ("raise", "hold"):
        raise InvalidInputError(f"`after_end` must be 'raise' or 'hold'; got {after_end!r}")
    t = t0 + period * np.arange(n + 1)
    inside = t <= t_end + 1e-9 * max(1.0, abs(t_end))
    if not np.all(inside) and after_end == "raise":
        raise InvalidInputError(
            f"the simulation ends at {t[-1]!r} s, after the reference ends at {t_end!r} s; "
            "pass after_end='hold' to hold the final position, or a shorter `duration`"
        )
    desired = ref.sample(t[inside])
    if not np.all(inside):
        desired = _hold_after(desired, t)
    if ground_height is not None:
        ground_height = float(as_float_array("ground_height", ground_height, ndim=0))
    return _Plan(t, desired, desired.stacked(), substeps, period / substeps, period, ground_height,
                 require_positive("max_position_error", max_position_error),
                 require_positive("max_body_rate", max_body_rate))  # fmt: skip


def _check_controller(controller) -> None:
    if not isinstance(controller, Controller):
        raise InvalidInputError(
            "`controller` must have a `name` and a `command(state, reference, vehicle, xp)` "
            f"method; got {type(controller).__name__}"
        )


def _check_params(params) -> None:
    if not isinstance(params, VehicleParams):
        raise InvalidInputError(f"`params` must be a VehicleParams; got {type(params).__name__}")


def _start_state(initial_state, desired: FlatOutputs, params: VehicleParams) -> np.ndarray:
    if initial_state is not None:
        x0 = as_float_array("initial_state", initial_state, shape=(STATE_SIZE,)).copy()
        n = np.linalg.norm(x0[6:10])
        if n == 0:
            raise InvalidInputError("`initial_state` has a zero quaternion (entries 6:10)")
        x0[6:10] /= n
        return x0
    return flat_to_state(_head(desired, 1), params).state[0]


def _head(flat: FlatOutputs, n: int) -> FlatOutputs:
    """The first ``n`` samples of ``flat``."""
    return FlatOutputs(*(getattr(flat, f)[:n] for f in FlatOutputs.__dataclass_fields__))


def _verdict(s, r, plan: _Plan, xp):
    """Whether the state is valid; else ("diverged"|"crashed", reason)."""
    if not all(xp.isfinite(v) for v in s):
        return "diverged", "the state is not finite"
    ex, ey, ez = s[0] - r[0], s[1] - r[1], s[2] - r[2]
    if ex * ex + ey * ey + ez * ez > plan.max_position_error**2:
        return "diverged", f"position error exceeds max_position_error={plan.max_position_error} m"
    if s[10] * s[10] + s[11] * s[11] + s[12] * s[12] > plan.max_body_rate**2:
        return "diverged", f"body rate exceeds max_body_rate={plan.max_body_rate} rad/s"
    if plan.ground_height is not None and s[2] < plan.ground_height:
        return "crashed", f"altitude below ground_height={plan.ground_height} m"
    return None


def simulate(controller: Controller, reference, params: VehicleParams, *, duration=None,
             control_rate: float = 500.0, integration_step=None, initial_state=None,
             after_end: str = "raise", ground_height=None, max_position_error: float = 100.0,
             max_body_rate: float = 200.0) -> SimulationResult:  # fmt: skip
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
    after_end : {"raise", "hold"}, optional
        What a ``duration`` beyond the reference's end means: an error (default) or
        holding the final position with zero derivatives.
    ground_height : float, optional
        z (m) below which the flight ends as ``"crashed"``; default no ground.
    max_position_error : float, optional
        Distance from the reference (m) beyond which the flight is ``"diverged"``.
    max_body_rate : float, optional
        Body-rate norm (rad/s) beyond which the flight is ``"diverged"``.

    Returns
    -------
    SimulationResult
    """
    _check_controller(controller)
    _check_params(params)
    plan = _plan(reference, duration, control_rate, integration_step, after_end, ground_height,
                 max_position_error, max_body_rate)  # fmt: skip
    x0 = _start_state(initial_state, plan.desired, params)
    states, cmds, wrenches, forces, sats, status, message = _loop_single(
        controller, params, plan, x0
    )
    n = len(cmds)
    time = plan.time[: n + 1]
    desired = _head(plan.desired, n + 1)
    state = np.array(states)
    metrics = TrackingMetrics.from_errors(time, desired.position - state[:, :3])
    as4 = lambda rows: np.array(rows, dtype=float).reshape(n, 4)  # noqa: E731
    logger.debug("flight %s/%s: %s after %d steps", controller.name, params.name, status, n)
    return SimulationResult(time, state, desired, as4(cmds), as4(wrenches), as4(forces),
                            np.array(sats, dtype=bool), status, message, metrics,
                            controller.name, params.name, plan.period, plan.step)  # fmt: skip


def _loop_single(controller, params, plan: _Plan, x0):
    """The inner loop on Python floats."""
    veh, act, c = vehicle_constants(params), _actuator_consts(params), _consts(params)
    xp, h, sub, command = al.SCALAR, plan.step, plan.substeps, controller.command
    rows = plan.ref_rows.tolist()
    s = x0.tolist()
    states, cmds, wrenches, forces, sats = [s], [], [], [], []
    status, message = "completed", "reached the end of the requested duration"
    for k in range(len(rows) - 1):
        try:
            cmd = command(s, rows[k], veh, xp)
            f, w, sat = _actuate_components(cmd, act, xp)
            for _ in range(sub):
                s = _rk4(s, w, h, c, xp)
            bad = _verdict(s, rows[k + 1], plan, xp)
        except (ArithmeticError, ValueError) as exc:
            bad = ("diverged", f"numerical failure: {exc}")
        if bad is not None:
            status, reason = bad
            message = f"{reason} at t={plan.time[k + 1]:.6g} s"
            break
        states.append(s)
        cmds.append(cmd)
        wrenches.append(w)
        forces.append(f)
        sats.append(sat)
    return states, cmds, wrenches, forces, sats, status, message


def perturbed_initial_states(
    reference, params: VehicleParams, n: int, *, position_std=0.0, velocity_std=0.0,
    attitude_std=0.0, seed=None,
) -> np.ndarray:  # fmt: skip
    """Initial states scattered about the reference's start, for Monte-Carlo runs.

    Parameters
    ----------
    reference : Reference or PiecewisePolynomial
    params : VehicleParams
    n : int
        Number of states.
    position_std, velocity_std : float, optional
        Standard deviation per axis of the offsets, m and m/s.
    attitude_std : float, optional
        Standard deviation of a random rotation vector per axis, rad.
    seed : int or numpy.random.Generator, optional
        The only source of randomness.

    Returns
    -------
    ndarray, shape (n, 13)
    """
    n = require_positive_int("n", n)
    _check_params(params)
    std = [require_nonnegative(k, v) for k, v in (("position_std", position_std),
           ("velocity_std", velocity_std), ("attitude_std", attitude_std))]  # fmt: skip
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    ref = as_reference(reference)
    base = flat_to_state(ref.sample([ref.start_time]), params).state[0]
    X = np.repeat(base[None, :], n, axis=0)
    X[:, 0:3] += rng.normal(0.0, std[0], (n, 3))
    X[:, 3:6] += rng.normal(0.0, std[1], (n, 3))
    rv = rng.normal(0.0, std[2], (n, 3))
    ang = np.linalg.norm(rv, axis=1)
    axis = np.where(ang[:, None] > 0, rv / np.maximum(ang, 1e-300)[:, None], 0.0)
    dq = np.column_stack([axis * np.sin(ang / 2)[:, None], np.cos(ang / 2)])
    X[:, 6:10] = _quat_mul(X[:, 6:10], dq)
    return X


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of ``xyzw`` quaternions, shape (n, 4)."""
    av, aw, bv, bw = a[:, :3], a[:, 3:], b[:, :3], b[:, 3:]
    vec = aw * bv + bw * av + np.cross(av, bv)
    return np.column_stack([vec, aw * bw - np.sum(av * bv, axis=1, keepdims=True)])


def _batch_consts(params, n: int):
    """Dynamics, actuator and controller constants of N vehicles (arrays where they differ)."""
    if isinstance(params, VehicleParams):
        plist = [params] * n
    else:
        plist = list(params) if isinstance(params, Sequence) else []
    if len(plist) != n or not all(isinstance(p, VehicleParams) for p in plist):
        raise InvalidInputError(
            f"`params` must be a VehicleParams or a sequence of {n} of them (one per state)"
        )
    if len({p.yaw_from_rotors for p in plist}) != 1:
        raise InvalidInputError("`params` must agree on whether the rotors produce the yaw moment")
    if all(p is plist[0] for p in plist):
        return _consts(plist[0]), _actuator_consts(plist[0]), vehicle_constants(plist[0]), plist
    m = np.array([p.mass for p in plist])
    g = np.array([p.gravity for p in plist])
    J = tuple(np.stack([p.inertia.ravel() for p in plist]).T)
    Ji = tuple(np.stack([p.inertia_inv.ravel() for p in plist]).T)
    mix = np.stack([p.mixer for p in plist], axis=-1)
    alloc = np.stack([p.allocation for p in plist], axis=-1)
    act = ([list(r) for r in mix], [list(r) for r in alloc],
           np.array([p.rotor_force_min for p in plist]),
           np.array([p.rotor_force_max for p in plist]), plist[0].yaw_from_rotors)  # fmt: skip
    return (m, g, J, Ji), act, vehicle_constants(plist), plist


def _batch_verdict(s, r, plan: _Plan):
    """Per-vehicle status codes after a step: 0 fine, 1 diverged, 2 crashed."""
    finite = np.ones(s[0].shape, dtype=bool)
    for v in s:
        finite &= np.isfinite(v)
    err2 = (s[0] - r[0]) ** 2 + (s[1] - r[1]) ** 2 + (s[2] - r[2]) ** 2
    rate2 = s[10] ** 2 + s[11] ** 2 + s[12] ** 2
    code = np.where(~finite | (err2 > plan.max_position_error**2)
                    | (rate2 > plan.max_body_rate**2), 1, 0)  # fmt: skip
    if plan.ground_height is not None:
        code = np.where((code == 0) & (s[2] < plan.ground_height), 2, code)
    return code


def simulate_batch(controller: Controller, reference, params, initial_states, *, duration=None,
                   control_rate: float = 500.0, integration_step=None, after_end: str = "raise",
                   ground_height=None, max_position_error: float = 100.0,
                   max_body_rate: float = 200.0) -> BatchSimulationResult:  # fmt: skip
    """Fly ``N`` vehicles at once (vectorised over vehicles), e.g. for Monte-Carlo runs.

    Parameters
    ----------
    controller : Controller
    reference : Reference or PiecewisePolynomial
        Shared by all vehicles.
    params : VehicleParams or sequence of N VehicleParams
        One vehicle for all, or one per vehicle (mass, inertia, limits may differ).
    initial_states : array_like, shape (N, 13)
        See :func:`perturbed_initial_states` for seeded random scatter.
    duration, control_rate, integration_step, after_end, ground_height, \
max_position_error, max_body_rate
        As in :func:`simulate`.

    Returns
    -------
    BatchSimulationResult
    """
    _check_controller(controller)
    X0 = as_float_array("initial_states", initial_states, shape=(None, STATE_SIZE)).copy()
    N = X0.shape[0]
    norms = np.linalg.norm(X0[:, 6:10], axis=1)
    if np.any(norms == 0):
        raise InvalidInputError(f"`initial_states`[{int(np.argmin(norms))}] has a zero quaternion")
    X0[:, 6:10] /= norms[:, None]
    c, act, veh, _ = _batch_consts(params, N)
    plan = _plan(reference, duration, control_rate, integration_step, after_end, ground_height,
                 max_position_error, max_body_rate)  # fmt: skip
    out, sat_count, code, end_step = _loop_batch(controller, plan, X0, c, act, veh)
    statuses = np.array(_STATUSES)[code]
    state = np.ascontiguousarray(out.transpose(2, 0, 1))
    rms, mx, mxt = np.empty((N, 3)), np.empty((N, 3)), np.empty((N, 3))
    for i in range(N):
        k = end_step[i] + 1
        err = plan.desired.position[:k] - state[i, :k, :3]
        m = TrackingMetrics.from_errors(plan.time[:k], err)
        rms[i], mx[i], mxt[i] = m.rms_error_m, m.max_error_m, m.max_error_time_s
    return BatchSimulationResult(plan.time, state, plan.desired, sat_count, statuses,
                                 plan.time[end_step], rms, mx, mxt)  # fmt: skip


def _loop_batch(controller, plan: _Plan, X0, c, act, veh):
    """The inner loop on arrays of shape (N,); failed vehicles are frozen."""
    xp, h, sub, command = al.ARRAY, plan.step, plan.substeps, controller.command
    N, K = X0.shape[0], plan.time.size - 1
    rows = plan.ref_rows.tolist()  # floats broadcast against the (N,) state arrays
    out = np.empty((K + 1, STATE_SIZE, N))
    out[0] = X0.T
    s = list(X0.T.copy())
    code = np.zeros(N, dtype=int)
    end_step = np.full(N, K)
    sat_count = np.zeros(N, dtype=int)
    alive = np.ones(N, dtype=bool)
    with np.errstate(all="ignore"):
        for k in range(K):
            cmd = command(s, rows[k], veh, xp)
            _, w, sat = _actuate_components(cmd, act, xp)
            new = s
            for _ in range(sub):
                new = _rk4(new, w, h, c, xp)
            sat_count += sat & alive
            verdict = _batch_verdict(new, rows[k + 1], plan)
            failed = alive & (verdict > 0)
            if failed.any():
                code[failed], end_step[failed] = verdict[failed], k
                alive &= ~failed
            if not alive.all():
                new = [np.where(alive, a, b) for a, b in zip(new, s, strict=True)]
            out[k + 1] = new
            s = new
    return out, sat_count, code, end_step
