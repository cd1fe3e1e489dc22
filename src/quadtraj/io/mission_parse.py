"""Validation of a mission's plain structure, with key paths in every error.

Used by :mod:`quadtraj.io.mission_file` (and by the command line for its ``--limits``
files); every method raises the given error class with
``"<source>: <key path>: <what is wrong>"``. It builds the records of
:mod:`quadtraj.io.mission_spec`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from .._checks import describe
from ..planning.problem import MAX_ORDER, parse_order
from .mission_spec import (
    LIMIT_KEYS,
    ControllerSpec,
    HoopSpec,
    LimitsSpec,
    SimulationSpec,
    TimingSpec,
    VehicleSpec,
    freeze,
)
from .mission_values import ValueParser, join_path

__all__: list[str] = []

#: Largest ``simulation.seed`` (and ``--seed``): a non-negative 64-bit signed integer.
SEED_LIMIT = 2**63 - 1
# The names a mission accepts, a subset of the one order table (planning.problem): the
# minimised order in words, and the derivatives fixed at nodes in words.
_ORDERS = {w: parse_order(w) for w in ("jerk", "snap")}
_NAMED_DERIVATIVES = {w: parse_order(w) for w in ("velocity", "acceleration", "jerk", "snap")}
_ROW_KEYS = ("position", "yaw", "time", "derivatives", *_NAMED_DERIVATIVES)
# The old names of two simulation keys, read with a DeprecationWarning: (old, new).
_RENAMED_SIMULATION_KEYS = (("integrator_step", "integration_step"), ("after_end", "outside"))
_SIMULATION_KEYS = (
    "control_rate_hz",
    "integration_step",
    "duration",
    "outside",
    "initial_offset",
    "seed",
    *(old for old, _ in _RENAMED_SIMULATION_KEYS),
)
_TIMING_KEYS = (
    "mode",
    "times",
    "speed",
    "t0",
    "tf",
    "bounds",
    "min_duration",
    "max_duration",
    "k_tau",
)


class Parser(ValueParser):
    """Checks one mission's values, naming ``source`` and the key path on failure.

    Parameters
    ----------
    source : str
        The mission's name (its file), first in every message.
    error : type
        The exception class raised, called with the one-line message.
    """

    # ------------------------------------------------------------ waypoints
    def _row(self, value, path):
        """One waypoint: (coordinates, time or None, raw derivatives)."""
        if isinstance(value, list | tuple):
            if len(value) not in (3, 4):
                self.fail(path, f"expected 3 or 4 numbers, got {len(value)}")
            return list(self.vector(value, path)), None, {}
        row = self.mapping(value, path, required=("position",), allowed=_ROW_KEYS)
        coords = list(self.vector(row["position"], join_path(path, "position"), 3))
        if "yaw" in row:
            coords.append(self.number(row["yaw"], join_path(path, "yaw")))
        time = self.number(row["time"], join_path(path, "time")) if "time" in row else None
        raw = {k: row[k] for k in _NAMED_DERIVATIVES if k in row}
        if "derivatives" in row:
            for k, v in self.mapping(row["derivatives"], join_path(path, "derivatives")).items():
                if k in raw:
                    self.fail(join_path(path, f"derivatives.{k}"), "given twice")
                raw[k] = v
        return coords, time, raw

    def _columns(self, value) -> list:
        cols = self.mapping(
            value, "waypoints", required=("x", "y", "z"), allowed=("x", "y", "z", "yaw")
        )
        names = [a for a in ("x", "y", "z", "yaw") if a in cols]
        data = [self.vector(cols[a], f"waypoints.{a}") for a in names]
        for a, d in zip(names, data, strict=True):
            if len(d) != len(data[0]):
                self.fail(
                    f"waypoints.{a}",
                    f"expected {len(data[0])} numbers like waypoints.x, got {len(d)}",
                )
        return [list(r) for r in zip(*data, strict=True)]

    def waypoints(self, value, order):
        """Rows (n lists of D numbers), times (list or None), derivatives {node: {k: vec}}."""
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, Mapping):
            rows, times, raws = self._columns(value), None, []
        else:
            if not isinstance(value, list):
                self.fail("waypoints", f"expected a list of waypoints, got {describe(value)}")
            parsed = [self._row(v, f"waypoints[{i}]") for i, v in enumerate(value)]
            rows = [p[0] for p in parsed]
            times = [p[1] for p in parsed]
            raws = [p[2] for p in parsed]
            given = [t is not None for t in times]
            if any(given) and not all(given):
                i = given.index(not given[0])
                self.fail(
                    f"waypoints[{i}]",
                    "`time` must be given for every waypoint or none "
                    f"(waypoints[0] {'has' if given[0] else 'has none'})",
                )
            times = times if all(given) and times else None
        if len(rows) < 2:
            self.fail("waypoints", f"expected at least 2 waypoints, got {len(rows)}")
        for i, r in enumerate(rows):
            if len(r) != len(rows[0]):
                self.fail(
                    f"waypoints[{i}]",
                    f"expected {len(rows[0])} numbers like "
                    f"waypoints[0] (yaw on every waypoint or none), got {len(r)}",
                )
        dim = len(rows[0])
        derivs = {}
        for i, raw in enumerate(raws):
            if raw and i in (0, len(rows) - 1):
                self.fail(
                    f"waypoints[{i}]",
                    "give the derivatives of the "
                    f"{'first' if i == 0 else 'last'} waypoint in "
                    f"`{'start' if i == 0 else 'end'}`",
                )
            if raw:
                derivs[i] = self.derivative_map(raw, f"waypoints[{i}]", dim, order)
        return rows, times, derivs

    # ------------------------------------------------------------ derivatives
    def derivative_map(self, value, path, dim, order, *, allow_free=False) -> dict:
        out: dict[int, object] = {}
        what = "numbers (one per axis" + (", yaw included)" if dim == 4 else ")")
        for key, vec in self.mapping(value, path).items():
            where = join_path(path, key)
            k = derivative_order(self, key, where, order)
            if k in out:
                self.fail(where, f"derivative {k} given twice")
            if allow_free and vec == "free":
                out[k] = "free"
            else:
                out[k] = self.vector(vec, where, dim, what=what)
        return dict(sorted(out.items()))

    def node_derivatives(self, value, n, dim, order) -> dict:
        if value is None:
            return {}
        out = {}
        for key, spec in self.mapping(value, "derivatives").items():
            node = self.integer(key, f"derivatives.{key}", low=1, high=n - 2)
            out[node] = self.derivative_map(spec, f"derivatives.{key}", dim, order)
        return dict(sorted(out.items()))

    def end_condition(self, value, path, dim, order):
        if isinstance(value, str):
            return self.choice(value, path, ("rest", "free"))
        return MappingProxyType(self.derivative_map(value, path, dim, order, allow_free=True))

    # ------------------------------------------------------------ sections
    def timing(self, value, times, row_times, rows):
        """The ``timing`` section (or a mode name) with the node times given elsewhere."""
        n = len(rows)
        spec = self._timing_keys(value)
        sources = self._node_time_sources(spec, times, row_times)
        mode = spec.get("mode", "fixed" if sources else None)
        if mode is None:
            self.fail(
                "timing",
                "no node times: give `times`, a `time` per waypoint, or a "
                "`timing` section (mode fixed, heuristic or optimize)",
            )
        mode = self.choice(mode, "timing.mode", ("fixed", "heuristic", "optimize"))
        if mode == "fixed":
            return self._fixed_times(spec, sources, n)
        if sources:
            self.fail(sources[0][0], f"node times are not used by timing mode {describe(mode)}")
        t0 = self.number(spec.get("t0", 0.0), "timing.t0")
        if mode == "heuristic":
            self._only_keys(spec, ("mode", "speed", "t0"), "heuristic")
            speed = self.number(spec.get("speed", 1.0), "timing.speed", positive=True)
            return TimingSpec("heuristic", speed=speed, t0=t0)
        return self._optimize(spec, n, t0)

    def _timing_keys(self, value) -> dict:
        """The ``timing`` mapping (a mode name alone stands for ``{mode: name}``)."""
        if isinstance(value, str):
            value = {"mode": value}
        if value is None:
            return {}
        return self.mapping(value, "timing", allowed=_TIMING_KEYS)

    def _node_time_sources(self, spec, times, row_times) -> list:
        """The places that give node times, as ``(key path, times)``: at most one."""
        candidates = (
            ("times", times),
            ("waypoints[*].time", row_times),
            ("timing.times", spec.get("times")),
        )
        sources = [(name, t) for name, t in candidates if t is not None]
        if len(sources) > 1:
            self.fail(sources[1][0], f"node times given twice (also in {sources[0][0]})")
        return sources

    def _only_keys(self, spec, used, mode: str) -> None:
        """Fail on the first key of ``spec`` that timing ``mode`` does not use."""
        extra = [k for k in spec if k not in used]
        if extra:
            self.fail(f"timing.{extra[0]}", f"not used by mode {mode}")

    def _fixed_times(self, spec, sources, n: int) -> TimingSpec:
        """Timing mode fixed: the one source's ``n`` strictly increasing node times."""
        if not sources:
            self.fail("timing.times", "missing (mode is fixed)")
        self._only_keys(spec, ("mode", "times"), "fixed")
        where, given = sources[0]
        t = self.vector(given, where, n, what="times (one per waypoint)")
        steps = np.diff(t)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0)) + 1
            self.fail(
                f"{where}[{i}]",
                f"times must be strictly increasing; {describe(t[i])} <= {describe(t[i - 1])}",
            )
        return TimingSpec("fixed", times=t, t0=t[0])

    def _per_segment(self, value, path, m):
        if isinstance(value, list):
            return self.vector(value, path, m, what="durations (one per segment)")
        return (self.number(value, path),) * m

    def _optimize(self, spec, n, t0):

        if "speed" in spec:
            self.fail("timing.speed", "not used by mode optimize")
        m = n - 1
        lo = hi = None
        if "bounds" in spec:
            if "min_duration" in spec or "max_duration" in spec:
                self.fail("timing.bounds", "give bounds or min_duration/max_duration, not both")
            b = self.vector(spec["bounds"], "timing.bounds", 2, what="numbers [min, max] (s)")
            lo, hi = (b[0],) * m, (b[1],) * m
        else:
            if "min_duration" in spec:
                lo = self._per_segment(spec["min_duration"], "timing.min_duration", m)
            if "max_duration" in spec:
                hi = self._per_segment(spec["max_duration"], "timing.max_duration", m)
        where = "timing.bounds" if "bounds" in spec else "timing.min_duration"
        if lo is not None and min(lo) <= 0:
            self.fail(where, f"segment durations must be positive; got minimum {describe(min(lo))}")
        if lo is not None and hi is not None:
            for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
                if a > b:
                    self.fail(
                        where,
                        f"segment {i}: minimum {describe(a)} s exceeds maximum {describe(b)} s",
                    )
        tf = None
        if spec.get("tf") is not None:
            tf = self.number(spec["tf"], "timing.tf")
            total = tf - t0
            if total <= 0:
                self.fail("timing.tf", f"must exceed t0={describe(t0)}; got {describe(tf)}")
            if lo is not None and sum(lo) > total * (1 + 1e-12):
                self.fail(
                    where,
                    f"the minima add up to {describe(sum(lo))} s, more than tf - t0 = {describe(total)} s",
                )
            if hi is not None and sum(hi) < total * (1 - 1e-12):
                self.fail(
                    where,
                    f"the maxima add up to {describe(sum(hi))} s, less than tf - t0 = {describe(total)} s",
                )
        k_tau = self.number(spec.get("k_tau", 1.0), "timing.k_tau", nonnegative=True)
        return TimingSpec("optimize", t0=t0, tf=tf, min_duration=lo, max_duration=hi, k_tau=k_tau)

    def hoops(self, value):

        if value is None:
            return ()
        if not isinstance(value, list):
            self.fail("hoops", f"expected a list of hoops, got {describe(value)}")
        out = []
        for i, h in enumerate(value):
            path = f"hoops[{i}]"
            d = self.mapping(
                h,
                path,
                required=("center", "radius"),
                allowed=("center", "radius", "normal", "name"),
            )
            normal = None
            if d.get("normal") is not None:
                normal = self.vector(d["normal"], f"{path}.normal", 3)
                if not np.linalg.norm(normal) > 0:
                    self.fail(f"{path}.normal", f"must be non-zero; got {list(normal)}")
            out.append(
                HoopSpec(
                    center=self.vector(d["center"], f"{path}.center", 3),
                    radius=self.number(d["radius"], f"{path}.radius", positive=True),
                    normal=normal,
                    name=self.text(d.get("name"), f"{path}.name"),
                )
            )
        return tuple(out)

    def vehicle(self, value):

        if value is None:
            return None
        if isinstance(value, str):
            return VehicleSpec(preset=value)
        d = self.mapping(value, "vehicle")
        preset = self.text(d.pop("preset", None), "vehicle.preset")
        radius = d.pop("radius", None)
        if radius is not None:
            radius = self.number(radius, "vehicle.radius", nonnegative=True)
        return VehicleSpec(
            preset=preset, params=freeze(self.named_values(d, "vehicle")), radius=radius
        )

    def limits(self, value):

        if value is None:
            return None
        if isinstance(value, str):
            return LimitsSpec(preset=value)
        d = self.mapping(value, "limits", allowed=("preset", *LIMIT_KEYS))
        preset = self.text(d.pop("preset", None), "limits.preset")
        rotors = d.pop("rotor_thrust", None)
        params = self.named_values(d, "limits")
        if rotors is not None:
            if not isinstance(rotors, bool):
                self.fail("limits.rotor_thrust", f"expected true or false, got {describe(rotors)}")
            params["rotor_thrust"] = rotors
        return LimitsSpec(preset=preset, params=freeze(params))

    def controller(self, value):

        if value is None:
            return None
        if isinstance(value, str):
            value = {"type": value}
        d = self.mapping(
            value, "controller", required=("type",), allowed=("type", "gains", "options")
        )
        return ControllerSpec(
            type=self.choice(d["type"], "controller.type", ("pd", "geometric")),
            gains=freeze(self.named_values(d.get("gains") or {}, "controller.gains")),
            options=freeze(
                self.named_values(d.get("options") or {}, "controller.options", allow_text=True)
            ),
        )

    def simulation(self, value):
        """The ``simulation`` section; the deprecated keys are read under their new names."""
        if value is None:
            return None
        d = self.mapping(value, "simulation", allowed=_SIMULATION_KEYS)
        path = {k: f"simulation.{k}" for k in _SIMULATION_KEYS}  # the key as written
        for old, new in _RENAMED_SIMULATION_KEYS:
            if old in d:
                if new in d:
                    self.fail(f"simulation.{old}", f"given with simulation.{new} (its new name)")
                warnings.warn(
                    f"{self.source}: simulation.{old} is deprecated; write simulation.{new}",
                    DeprecationWarning,
                    stacklevel=2,
                )
                d[new], path[new] = d.pop(old), path[old]

        def pos(key):
            v = d.get(key)
            return None if v is None else self.number(v, path[key], positive=True)

        offset = d.get("initial_offset")
        seed = d.get("seed")
        return SimulationSpec(
            control_rate_hz=pos("control_rate_hz"),
            integration_step=pos("integration_step"),
            duration=pos("duration"),
            outside=None
            if d.get("outside") is None
            else self.choice(d["outside"], path["outside"], ("hold", "raise")),
            initial_offset=None
            if offset is None
            else self.vector(offset, "simulation.initial_offset", 3),
            seed=None
            if seed is None
            else self.integer(seed, "simulation.seed", low=0, high=SEED_LIMIT),
        )


def order_value(parser: Parser, value) -> int:
    """The minimised derivative from ``jerk``/``snap``/an integer 1..MAX_ORDER (8)."""
    if isinstance(value, str):
        return _ORDERS.get(value) or parser.fail(
            "order", f"expected jerk, snap or an integer 1..{MAX_ORDER}, got {describe(value)}"
        )
    return parser.integer(value, "order", low=1, high=MAX_ORDER)


def derivative_order(parser: Parser, key, path: str, order: int) -> int:
    """A derivative's order from its name (velocity, ...) or number, 1 .. order - 1.

    Derivatives ``order .. 2*order - 2`` are set by optimality and cannot be fixed.
    """
    if isinstance(key, str) and key in _NAMED_DERIVATIVES:
        k = _NAMED_DERIVATIVES[key]
    elif isinstance(key, int) or (isinstance(key, str) and key.isdigit()):
        k = int(key)
    else:
        return parser.fail(
            path, "expected velocity, acceleration, jerk, snap or a derivative order (1, 2, ...)"
        )
    if not 1 <= k <= order - 1:
        parser.fail(
            path,
            f"derivative {k} is out of range 1..{order - 1} for order {order} "
            "(higher ones are set by optimality)",
        )
    return k
