"""Mission files: what to fly, how to time it, what to fly it with.

A mission is YAML (or the same structure in JSON)::

    name: paper_nodes_0231
    waypoints:                 # rows [x, y, z] or [x, y, z, yaw] (m, rad), or
      - [0, 0, 0, 0]           #   {position: [x, y, z], yaw:, time:, velocity:, ...},
      - [2, 2, 2, 2]           #   or columns {x: [...], y: [...], z: [...], yaw: [...]}
    times: [0, 1, 3, 5]        # s; or `time:` per waypoint, or timing.times
    order: snap                # jerk | snap | an integer 1..8 (the minimised derivative)
    yaw_policy: shortest       # shortest (default): each yaw step taken the short way
                               #   round (2 pi added as needed); as_given: as written
    start: rest                # rest | free | {velocity: [...], acceleration: [...]}
    end: rest
    derivatives:               # interior nodes: {node: {derivative: vector}}
      2: {velocity: [0, 1, 0, 0]}
    timing:                    # instead of times: one of
      mode: optimize           #   fixed (times), heuristic (speed m/s, t0),
      t0: 0                    #   optimize (t0, tf, bounds [min, max] s per segment
      tf: 6                    #   or lists, k_tau)
      bounds: [1, 3]
      k_tau: 1
    hoops:
      - {center: [1, 1, 0], normal: [1, 1, 0], radius: 0.5}
    vehicle: paper             # a preset name, or {preset: paper, radius: 0.1, mass: 0.2, ...}
    controller:                # pd | geometric, or with gains and options
      type: pd
      gains: {kp_position: [4.5, 4.5, 4.5], ...}
    simulation: {control_rate_hz: 500, duration: 6, outside: hold}
    limits:                    # a preset name (paper | crazyflie), or
      preset: crazyflie        #   a preset and/or bounds (SI units, see quadtraj.Limits):
      max_speed: 2.0           #   max_speed, max_acceleration, max_jerk, velocity_box,
      max_tilt: 0.5            #   acceleration_box, jerk_box, max_tilt (rad), thrust_range
                               #   (m/s^2), max_body_rate, max_yaw_rate (rad/s), gravity,
                               #   rotor_thrust (true: each rotor within the vehicle's range)

Derivatives are named ``velocity``, ``acceleration``, ``jerk`` or given by their order
``1 .. r-1`` (the higher ones are set by optimality); their vectors have one number per
axis (yaw included). ``derivatives`` holds interior nodes only; the first and last
waypoints' derivatives go in ``start`` and ``end``, whose mappings fix the named orders,
free those set to ``free`` and keep the others at zero (as :func:`quadtraj.plan`).
Unknown keys are errors (a typo is never ignored) and every error names the file
and the key path: ``mission.yaml: waypoints[3]: expected 3 or 4 numbers, got 2``.

The Crazyflie tools' waypoint CSVs load too (see :func:`mission_from_waypoint_csv`):
``x,y,z`` rows without a header (uav_trajectories' ``waypoints1.csv``; timed by the
distance heuristic at 1 m/s, the default ``v_max`` of its genTrajectory) and
``t,x,y,z,yaw`` with a header (``timed_waypoints_helix_yaw.csv``; fixed times).

The records (:mod:`quadtraj.io.mission_spec`) hold validated plain values; the
planner, the time allocation, the vehicle presets and the controllers interpret them
(names and gains are checked there: :mod:`quadtraj.missions`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import yaml

from .._checks import describe, renamed_keyword
from ..errors import InvalidInputError
from ..planning.problem import parse_order
from .files import atomic_write, load_json, load_yaml, read_text
from .mission_parse import Parser, order_value
from .mission_spec import HoopSpec, Mission, MissionError, SimulationSpec, TimingSpec, freeze, thaw

__all__ = ["dump_mission", "load_mission", "mission_from_dict"]

#: The derivatives a written mission names in words (numbers from the one order table).
_DERIVATIVE_NAMES = {parse_order(w): w for w in ("velocity", "acceleration", "jerk", "snap")}


# ---------------------------------------------------------------------- building
# The top-level keys of a mission file.
_TOP_KEYS = (
    "version",
    "name",
    "description",
    "waypoints",
    "times",
    "order",
    "start",
    "end",
    "derivatives",
    "timing",
    "hoops",
    "vehicle",
    "controller",
    "simulation",
    "limits",
    "yaw_policy",
)


def _node_derivatives(p: Parser, value, row_derivs: dict, n: int, dim: int, order: int) -> dict:
    """The ``derivatives`` section merged with those given on the waypoints (never both)."""
    derivs = p.node_derivatives(value, n, dim, order)
    for node, ks in row_derivs.items():
        for k in ks:
            if k in derivs.get(node, {}):
                p.fail(f"derivatives.{node}", f"derivative {k} also given in waypoints[{node}]")
        derivs.setdefault(node, {}).update(ks)
    return derivs


def mission_from_dict(data: object, *, source: str = "<mission>") -> Mission:
    """Validate a mission's plain structure (parsed YAML or JSON) into a :class:`Mission`.

    Parameters
    ----------
    data : mapping
        The mission's keys and values, as a YAML or JSON parser returns them.
    source : str, optional
        Names the mission in error messages (a file name).

    Returns
    -------
    Mission

    Raises
    ------
    MissionError
        With ``source`` and the key path in the message.
    """
    p = Parser(source, MissionError)
    root = p.mapping(data, "", required=("waypoints",), allowed=_TOP_KEYS)
    if root.get("version", 1) != 1:
        p.fail("version", f"this quadtraj reads mission version 1; got {describe(root['version'])}")
    order = order_value(p, root.get("order", "snap"))
    rows, row_times, row_derivs = p.waypoints(root["waypoints"], order)
    n, dim = len(rows), len(rows[0])
    derivs = _node_derivatives(p, root.get("derivatives"), row_derivs, n, dim, order)
    timing = p.timing(root.get("timing"), root.get("times"), row_times, rows)
    return Mission(
        waypoints=tuple(tuple(r) for r in rows),
        order=order,
        timing=timing,
        start=p.end_condition(root.get("start", "rest"), "start", dim, order),
        end=p.end_condition(root.get("end", "rest"), "end", dim, order),
        derivatives=freeze(derivs),
        hoops=p.hoops(root.get("hoops")),
        vehicle=p.vehicle(root.get("vehicle")),
        controller=p.controller(root.get("controller")),
        simulation=p.simulation(root.get("simulation")),
        yaw_policy=p.choice(
            root.get("yaw_policy", "shortest"), "yaw_policy", ("shortest", "as_given")
        ),
        name=p.text(root.get("name"), "name"),
        description=p.text(root.get("description"), "description"),
        source=source,
        limits=p.limits(root.get("limits")),
    )


def mission_from_waypoint_csv(text: str, *, source: str = "<csv>", speed: float = 1.0) -> Mission:
    """A minimum-snap mission from a Crazyflie tools' waypoint CSV.

    Without a header, each row is ``x,y,z`` (m) and the times come from the distance
    heuristic at ``speed`` m/s. With a header, its columns are named from ``t, x, y, z,
    yaw`` (any order; ``x, y, z`` required); ``t`` (s) gives fixed times, ``yaw`` (rad)
    a fourth axis.
    """
    lines = [(i, ln.strip()) for i, ln in enumerate(text.splitlines(), 1) if ln.strip()]
    if not lines:
        raise MissionError(f"{source}: empty waypoint file")
    header = None
    if any(ch.isalpha() for ch in lines[0][1]):
        header = [c.strip().lower() for c in lines[0][1].lstrip("#").split(",")]
        lines = lines[1:]
        bad = [c for c in header if c not in ("t", "x", "y", "z", "yaw")] or [
            c for c in ("x", "y", "z") if c not in header
        ]
        if bad or len(set(header)) != len(header):
            raise MissionError(
                f"{source}: line 1: the header must name columns from t, x, y, z, yaw "
                f"(x, y, z required, each once); got {header}"
            )
    width = len(header) if header else 3
    table = []
    for lineno, line in lines:
        cells = line.split(",")
        if len(cells) != width:
            hint = (
                ""
                if header or len(cells) != 4
                else (" (a header line is needed to tell t,x,y,z from x,y,z,yaw)")
            )
            raise MissionError(
                f"{source}: line {lineno}: expected {width} numbers, got {len(cells)}{hint}"
            )
        try:
            table.append([float(c) for c in cells])
        except ValueError as exc:
            raise MissionError(f"{source}: line {lineno}: not a number: {exc}") from exc
    if not table:
        raise MissionError(f"{source}: the header has no waypoint rows after it")
    cols = dict(zip(header or ["x", "y", "z"], np.array(table).T, strict=True))
    axes = ["x", "y", "z"] + (["yaw"] if "yaw" in cols else [])
    data: dict = {"waypoints": np.column_stack([cols[a] for a in axes]).tolist()}
    if "t" in cols:
        data["times"] = cols["t"].tolist()
    else:
        data["timing"] = {"mode": "heuristic", "speed": speed}
    return mission_from_dict(data, source=source)


def load_mission(path) -> Mission:
    """Read a mission file: YAML (``.yaml``/``.yml``), JSON (``.json``) or a waypoint CSV.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its suffix picks the reader (any suffix but ``.json`` and ``.csv`` is
        read as YAML).

    Returns
    -------
    Mission
        The validated mission; every error names the file and the key.
    """
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike):
        raise MissionError(f"`path` must be a str or os.PathLike; got {type(path).__name__}")
    p = Path(path)
    text = read_text(p, "mission")
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return mission_from_waypoint_csv(text, source=str(path))
    if suffix == ".json":
        data = load_json(text, str(path), MissionError)
    else:
        data = load_yaml(text, str(path), MissionError)
    return mission_from_dict(data, source=str(path))


# ---------------------------------------------------------------------- writing
def _derivative_dict(spec) -> dict:
    return {
        _DERIVATIVE_NAMES.get(k, k): v if isinstance(v, str) else list(v) for k, v in spec.items()
    }


def _drop_none(d: dict) -> dict:
    return {k: v for k, v in d.items() if v is not None}


def mission_to_dict(mission: Mission) -> dict:
    """The canonical plain structure of a mission (what :func:`dump_mission` writes)."""
    out: dict = _drop_none({"version": 1, "name": mission.name, "description": mission.description})
    out["waypoints"] = [list(r) for r in mission.waypoints]
    out["order"] = mission.order_name if mission.order in (3, 4) else mission.order
    out["timing"] = _timing_dict(mission.timing)
    out["yaw_policy"] = mission.yaw_policy
    for key in ("start", "end"):
        v = getattr(mission, key)
        out[key] = v if isinstance(v, str) else _derivative_dict(v)
    if mission.derivatives:
        out["derivatives"] = {n: _derivative_dict(d) for n, d in mission.derivatives.items()}
    if mission.hoops:
        out["hoops"] = [_hoop_dict(h) for h in mission.hoops]
    if mission.vehicle is not None:
        out["vehicle"] = _drop_none(
            {
                "preset": mission.vehicle.preset,
                "radius": mission.vehicle.radius,
                **thaw(mission.vehicle.params),
            }
        )
    if mission.controller is not None:
        c = mission.controller
        out["controller"] = {"type": c.type, "gains": thaw(c.gains), "options": thaw(c.options)}
    if mission.simulation is not None:
        out["simulation"] = _simulation_dict(mission.simulation)
    if mission.limits is not None:
        out["limits"] = _drop_none({"preset": mission.limits.preset, **thaw(mission.limits.params)})
    return out


def _timing_dict(t: TimingSpec) -> dict:
    """The ``timing`` section (``t0`` left out in mode fixed: the times hold it)."""
    timing = _drop_none(
        {
            "mode": t.mode,
            "times": t.times and list(t.times),
            "speed": t.speed,
            "t0": t.t0,
            "tf": t.tf,
            "k_tau": t.k_tau,
            "min_duration": t.min_duration and list(t.min_duration),
            "max_duration": t.max_duration and list(t.max_duration),
        }
    )
    if t.mode == "fixed":
        timing.pop("t0")
    return timing


def _hoop_dict(h: HoopSpec) -> dict:
    """One entry of the ``hoops`` list."""
    return _drop_none(
        {
            "name": h.name,
            "center": list(h.center),
            "radius": h.radius,
            "normal": h.normal and list(h.normal),
        }
    )


def _simulation_dict(s: SimulationSpec) -> dict:
    """The ``simulation`` section."""
    return _drop_none(
        {
            "control_rate_hz": s.control_rate_hz,
            "integration_step": s.integration_step,
            "duration": s.duration,
            "outside": s.outside,
            "seed": s.seed,
            "initial_offset": s.initial_offset and list(s.initial_offset),
        }
    )


def dump_mission(
    mission: Mission, path=None, *, format: str | None = None, fmt: str | None = None
) -> str:
    """The mission as YAML (default) or JSON text, written to ``path`` when given.

    Reading the text back gives an equal :class:`Mission`.

    Parameters
    ----------
    mission : Mission
        The mission to write.
    path : path, optional
        Where to write it (atomically); the text is returned either way.
    format : {"yaml", "json"}, optional
        The format; default from the suffix of ``path`` (``.json`` gives JSON), else YAML.
    fmt : {"yaml", "json"}, optional
        The deprecated name of ``format`` (it warns).

    Returns
    -------
    str
        The mission's text.
    """
    format = renamed_keyword("dump_mission", "fmt", "format", fmt, format)
    if format is None:
        format = "json" if path is not None and Path(path).suffix.lower() == ".json" else "yaml"
    if format not in ("yaml", "json"):
        raise InvalidInputError(f"`format` must be 'yaml' or 'json'; got {describe(format)}")
    data = mission_to_dict(mission)
    if format == "json":
        text = json.dumps(data, indent=1) + "\n"
    else:
        text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    if path is not None:
        atomic_write(path, text)
    return text
