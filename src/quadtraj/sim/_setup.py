"""Settings shared by the single and batch simulators: validation, time grid, metrics."""

from __future__ import annotations

import collections
import math
import threading
import weakref
from dataclasses import dataclass, field

import numpy as np

from .._checks import as_float_array, describe, readonly, require_count, require_positive
from ..control.base import Controller
from ..control.geometric import GeometricController
from ..control.pd import PDController
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from ..references import HelixReference, PolynomialReference, as_reference
from ..vehicle.flatness import FlatOutputs, flat_to_state
from ..vehicle.params import VehicleParams

#: Most control periods one flight may ask for (about 33 minutes at 500 Hz).
MAX_CONTROL_STEPS = 1_000_000
#: Most integration steps one flight may ask for (control periods times substeps).
MAX_INTEGRATION_STEPS = 10_000_000

#: Flight statuses, in the order of the batch simulator's status codes.
STATUSES = ("completed", "diverged", "crashed")
#: The verdict when a quaternion norm vanished in an integration step.
ZERO_QUATERNION = ("diverged", "numerical failure: float division by zero")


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
class FlightSettings:
    """Validated settings shared by the single and batch simulators.

    Its arrays are read-only, and so are those of ``desired`` when the value is kept to
    be handed out again (see :func:`flight_settings`).
    """

    time: np.ndarray
    desired: FlatOutputs
    ref_rows: np.ndarray
    substeps: int
    step: float
    period: float
    ground_height: float | None
    max_position_error: float
    max_body_rate: float
    #: ``[t0, period, substeps, steps, max_position_error, max_body_rate, has_ground,
    #: ground_height]``, the compiled loop's settings array, shape (8,).
    array: np.ndarray = field(repr=False, compare=False, default_factory=lambda: np.zeros(8))
    #: The reference's flat state at its start per vehicle flown, shape (13,) each
    #: (filled by :func:`start_state`).
    start_states: weakref.WeakKeyDictionary = field(
        repr=False, compare=False, default_factory=weakref.WeakKeyDictionary
    )


#: The keywords of the simulators that set the time grid and the flight envelope, with
#: their defaults (as documented in :func:`~quadtraj.sim.simulate`).
FLIGHT_OPTIONS = {
    "duration": None,
    "control_rate": 500.0,
    "integration_step": None,
    "outside": "raise",
    "ground_height": None,
    "max_position_error": 100.0,
    "max_body_rate": 200.0,
}
#: Most bytes of reference samples kept for flights flown again (a 12 s flight at
#: 500 Hz keeps about 1.7 MB).
MAX_REUSED_BYTES = 64 * 2**20


def _hold_after(flat: FlatOutputs, t: np.ndarray) -> FlatOutputs:
    """Extend ``flat`` to ``t`` holding its last position and yaw, derivatives zero."""
    k = t.size - flat.time.size
    z3, z1 = np.zeros((k, 3)), np.zeros(k)
    return FlatOutputs(  # type: ignore[call-arg]  # mypy cannot count the starred generator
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
            f"`{name}` must divide evenly: {describe(whole)} / {describe(part)} = {describe(ratio)} is not a positive "
            "integer"
        )
    return n


def _reference_range(ref) -> tuple[float, float]:
    """The reference's finite time range, or InvalidInputError naming the bad end."""
    try:
        t0, t_end = float(ref.start_time), float(ref.end_time)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidInputError(
            f"`reference` start_time and end_time must be numbers: {exc}"
        ) from None
    for label, value in (("start_time", t0), ("end_time", t_end)):
        if not math.isfinite(value):
            raise InvalidInputError(f"`reference.{label}` must be finite; got {describe(value)}")
    if not t_end > t0:
        raise InvalidInputError(
            f"`reference.end_time`={describe(t_end)} must be after `reference.start_time`={describe(t0)}"
        )
    return t0, t_end


def flight_settings(reference, **options) -> FlightSettings:
    """Validate the simulator's keywords and sample the reference at the control instants.

    ``options`` are keywords of :data:`FLIGHT_OPTIONS` (missing ones take their
    defaults). The settings of a :class:`~quadtraj.references.HelixReference` or a
    polynomial reference are kept (up to :data:`MAX_REUSED_BYTES` of samples, the least
    recently used dropped first) and handed out again when the same reference, by value,
    is flown with the same options: its samples are a function of those alone.
    """
    unknown = set(options) - set(FLIGHT_OPTIONS)
    if unknown:
        raise TypeError(
            f"flight_settings() got an unexpected keyword {describe(sorted(unknown)[0])}"
        )
    values = tuple(options.get(k, d) for k, d in FLIGHT_OPTIONS.items())
    key = _reuse_key(reference, values)
    if key is not None:
        with _REUSED_LOCK:
            settings = _REUSED.get(key)
            if settings is not None:
                _REUSED.move_to_end(key)
                return settings
    settings = _new_settings(as_reference(reference), *values)
    if key is not None:
        _keep(key, settings)
    return settings


def _reuse_key(reference, values: tuple):
    """What the samples of ``reference`` depend on, with the options; None when unknown
    (a reference of another class, or an option value that does not hash)."""
    if type(reference) is HelixReference:
        ref_key: tuple = ("helix", reference.radius, reference.height, reference.duration)
        ref_key += (reference.turns,)
    elif type(reference) is PiecewisePolynomial:
        ref_key = ("polynomial", reference, None)
    elif type(reference) is PolynomialReference:
        ref_key = ("polynomial", reference.trajectory, reference.yaw)
    else:
        return None
    key = (ref_key, tuple((type(v), v) for v in values))
    try:
        hash(key)
    except TypeError:
        return None
    return key


_REUSED: collections.OrderedDict = collections.OrderedDict()
_REUSED_LOCK = threading.Lock()


def _keep(key, settings: FlightSettings) -> None:
    """Keep ``settings`` under ``key``, dropping the least recently used beyond the budget."""
    size = settings.ref_rows.nbytes * 2
    if size > MAX_REUSED_BYTES:
        return
    for f in _FLAT_FIELDS:  # the samples are shared from now on
        readonly(getattr(settings.desired, f))
    with _REUSED_LOCK:
        _REUSED[key] = settings
        total = sum(p.ref_rows.nbytes * 2 for p in _REUSED.values())
        while total > MAX_REUSED_BYTES:
            _, old = _REUSED.popitem(last=False)
            total -= old.ref_rows.nbytes * 2


def clear_reused_settings() -> None:
    """Forget every kept :func:`flight_settings` value (the next flight samples again)."""
    with _REUSED_LOCK:
        _REUSED.clear()


def _time_grid(ref, duration, control_rate, integration_step) -> tuple:
    """``(t0, t_end, period, substeps, n)``: the reference's range, the control period
    (s), integration steps per period and control periods, validated and bounded."""
    t0, t_end = _reference_range(ref)
    dur = t_end - t0 if duration is None else require_positive("duration", duration)
    period = 1.0 / require_positive("control_rate", control_rate)
    h = (
        period
        if integration_step is None
        else require_positive("integration_step", integration_step)
    )
    if h > period * (1.0 + 1e-9):
        raise InvalidInputError(
            f"`integration_step`={describe(h)} s is larger than the control period {describe(period)} s "
            f"(control_rate={describe(control_rate)} Hz); the input is held over a control period"
        )
    require_count(
        "integration_step",
        period / h,
        MAX_INTEGRATION_STEPS,
        "integration steps per control period",
    )
    substeps = _count("integration_step", period, h)
    name = "control_rate" if duration is None else "duration"
    require_count(name, dur / period, MAX_CONTROL_STEPS, "control periods")
    if duration is None:  # the last control instant at or before the reference's end
        n = max(1, math.floor(dur / period * (1.0 + 1e-12) + 1e-9))
    else:
        n = _count("duration", dur, period)
    require_count("integration_step", n * substeps, MAX_INTEGRATION_STEPS, "integration steps")
    return t0, t_end, period, substeps, n


def _sample(ref, t: np.ndarray, t_end: float, outside) -> FlatOutputs:
    """The reference at the control instants ``t``, held after its end if allowed."""
    if not isinstance(outside, str) or outside not in ("raise", "hold"):
        raise InvalidInputError(f"`outside` must be 'raise' or 'hold'; got {describe(outside)}")
    inside = t <= t_end + 1e-9 * max(1.0, abs(t_end))
    if not np.all(inside) and outside == "raise":
        raise InvalidInputError(
            f"the simulation ends at {describe(float(t[-1]))} s, after the reference ends at {describe(t_end)} s; "
            "pass outside='hold' to hold the final position, or a shorter `duration`"
        )
    desired = ref.sample(t[inside])
    return desired if np.all(inside) else _hold_after(desired, t)


def _new_settings(
    ref,
    duration,
    control_rate,
    integration_step,
    outside,
    ground_height,
    max_position_error,
    max_body_rate,
) -> FlightSettings:
    """:func:`flight_settings` computed (the options in :data:`FLIGHT_OPTIONS` order)."""
    t0, t_end, period, substeps, n = _time_grid(ref, duration, control_rate, integration_step)
    t = t0 + period * np.arange(n + 1)
    desired = _sample(ref, t, t_end, outside)
    if ground_height is not None:
        ground_height = float(as_float_array("ground_height", ground_height, ndim=0))
    max_err = require_positive("max_position_error", max_position_error)
    max_rate = require_positive("max_body_rate", max_body_rate)
    ground = 0.0 if ground_height is None else ground_height
    array = [t[0], period, substeps, n, max_err, max_rate, float(ground_height is not None), ground]
    return FlightSettings(
        readonly(t),
        desired,
        readonly(desired.stacked()),
        substeps,
        period / substeps,
        period,
        ground_height,
        max_err,
        max_rate,
        readonly(np.array(array, dtype=float)),
    )


_FLAT_FIELDS = tuple(FlatOutputs.__dataclass_fields__)


def start_state(settings: FlightSettings, params: VehicleParams) -> np.ndarray:
    """The flat state (13,) of the reference at its first control instant, flying ``params``
    (read-only; computed once per vehicle and settings)."""
    x0 = settings.start_states.get(params)
    if x0 is None:
        first = FlatOutputs(*(getattr(settings.desired, f)[:1] for f in _FLAT_FIELDS))
        x0 = readonly(flat_to_state(first, params).state[0].copy())
        settings.start_states[params] = x0
    return x0


def call_controller(controller, command, state, row, vehicle, xp, step: int, time: float):
    """``command(state, row, vehicle, xp)``; an exception gets a note with the step and time."""
    try:
        return command(state, row, vehicle, xp)
    except Exception as exc:
        exc.add_note(
            f"raised by controller {describe(controller.name)} at control step {step}, t={time:.6g} s"
        )
        raise


def native_step(step, state, command, controller, k: int):
    """``step(state, command)`` of the native dynamics; a malformed command is named."""
    try:
        return step(state, command)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"controller {describe(controller.name)} must return 4 numbers (thrust, M_x, M_y, M_z); "
            f"at control step {k} it returned {describe(command)} ({exc})"
        ) from None


def check_controller(controller) -> None:
    """Raise unless ``controller`` follows the :class:`~quadtraj.control.base.Controller` protocol."""
    if type(controller) in _BUILT_IN:  # the protocol check costs ~10 us
        return
    if not isinstance(controller, Controller):
        raise InvalidInputError(
            "`controller` must have a `name` and a `command(state, reference, vehicle, xp)` "
            f"method; got {type(controller).__name__}"
        )


_BUILT_IN = (PDController, GeometricController)


def check_params(params, name: str = "params") -> None:
    """Raise unless ``params`` is a :class:`~quadtraj.vehicle.params.VehicleParams`."""
    if not isinstance(params, VehicleParams):
        raise InvalidInputError(f"`{name}` must be a VehicleParams; got {type(params).__name__}")
