"""``N`` simulated flights at once, vectorised over the vehicles (Monte-Carlo runs)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._checks import (
    as_float_array,
    describe,
    renamed_keyword,
    require_count,
    require_nonnegative,
    require_positive_int,
    scaled_norm,
)
from ..control.base import Controller, ControlReference, ControlState, vehicle_constants
from ..errors import InvalidInputError
from ..references import as_reference
from ..vehicle import algebra as al
from ..vehicle.dynamics import STATE_SIZE
from ..vehicle.flatness import FlatOutputs, flat_to_state
from ..vehicle.params import VehicleParams
from ._native import flight_model, fly_batch, native_gains, sampled_spec, vehicle_arrays
from ._setup import (
    STATUSES,
    FlightSettings,
    TrackingMetrics,
    call_controller,
    check_controller,
    check_params,
    flight_settings,
    native_step,
)

__all__ = [
    "BatchSimulationResult",
    "perturbed_initial_states",
    "simulate_batch",
]

#: Most vehicles in one batch (their states are stored at every control instant).
MAX_VEHICLES = 100_000
#: The largest standard deviation of an initial perturbation (m, m/s, rad).
MAX_STD = 1e6
#: Most states one batch stores (vehicles times control instants; 1 GB of float64).
MAX_STORED_STATES = 10_000_000


@dataclass(frozen=True)
class BatchSimulationResult:
    """``N`` flights of the same reference, sampled at the shared control instants.

    Attributes
    ----------
    time : ndarray, shape (n + 1,)
        The control instants, s (every ``stride``-th of them).
    state : ndarray, shape (N, n + 1, 13) or None
        As :attr:`~quadtraj.sim.SimulationResult.state`; after a vehicle's flight ends its state is
        held at its last valid value. None when flown with ``histories=False``.
    desired : FlatOutputs
        The reference at ``time``.
    saturation_count : ndarray of int, shape (N,)
        Control periods in which a rotor was clamped, per vehicle.
    status : ndarray of str, shape (N,)
        "completed", "diverged" or "crashed" per vehicle.
    end_time : ndarray, shape (N,)
        When each flight ended, s.
    rms_error_m, max_error_m, max_error_time_s : ndarray, shape (N, 3)
        Per vehicle and axis, over the valid part of each flight.
    final_state : ndarray, shape (N, 13)
        Each vehicle's last valid state.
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
    final_state: np.ndarray | None = None

    @property
    def position(self) -> np.ndarray:
        """Actual positions, shape (N, n + 1, 3), m."""
        return self.state[:, :, 0:3]

    @property
    def velocity(self) -> np.ndarray:
        """Actual velocities, shape (N, n + 1, 3), m/s."""
        return self.state[:, :, 3:6]


def random_generator(seed) -> np.random.Generator:
    """A generator from ``seed``: None, an integer >= 0 or a numpy Generator."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or (
        isinstance(seed, int | np.integer) and not isinstance(seed, bool) and seed >= 0
    ):
        return np.random.default_rng(seed)
    raise InvalidInputError(
        f"`seed` must be None, an integer >= 0 or a numpy.random.Generator; got {describe(seed)}"
    )


def perturbed_initial_states(
    reference,
    params: VehicleParams,
    n: int,
    *,
    position_std=0.0,
    velocity_std=0.0,
    attitude_std=0.0,
    seed=None,
) -> np.ndarray:
    """Initial states scattered about the reference's start, for Monte-Carlo runs.

    Parameters
    ----------
    reference : Reference or PiecewisePolynomial
    params : VehicleParams
    n : int
        Number of states.
    position_std, velocity_std : float, optional
        Standard deviation per axis of the offsets, m and m/s (at most ``MAX_STD`` = 1e6).
    attitude_std : float, optional
        Standard deviation of a random rotation vector per axis, rad (at most 1e6).
    seed : int or numpy.random.Generator, optional
        The only source of randomness.

    Returns
    -------
    ndarray, shape (n, 13)
    """
    n = require_positive_int("n", n, MAX_VEHICLES)
    check_params(params)
    std = [
        require_nonnegative(k, v)
        for k, v in (
            ("position_std", position_std),
            ("velocity_std", velocity_std),
            ("attitude_std", attitude_std),
        )
    ]
    for k, v in zip(("position_std", "velocity_std", "attitude_std"), std, strict=True):
        if v > MAX_STD:
            raise InvalidInputError(f"`{k}` must be at most {MAX_STD:g}; got {describe(v)}")
    rng = random_generator(seed)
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


def unit_quaternion_states(X: np.ndarray) -> np.ndarray:
    """A copy of the states ``X`` (N, 13) with each quaternion divided by its norm, as
    every flight starts; InvalidInputError names a zero quaternion."""
    norms = scaled_norm(X[:, 6:10], axis=1)
    if np.any(norms == 0):
        raise InvalidInputError(f"`initial_states`[{int(np.argmin(norms))}] has a zero quaternion")
    out = X.copy()
    out[:, 6:10] /= norms[:, None]
    return out


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of ``xyzw`` quaternions, shape (n, 4)."""
    av, aw, bv, bw = a[:, :3], a[:, 3:], b[:, :3], b[:, 3:]
    vec = aw * bv + bw * av + np.cross(av, bv)
    return np.column_stack([vec, aw * bw - np.sum(av * bv, axis=1, keepdims=True)])


def _vehicle_list(params, n: int) -> list:
    """``params`` as a list of n VehicleParams (one for all or one per flight)."""
    if isinstance(params, VehicleParams):
        return [params] * n
    plist = list(params) if isinstance(params, Sequence) else []
    if len(plist) != n or not all(isinstance(p, VehicleParams) for p in plist):
        raise InvalidInputError(
            f"`params` must be a VehicleParams or a sequence of {n} of them (one per state)"
        )
    return plist


def batch_gains(controller, n: int):
    """``(kind, gains (1, 13) or (n, 13))`` of a built-in controller or a sequence of n of
    them (one per flight), None for a single controller that flies in Python."""
    if isinstance(controller, Sequence) and not isinstance(controller, str):
        ctls = list(controller)
        found = [native_gains(c) for c in ctls]
        rows = [r for r in found if r is not None]
        if len(ctls) != n or len(rows) != n or any(r[0] != rows[0][0] for r in rows):
            raise InvalidInputError(
                f"`controller` as a sequence must hold {n} built-in controllers (one per state) "
                "of one class, PDController or GeometricController; got "
                f"{len(ctls)} of {sorted({type(c).__name__ for c in ctls})}"
            )
        return rows[0][0], np.stack([r[1] for r in rows])
    check_controller(controller)
    gains = native_gains(controller)
    return None if gains is None else (gains[0], gains[1][None, :])


def _batch_verdict(s, r, settings: FlightSettings):
    """Per-vehicle status codes after a step: 0 fine, 1 diverged, 2 crashed."""
    finite = np.ones(s[0].shape, dtype=bool)
    for v in s:
        finite &= np.isfinite(v)
    err2 = (s[0] - r[0]) ** 2 + (s[1] - r[1]) ** 2 + (s[2] - r[2]) ** 2
    rate2 = s[10] ** 2 + s[11] ** 2 + s[12] ** 2
    code = np.where(
        ~finite | (err2 > settings.max_position_error**2) | (rate2 > settings.max_body_rate**2),
        1,
        0,
    )
    if settings.ground_height is not None:
        code = np.where((code == 0) & (s[2] < settings.ground_height), 2, code)
    return code


def simulate_batch(
    controller: Controller,
    reference,
    params,
    initial_states,
    *,
    duration=None,
    control_rate: float = 500.0,
    integration_step=None,
    outside: Literal["raise", "hold"] = "raise",
    ground_height=None,
    max_position_error: float = 100.0,
    max_body_rate: float = 200.0,
    histories: bool = True,
    stride: int = 1,
    threads=None,
    controller_params: VehicleParams | None = None,
    after_end: Literal["raise", "hold"] | None = None,
) -> BatchSimulationResult:
    """Fly ``N`` vehicles at once (vectorised over vehicles), e.g. for Monte-Carlo runs.

    Parameters
    ----------
    controller : Controller or sequence of N built-in controllers
        One controller for all vehicles, or one per vehicle (e.g. PDControllers with
        different gains; all of one built-in class, flown in the compiled core). A
        user-defined controller runs in Python on (N,) arrays, the dynamics native.
    reference : Reference or PiecewisePolynomial
        Shared by all vehicles.
    params : VehicleParams or sequence of N VehicleParams
        One vehicle for all, or one per vehicle (mass, inertia, limits may differ).
    initial_states : array_like, shape (N, 13)
        See :func:`perturbed_initial_states` for seeded random scatter.
    duration, control_rate, integration_step, outside, ground_height, \
max_position_error, max_body_rate
        As in :func:`simulate`.
    histories : bool, optional
        Keep every state (default). False keeps only the metrics and the final states
        (``state`` is None), for large batches; it needs a controller that flies in the
        compiled core (the built-in :class:`~quadtraj.control.pd.PDController` or
        :class:`~quadtraj.control.geometric.GeometricController`).
    stride : int, optional
        Keep the states (and ``time``, ``desired``) at every ``stride``-th control
        instant only (default 1, all); the metrics still use every instant.
    threads : int, optional
        Threads of the compiled loop (default: the machine's cores); at most 1024.
    controller_params : VehicleParams, optional
        The vehicle every flight's controller is given (its model: mass, gravity, inertia)
        when it differs from the vehicles flown (perturbed copies of it in a robustness
        study, :func:`~quadtraj.monte_carlo`); default: each flight's own ``params``.
    after_end : {"raise", "hold"}, optional
        Deprecated alias of ``outside`` (warns).

    Returns
    -------
    BatchSimulationResult
    """
    X0 = _initial_states(initial_states)
    N = X0.shape[0]
    gains = batch_gains(controller, N)
    plist = _vehicle_list(params, N)
    if controller_params is not None:
        check_params(controller_params, "controller_params")
    settings = flight_settings(
        reference,
        duration=duration,
        control_rate=control_rate,
        integration_step=integration_step,
        outside=renamed_keyword(
            "simulate_batch", "after_end", "outside", after_end, outside, "raise"
        ),
        ground_height=ground_height,
        max_position_error=max_position_error,
        max_body_rate=max_body_rate,
    )
    stride = _check_storage(histories, stride, settings, N)
    if gains is not None:
        vehicles = vehicle_arrays(plist, controller_params)
        return _batch_native(gains, vehicles, settings, X0, histories, stride, _threads(threads, N))
    if not histories:
        raise InvalidInputError(
            "`histories`=False needs a built-in controller (PDController, GeometricController); "
            f"got {type(controller).__name__}"
        )
    believed = plist if controller_params is None else controller_params
    return _batch_python(controller, plist, settings, X0, stride, believed)


def _initial_states(initial_states) -> np.ndarray:
    """``initial_states`` as a checked (N, 13) array, 1 <= N <= MAX_VEHICLES, with unit
    quaternions."""
    X0 = as_float_array("initial_states", initial_states, shape=(None, STATE_SIZE))
    N = X0.shape[0]
    if N == 0:
        raise InvalidInputError("`initial_states` must hold at least one state; got shape (0, 13)")
    require_count("initial_states", N, MAX_VEHICLES, "vehicles")
    return unit_quaternion_states(X0)


def _check_storage(histories, stride, settings: FlightSettings, N: int) -> int:
    """``histories`` and ``stride`` checked, and the stored states bounded; the stride."""
    if not isinstance(histories, bool):
        raise InvalidInputError(f"`histories` must be True or False; got {describe(histories)}")
    stride = require_positive_int("stride", stride)
    if stride > settings.time.size - 1:
        raise InvalidInputError(
            f"`stride` must be at most the number of control periods {settings.time.size - 1}; "
            f"got {stride}"
        )
    if histories:  # metrics only keeps no history, so only the vehicle count is bounded
        require_count(
            "initial_states",
            N * (settings.time.size // stride + 1),
            MAX_STORED_STATES,
            "stored states (vehicles times kept control instants)",
        )
    return stride


def _batch_python(controller, plist: list, settings: FlightSettings, X0, stride: int, believed):
    """The batch of a user-defined controller: the Python loop on (N,) arrays, the controller
    given the vehicle(s) ``believed``, then the metrics of each flight."""
    N = X0.shape[0]
    model = flight_model(plist, settings)
    out, sat_count, code, end_step = _loop_batch(
        controller, settings, X0, model, vehicle_constants(believed)
    )
    state = np.ascontiguousarray(out.transpose(1, 0, 2))
    rms, mx, mxt = np.empty((N, 3)), np.empty((N, 3)), np.empty((N, 3))
    for i in range(N):
        k = end_step[i] + 1
        err = settings.desired.position[:k] - state[i, :k, :3]
        m = TrackingMetrics.from_errors(settings.time[:k], err)
        rms[i], mx[i], mxt[i] = m.rms_error_m, m.max_error_m, m.max_error_time_s
    return BatchSimulationResult(
        settings.time[::stride],
        state[:, ::stride].copy(),
        _every(settings.desired, stride),
        sat_count,
        np.array(STATUSES)[code],
        settings.time[end_step],
        rms,
        mx,
        mxt,
        state[np.arange(N), end_step].copy(),
    )


def native_batch(
    gains, vehicles: np.ndarray, reference, X0: np.ndarray, *, threads=None, **options
):
    """Metrics-only native flights of prepared arrays (for :func:`~quadtraj.monte_carlo`).

    ``gains`` as from :func:`batch_gains`, ``vehicles`` (1, 69) or (N, 69) (see
    :mod:`._native`), ``X0`` (N, 13) with unit quaternions; ``options`` the keywords of
    :data:`~._setup.FLIGHT_OPTIONS`. Returns a :class:`BatchSimulationResult`.
    """
    settings = flight_settings(reference, **options)
    return _batch_native(gains, vehicles, settings, X0, False, 1, _threads(threads, X0.shape[0]))


def _every(flat: FlatOutputs, stride: int) -> FlatOutputs:
    """Every ``stride``-th sample of ``flat``."""
    if stride == 1:
        return flat
    return FlatOutputs(*(getattr(flat, f)[::stride] for f in FlatOutputs.__dataclass_fields__))


def _threads(threads, n: int) -> int:
    if threads is None:
        return max(1, min(os.cpu_count() or 1, n))
    t = require_positive_int("threads", threads)
    if t > 1024:
        raise InvalidInputError(f"`threads` must be at most 1024; got {describe(threads)}")
    return t


#: Status names of the compiled loop's codes (0 completed, 4 crashed, else diverged).
_NATIVE_STATUS = np.array(["completed", "diverged", "diverged", "diverged", "crashed", "diverged"])


def _batch_native(
    gains, params, settings: FlightSettings, X0, histories: bool, stride: int, threads: int
):
    """The compiled batch on the rows sampled in ``settings``."""
    code, steps, sat, final, met, state = fly_batch(
        gains,
        params,
        settings,
        X0,
        sampled_spec(settings),
        histories=histories,
        stride=stride,
        threads=threads,
    )
    return BatchSimulationResult(
        settings.time[::stride],
        state,
        _every(settings.desired, stride),
        sat,
        _NATIVE_STATUS[code],
        settings.time[steps],
        met[:, 0:3],
        met[:, 3:6],
        met[:, 6:9],
        final,
    )


def _commands(cmd, n: int, controller, k: int) -> np.ndarray:
    """The controller's 4 components (floats or (n,) arrays) as an (n, 4) array."""
    try:
        if len(cmd) != 4:
            raise ValueError(f"{len(cmd)} components")
        return np.ascontiguousarray(
            np.column_stack([np.broadcast_to(np.asarray(c, dtype=float), (n,)) for c in cmd])
        )
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"controller {describe(controller.name)} must return 4 components (thrust, M_x, M_y, M_z), "
            f"floats or arrays of shape ({n},); at control step {k}: {exc}"
        ) from None


def _loop_batch(controller, settings: FlightSettings, X0, model, veh):
    """The inner loop: the controller on arrays of shape (N,), the dynamics native; failed
    vehicles are frozen. Returns the states (K + 1, N, 13) and the per-vehicle outcomes."""
    xp, command = al.ARRAY, controller.command
    N, K = X0.shape[0], settings.time.size - 1
    rows = settings.ref_rows.tolist()  # floats broadcast against the (N,) state arrays
    refs = [ControlReference.from_flat(r) for r in rows]
    out = np.empty((K + 1, N, STATE_SIZE))
    out[0] = X0
    S = np.ascontiguousarray(X0)
    code = np.zeros(N, dtype=int)
    end_step = np.full(N, K)
    sat_count = np.zeros(N, dtype=int)
    alive = np.ones(N, dtype=bool)
    with np.errstate(all="ignore"):
        for k in range(K):
            state = ControlState.from_flat(S.T)
            cmd = call_controller(controller, command, state, refs[k], veh, xp, k, settings.time[k])
            C = _commands(cmd, N, controller, k)
            new, _, _, sat, step_code = native_step(model.step_batch, S, C, controller, k)
            sat_count += sat.astype(bool) & alive
            verdict = np.where(step_code != 0, 1, _batch_verdict(new.T, rows[k + 1], settings))
            failed = alive & (verdict > 0)
            if failed.any():
                code[failed], end_step[failed] = verdict[failed], k
                alive &= ~failed
            if not alive.all():
                new = np.where(alive[:, None], new, S)
            out[k + 1] = new
            S = new
    return out, sat_count, code, end_step
