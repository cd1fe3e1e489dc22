"""From a mission file's specification to the library's objects.

A :class:`~quadtraj.io.mission_spec.Mission` holds validated plain values; these functions
turn them into a trajectory, hoops, a vehicle, a controller and simulation options:

* ``fixed`` times are planned as given, ``heuristic`` timing takes each segment's
  length over the mission's speed, and ``optimize`` timing runs
  :func:`quadtraj.allocate_times` (the paper's Eq. 4, K_tau = 1 unless given);
* a hoop without a normal faces the trajectory's direction of travel where it passes
  closest to the centre;
* vehicle presets are named in :data:`VEHICLE_PRESETS`;
* the waypoint yaws follow the mission's ``yaw_policy`` (:func:`mission_waypoints`):
  the shortest turn between waypoints by default;
* the vehicle's ``radius`` (m, default 0) is subtracted in every hoop margin
  (:func:`mission_vehicle_radius`).

:func:`check_mission` builds the vehicle and the controller of a mission once, so that
an unknown preset or a misspelt gain is an error in every command, not only in the
ones that fly.
"""

from __future__ import annotations

import dataclasses
import re
import warnings
from typing import Any

import numpy as np

from ._checks import describe
from .control.geometric import GeometricController
from .control.pd import PDController, PDGains
from .errors import InvalidInputError
from .io.mission_spec import Mission, MissionError, TimingSpec
from .planning.allocation import allocate_times
from .planning.hoops import Hoop
from .planning.initial_guess import constant_speed_durations
from .planning.limits import LIMIT_PRESETS, Limits
from .planning.plan import plan
from .planning.yaw import long_yaw_steps, unwrap_yaw
from .polynomial import PiecewisePolynomial
from .vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE, VehicleParams

__all__ = ["PlannedMission", "plan_mission"]

VEHICLE_PRESETS = {"paper": PAPER_VEHICLE, "crazyflie": CRAZYFLIE_2, "crazyflie2": CRAZYFLIE_2}
"""Mission ``vehicle`` names and the parameters they stand for."""

#: K_tau when an ``optimize`` mission gives none (the paper's value).
DEFAULT_TIME_WEIGHT = 1.0


@dataclasses.dataclass(frozen=True)
class PlannedMission:
    """A mission's trajectory and how it was timed.

    Attributes
    ----------
    trajectory : PiecewisePolynomial
        The planned trajectory (x, y, z in metres, world ENU, and yaw in radians when
        the mission has a yaw column).
    times : ndarray, shape (n,)
        The node times, seconds.
    cost : float
        The minimum-derivative cost of the trajectory.
    residual : float
        The solve's residual (see :class:`~quadtraj.PlanResult`).
    timing : str
        How the times were chosen: "fixed", "heuristic at ... m/s" or "optimized (status)".
    waypoints : ndarray, shape (n, D)
        The waypoints planned through: the mission's, the yaw column under its yaw policy.
    """

    trajectory: PiecewisePolynomial
    times: np.ndarray
    cost: float
    residual: float
    timing: str
    waypoints: np.ndarray


def mission_waypoints(mission: Mission) -> np.ndarray:
    """The waypoints the planner flies through, shape (n, D), under the yaw policy.

    ``shortest``: the yaw column through :func:`quadtraj.unwrap_yaw` (same headings,
    each turn at most pi). ``as_given``: as written; a step over pi between
    consecutive waypoints then warns (:class:`UserWarning`), as it spins the long way.
    """
    w = mission.waypoint_array
    if not mission.has_yaw:
        return w
    if mission.yaw_policy == "shortest":
        w[:, 3] = unwrap_yaw(w[:, 3])
        return w
    long = long_yaw_steps(w[:, 3])
    if long.size:
        i = int(long[0])
        warnings.warn(
            f"{mission.source or '<mission>'}: waypoints[{i + 1}]: yaw steps "
            f"{w[i + 1, 3] - w[i, 3]:+.4g} rad from waypoints[{i}] (more than pi, the long "
            f"way round; {long.size} such step(s)); yaw_policy: shortest turns the short way",
            stacklevel=2,
        )
    return w


def plan_mission(mission: Mission) -> PlannedMission:
    """Plan a mission by its timing (fixed, heuristic or optimize), under its yaw policy.

    Parameters
    ----------
    mission : Mission
        A mission, as :func:`~quadtraj.load_mission` returns it.

    Returns
    -------
    PlannedMission
        The trajectory, its node times, cost and residual, and how it was timed.

    Raises
    ------
    InvalidInputError
        A mission the planner refuses (for example durations out of range).
    InfeasibleError
        Timing bounds that cannot be met.
    """
    if mission.has_yaw:
        rows = tuple(tuple(r) for r in mission_waypoints(mission).tolist())
        mission = dataclasses.replace(mission, waypoints=rows, yaw_policy="as_given")
    t = mission.timing
    if t.mode == "optimize":
        args = mission.allocation_arguments()
        if args["time_weight"] is None:  # the paper's K_tau
            args["time_weight"] = DEFAULT_TIME_WEIGHT
        alloc = allocate_times(**args)
        return PlannedMission(
            alloc.trajectory,
            alloc.times,
            alloc.energy,
            alloc.plan.residual,
            f"optimized ({alloc.status})",
            mission.waypoint_array,
        )
    if t.mode == "heuristic":
        durations = constant_speed_durations(mission.positions, t.speed)  # type: ignore[arg-type]  # heuristic: speed given
        times = t.t0 + np.r_[0.0, np.cumsum(durations)]
        mission = dataclasses.replace(mission, timing=TimingSpec("fixed", times=tuple(times)))
    res = plan(**mission.plan_arguments())
    return PlannedMission(
        res.trajectory,
        np.array(mission.timing.times),
        res.cost,
        res.residual,
        "fixed" if t.mode == "fixed" else f"heuristic at {t.speed:g} m/s",
        mission.waypoint_array,
    )


def mission_hoops(mission: Mission, trajectory: PiecewisePolynomial) -> list[Hoop]:
    """The mission's hoops; a missing normal faces the travel at the closest approach."""
    out = []
    grid = np.linspace(trajectory.start_time, trajectory.end_time, 2001)
    path = trajectory(grid)[:, :3]
    speed_scale = float(np.linalg.norm(trajectory(grid, 1)[:, :3], axis=1).max())
    for j, spec in enumerate(mission.hoops):
        normal: np.ndarray | tuple[float, float, float] | None = spec.normal
        if normal is None:
            i = int(np.argmin(np.linalg.norm(path - np.asarray(spec.center), axis=1)))
            normal = trajectory(grid[i], 1)[:3]
            if not np.linalg.norm(normal) > 1e-9 * max(speed_scale, 1e-300):
                raise MissionError(
                    f"{mission.source or '<mission>'}: hoops[{j}]: no `normal` given and the "
                    f"trajectory is at rest where it passes closest (t={float(grid[i]):.6g} s), "
                    "so the direction of travel is undefined; give the hoop a normal"
                )
        out.append(Hoop(np.asarray(spec.center), np.asarray(normal), spec.radius))
    return out


def mission_vehicle(mission: Mission) -> VehicleParams:
    """The mission's vehicle: the paper's by default, a preset, or a preset with overrides.

    Raises
    ------
    MissionError
        For an unknown preset or parameter, naming its key path.
    """
    spec = mission.vehicle
    src = mission.source or "<mission>"
    if spec is None:
        return PAPER_VEHICLE
    params = {
        k: np.asarray(v, dtype=float) if isinstance(v, tuple) else v for k, v in spec.params.items()
    }
    allowed = {f.name for f in dataclasses.fields(VehicleParams) if f.init} - {"name", "source"}
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise MissionError(
            f"{src}: vehicle.{unknown[0]}: unknown parameter; expected preset, radius or one "
            f"of {', '.join(sorted(allowed))}"
        )
    if spec.preset is None:
        missing = sorted({"mass", "inertia", "rotor_positions", "rotor_force_max"} - set(params))
        if missing:
            raise MissionError(f"{src}: vehicle: no preset, so {missing} must be given")
        return _built(
            lambda: VehicleParams(name=mission.name or "mission vehicle", **params),  # type: ignore[arg-type]
            f"{src}: vehicle",
        )
    if spec.preset not in VEHICLE_PRESETS:
        raise MissionError(
            f"{src}: vehicle.preset: expected one of {', '.join(VEHICLE_PRESETS)}, got {describe(spec.preset)}"
        )
    base = VEHICLE_PRESETS[spec.preset]
    return _built(lambda: base.replace(**params), f"{src}: vehicle") if params else base


def mission_vehicle_radius(mission: Mission) -> float:
    """The vehicle's radius for hoop margins, metres: ``vehicle.radius``, else 0."""
    spec = mission.vehicle
    return 0.0 if spec is None or spec.radius is None else float(spec.radius)


_CONTROLLER_KEYS = {
    "pd": ({f.name for f in dataclasses.fields(PDGains)}, {"tilt_compensation"}),
    "geometric": ({"kp_position", "kd_position", "k_attitude", "k_rate"}, {"feedforward"}),
}


def mission_limits(mission: Mission) -> Limits | None:
    """The mission's limits: a preset of :data:`~quadtraj.planning.limits.LIMIT_PRESETS`
    with the given bounds replacing its own, or the bounds alone; None without a block."""
    spec = mission.limits
    if spec is None:
        return None
    return limits_from_spec(spec, f"{mission.source or '<mission>'}: limits")


def limits_from_spec(spec, where: str, error: type[Exception] = MissionError) -> Limits:
    """The :class:`Limits` of a parsed ``limits`` block; ``where`` prefixes error messages."""
    if spec.preset is not None and spec.preset not in LIMIT_PRESETS:
        raise error(
            f"{where}.preset: expected one of {', '.join(LIMIT_PRESETS)}, got {describe(spec.preset)}"
        )
    base = LIMIT_PRESETS[spec.preset] if spec.preset is not None else Limits(name="mission")
    if not spec.params:
        return base
    name = f"{base.name} (adjusted)" if spec.preset is not None else base.name
    try:
        return base.replace(name=name, **dict(spec.params))
    except InvalidInputError as exc:
        raise error(f"{where}: {exc}") from None


def mission_controller(mission: Mission, kind: str | None):
    """The controller: ``kind`` or the mission's type; the mission's gains when it matches.

    Raises
    ------
    MissionError
        For an unknown gain or option, or a bad value, naming its key path
        (``controller.gains.kp_postion: unknown gain; expected one of ...``).
    """
    spec = mission.controller
    kind = kind or (spec.type if spec is not None else "pd")
    use = spec is not None and spec.type == kind
    gains = dict(spec.gains) if use else {}  # type: ignore[union-attr]  # use: spec is set
    options = dict(spec.options) if use else {}  # type: ignore[union-attr]
    src = mission.source or "<mission>"
    gain_names, option_names = _CONTROLLER_KEYS[kind]
    for section, given, names in (("gains", gains, gain_names), ("options", options, option_names)):
        unknown = sorted(set(given) - names)
        if unknown:
            raise MissionError(
                f"{src}: controller.{section}.{unknown[0]}: unknown "
                f"{section[:-1]} of the {kind} controller; expected one of {', '.join(sorted(names))}"
            )
    where = f"{src}: controller"
    keys = {
        **{k: f"controller.gains.{k}" for k in gains},
        **{k: f"controller.options.{k}" for k in options},
    }
    if kind == "pd":
        tilt = options.get("tilt_compensation", False)
        if not isinstance(tilt, bool):  # bool("false") is True: only true/false count
            raise MissionError(
                f"{where}.options.tilt_compensation: expected true or false, got {describe(tilt)}"
            )
        return _built(lambda: PDController(PDGains(**gains), tilt_compensation=tilt), where, keys)
    return _built(lambda: GeometricController(**gains, **options), where, keys)


def _built(make, where: str, keys: dict | None = None):
    """``make()``, its InvalidInputError or TypeError as a MissionError naming ``where``.

    When the message names an argument (```name```) found in ``keys``, the key path
    ``keys[name]`` replaces ``where``'s section.
    """
    try:
        return make()
    except (InvalidInputError, TypeError) as exc:
        text = " ".join(str(exc).split())
        if isinstance(exc, TypeError):
            text = _mission_words(text)
        named = re.search(r"`(\w+)`", text)
        if keys and named and named.group(1) in keys:
            where = f"{where.rsplit(': ', 1)[0]}: {keys[named.group(1)]}"
        raise MissionError(f"{where}: {text}") from None


def _mission_words(message: str) -> str:
    """A TypeError about keyword arguments, in the words of the mission file."""
    return (
        message.replace("__init__() ", "")
        .replace("keyword argument", "key")
        .replace("PDGains.", "gains: ")
        .replace("GeometricController.", "")
    )


def check_mission(mission: Mission) -> Mission:
    """Build the mission's vehicle and controller once; return the mission unchanged.

    Raises
    ------
    MissionError
        For an unknown vehicle preset or parameter, or a controller gain or option that
        is unknown or malformed, naming the key path.
    """
    mission_vehicle(mission)
    if mission.controller is not None:
        mission_controller(mission, None)
    return mission


def mission_simulation_options(mission: Mission, reference, params: VehicleParams) -> dict:
    """:func:`quadtraj.simulate` keywords from the mission's simulation settings."""
    from .vehicle.flatness import flat_to_state

    s = mission.simulation
    if s is None:
        return {}
    out: dict[str, Any] = {
        "duration": s.duration,
        "control_rate": s.control_rate_hz,
        "integration_step": s.integration_step,
        "outside": s.outside,
    }
    if s.initial_offset is not None:  # the flat state at the start, shifted
        flat = reference.sample(np.array([reference.start_time]))
        out["initial_state"] = np.array(flat_to_state(flat, params).state[0], dtype=float)
        out["initial_state"][:3] += np.asarray(s.initial_offset)
    return {k: v for k, v in out.items() if v is not None}
