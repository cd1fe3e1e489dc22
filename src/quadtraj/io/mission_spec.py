"""The mission's records: frozen dataclasses of validated plain values.

A :class:`Mission` is what :func:`quadtraj.io.mission_file.load_mission` and
:func:`~quadtraj.io.mission_file.mission_from_dict` return (the file format is described
in :mod:`quadtraj.io.mission_file`); the constructors here check nothing. Nested
mappings are read-only (:func:`freeze`); :func:`thaw` gives plain dicts and lists back.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ..planning.problem import parse_order

__all__ = ["Mission", "MissionError"]


def freeze(value):
    """Nested dicts and lists as read-only mappings and tuples."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: freeze(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    return value


def thaw(value):
    """The inverse of :func:`freeze`: plain dicts and lists (strings pass through)."""
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [thaw(v) for v in value]
    return value


_EMPTY: MappingProxyType = MappingProxyType({})
#: The orders a mission names in words when written (jerk, snap); their numbers come from
#: the one order table, :func:`quadtraj.planning.problem.parse_order`.
ORDER_WORDS: dict[int, str] = {parse_order(w): w for w in ("jerk", "snap")}


class MissionError(InvalidInputError):
    """A mission file or dictionary is malformed; the message names the file and key path."""


@dataclass(frozen=True)
class TimingSpec:
    """How the node times are found.

    Attributes
    ----------
    mode : {"fixed", "heuristic", "optimize"}
    times : tuple of float or None
        ``fixed``: the node times, seconds, strictly increasing.
    speed : float or None
        ``heuristic``: average speed, m/s (segment time = distance between the
        positions, yaw excluded, / speed; RotorPy's rule).
    t0 : float
        Start time, seconds (``fixed``: ``times[0]``).
    tf : float or None
        ``optimize``: the end time, seconds; ``None`` leaves the total free.
    min_duration, max_duration : tuple of float or None
        ``optimize``: bounds on each segment's duration, seconds, one per segment.
    k_tau : float or None
        ``optimize``: the weight of the total time, the paper's ``K_tau`` (Eq. 4).
    """

    mode: str
    times: tuple[float, ...] | None = None
    speed: float | None = None
    t0: float = 0.0
    tf: float | None = None
    min_duration: tuple[float, ...] | None = None
    max_duration: tuple[float, ...] | None = None
    k_tau: float | None = None


@dataclass(frozen=True)
class HoopSpec:
    """A hoop to fly through: a disc of ``radius`` m at ``center`` (m, ENU).

    ``normal`` is the disc's axis as given (any non-zero length), or ``None`` to let
    the planner choose it (facing the direction of travel, say).
    """

    center: tuple[float, float, float]
    radius: float
    normal: tuple[float, float, float] | None = None
    name: str | None = None


@dataclass(frozen=True)
class VehicleSpec:
    """A vehicle: a preset name and/or parameters (SI units) that override it.

    ``radius`` (m) is the radius of the vehicle's bounding sphere, subtracted in every
    hoop margin; ``None`` when the mission gives none (margins then use 0).
    """

    preset: str | None = None
    params: MappingProxyType = field(default_factory=lambda: _EMPTY)
    radius: float | None = None


#: The bounds a mission's ``limits`` block may give (the fields of :class:`quadtraj.Limits`).
LIMIT_KEYS = (
    "max_speed",
    "max_acceleration",
    "max_jerk",
    "velocity_box",
    "acceleration_box",
    "jerk_box",
    "max_tilt",
    "thrust_range",
    "max_body_rate",
    "max_yaw_rate",
    "gravity",
    "rotor_thrust",
)


@dataclass(frozen=True)
class LimitsSpec:
    """Limits: a preset name and/or bounds (SI units) that override it."""

    preset: str | None = None
    params: MappingProxyType = field(default_factory=lambda: _EMPTY)


@dataclass(frozen=True)
class ControllerSpec:
    """A controller: its type (``pd`` or ``geometric``), gains and options."""

    type: str
    gains: MappingProxyType = field(default_factory=lambda: _EMPTY)
    options: MappingProxyType = field(default_factory=lambda: _EMPTY)


@dataclass(frozen=True)
class SimulationSpec:
    """Simulation settings; ``None`` leaves the simulator's default.

    Attributes
    ----------
    control_rate_hz : float or None
        Controller update rate, Hz.
    integration_step : float or None
        Integration step, seconds (the mission key ``integration_step``; the older key
        ``integrator_step`` is deprecated).
    duration : float or None
        Simulated time, seconds (default: the trajectory's duration).
    outside : {"hold", "raise"} or None
        What the reference does after its end (the mission key ``outside``; the older
        key ``after_end`` is deprecated); the simulator's ``after_end``.
    initial_offset : tuple of 3 float or None
        Initial position error, m (ENU).
    seed : int or None
        The seed of ``quadtraj simulate --monte-carlo`` when ``--seed`` is not given
        (0 .. 2**63 - 1).
    """

    control_rate_hz: float | None = None
    integration_step: float | None = None
    duration: float | None = None
    outside: str | None = None
    initial_offset: tuple[float, float, float] | None = None
    seed: int | None = None

    @property
    def integrator_step(self) -> float | None:
        """Deprecated name of :attr:`integration_step` (it warns)."""
        _renamed_attribute("integrator_step", "integration_step")
        return self.integration_step

    @property
    def after_end(self) -> str | None:
        """Deprecated name of :attr:`outside` (it warns)."""
        _renamed_attribute("after_end", "outside")
        return self.outside


def _renamed_attribute(old: str, new: str) -> None:
    warnings.warn(
        f"SimulationSpec.{old} is deprecated; read SimulationSpec.{new}",
        DeprecationWarning,
        stacklevel=3,
    )


@dataclass(frozen=True)
class Mission:
    """A parsed, validated mission (see the module notes for the file format).

    Build it with :func:`load_mission` or :func:`mission_from_dict`, which validate;
    the constructor itself checks nothing.

    Attributes
    ----------
    waypoints : tuple of tuples
        ``n`` rows of D = 3 (x, y, z; m) or 4 (and yaw; rad) numbers.
    order : int
        The minimised derivative r (3 jerk, 4 snap).
    timing : TimingSpec
    start, end : "rest", "free" or mapping {derivative order: D-vector}
    derivatives : mapping {node: {derivative order: D-vector}}
    hoops : tuple of HoopSpec
    vehicle, controller, simulation, limits : spec or None
    yaw_policy : {"shortest", "as_given"}
        How the planner treats the waypoint yaws (see :func:`quadtraj.unwrap_yaw`);
        the waypoints themselves are kept as written.
    name, description : str or None
    source : str or None
        Where the mission came from (not compared).
    """

    waypoints: tuple[tuple[float, ...], ...]
    order: int = 4
    timing: TimingSpec = TimingSpec("heuristic", speed=1.0)
    start: str | MappingProxyType = "rest"
    end: str | MappingProxyType = "rest"
    derivatives: MappingProxyType = field(default_factory=lambda: _EMPTY)
    hoops: tuple[HoopSpec, ...] = ()
    vehicle: VehicleSpec | None = None
    controller: ControllerSpec | None = None
    simulation: SimulationSpec | None = None
    yaw_policy: str = "shortest"
    name: str | None = None
    description: str | None = None
    source: str | None = field(default=None, compare=False)
    limits: LimitsSpec | None = None

    @property
    def dimension(self) -> int:
        """Axes per waypoint: 3 (x, y, z) or 4 (with yaw)."""
        return len(self.waypoints[0])

    @property
    def has_yaw(self) -> bool:
        """Whether the waypoints carry yaw."""
        return self.dimension == 4

    @property
    def waypoint_array(self) -> np.ndarray:
        """The waypoints, shape (n, D)."""
        return np.array(self.waypoints, dtype=float)

    @property
    def positions(self) -> np.ndarray:
        """The waypoint positions, shape (n, 3), metres."""
        return self.waypoint_array[:, :3]

    @property
    def order_name(self) -> str:
        """``"jerk"``, ``"snap"`` or the order as text."""
        return ORDER_WORDS.get(self.order, str(self.order))

    def plan_arguments(self) -> dict:
        """Keyword arguments of :func:`quadtraj.plan` for a mission with fixed times.

        Raises
        ------
        MissionError
            When the timing is not ``fixed`` (allocate the times first).
        """
        if self.timing.mode != "fixed":
            raise MissionError(
                f"{self.source or '<mission>'}: timing: the mission's times come from the "
                f"{describe(self.timing.mode)} timing; allocate them before planning"
            )
        return {
            "waypoints": self.waypoint_array,
            "times": np.array(self.timing.times),
            "order": self.order,
            "start": thaw(self.start),
            "end": thaw(self.end),
            "derivatives": thaw(self.derivatives) or None,
        }

    def allocation_arguments(self) -> dict:
        """Keyword arguments of :func:`quadtraj.planning.allocation.allocate_times`.

        For a mission with ``optimize`` timing: ``K_tau`` becomes ``time_weight``,
        ``tf - t0`` the ``total_duration`` (None when free), ``t0`` the ``start_time``.

        Raises
        ------
        MissionError
            When the timing is not ``optimize``.
        """
        t = self.timing
        if t.mode != "optimize":
            raise MissionError(
                f"{self.source or '<mission>'}: timing: mode is {describe(t.mode)}, not 'optimize'"
            )
        return {
            "waypoints": self.waypoint_array,
            "order": self.order,
            "time_weight": t.k_tau,
            "min_duration": None if t.min_duration is None else np.array(t.min_duration),
            "max_duration": None if t.max_duration is None else np.array(t.max_duration),
            "total_duration": None if t.tf is None else t.tf - t.t0,
            "start_time": t.t0,
            "start": thaw(self.start),
            "end": thaw(self.end),
            "derivatives": thaw(self.derivatives) or None,
        }
