"""The command line's limits: ``quadtraj check``, ``plan --limits/--scale-to-limits/--min-time``
and the export guard.

Private to :mod:`quadtraj.cli`, which owns the parser and the printing: the functions
here build the summaries (plain dicts for ``--json``) and their text lines, and return
exit codes. Which limits apply (:func:`limits_for`):

1. ``--limits PRESET|FILE`` when given (a preset of
   :data:`~quadtraj.planning.limits.LIMIT_PRESETS`, or a YAML/JSON file holding a
   mission-style ``limits`` block, at its top level or under a ``limits:`` key);
2. for a mission, its ``limits:`` block, else the limits derived from its vehicle's
   rotors (:meth:`quadtraj.Limits.from_vehicle`);
3. for a trajectory file exported to a Crazyflie format, the Crazyflie 2.x preset;
4. otherwise none (``check`` then asks for ``--limits``; ``export`` says it checked
   nothing).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError, QuadtrajError
from ..io.files import read_text
from ..io.mission_parse import Parser
from ..io.mission_spec import thaw
from ..missions import (
    VEHICLE_PRESETS,
    PlannedMission,
    limits_from_spec,
    mission_limits,
    mission_vehicle,
)
from ..planning.limit_check import LimitsReport, check_limits
from ..planning.limits import LIMIT_PRESETS, Limits
from ..polynomial import PiecewisePolynomial
from .files import LoadedTrajectory, load_any_trajectory, parse_document

#: Formats flown by a Crazyflie: a trajectory file exported to one is checked against
#: the Crazyflie 2.x limits unless ``--limits`` says otherwise.
CRAZYFLIE_FORMATS = ("crazyflie-csv", "poly4d", "crazyflie-compressed")

EXIT_OK, EXIT_CHECK_FAILED = 0, 1


class LimitsRefused(QuadtrajError):
    """An export refused because the trajectory violates the vehicle's limits."""


# ---------------------------------------------------------------------- which limits
def limits_flag(value: str | None) -> Limits | None:
    """The limits named by ``--limits``: a preset name or a limits file; None when absent."""
    if value is None:
        return None
    if value in LIMIT_PRESETS:
        return LIMIT_PRESETS[value]
    path = Path(value)
    if not path.is_file():
        raise InvalidInputError(
            f"--limits: {describe(value)} is neither a preset ({', '.join(LIMIT_PRESETS)}) nor a file"
        )
    if path.suffix.lower() not in (".yaml", ".yml", ".json"):
        raise InvalidInputError(f"--limits: {describe(value)} must be a .yaml, .yml or .json file")
    data = parse_document(read_text(path, "limits"), path)
    if isinstance(data, dict) and "limits" in data:
        data = data["limits"]
    spec = Parser(f"--limits {value}", InvalidInputError).limits(data)
    if spec is None:
        raise InvalidInputError(f"--limits {value}: the file holds no limits")
    return limits_from_spec(spec, f"--limits {value}: limits", InvalidInputError)


def _vehicle_of(loaded: LoadedTrajectory, limits: Limits, fmt: str | None):
    """The vehicle whose rotors ``rotor_thrust`` checks: the mission's, else the preset's."""
    if loaded.mission is not None:
        return mission_vehicle(loaded.mission)
    for name, preset in LIMIT_PRESETS.items():
        if limits.name.startswith(preset.name):  # a preset, possibly adjusted
            return VEHICLE_PRESETS[name]
    if fmt in CRAZYFLIE_FORMATS:
        return VEHICLE_PRESETS["crazyflie"]
    raise InvalidInputError(
        "limits.rotor_thrust: no vehicle is known for a trajectory file; give a limits file "
        "with a preset (paper, crazyflie) or check the mission itself"
    )


def check_for(loaded: LoadedTrajectory, limits: Limits, fmt: str | None = None) -> LimitsReport:
    """``check_limits`` of the loaded trajectory (with the vehicle when rotors are checked)."""
    if not limits.rotor_thrust:
        return check_limits(loaded.trajectory, limits)
    return check_limits(loaded.trajectory, limits, _vehicle_of(loaded, limits, fmt))


def limits_for(loaded: LoadedTrajectory, flag: Limits | None, fmt: str | None = None):
    """``(limits, where they come from)``, or ``(None, reason)`` (see the module notes)."""
    if flag is not None:
        return flag, "--limits"
    if loaded.mission is not None:
        block = mission_limits(loaded.mission)
        if block is not None:
            return block, "the mission's limits block"
        vehicle = mission_vehicle(loaded.mission)
        return Limits.from_vehicle(vehicle), "the rotors of the mission's vehicle"
    if fmt in CRAZYFLIE_FORMATS:
        return LIMIT_PRESETS["crazyflie"], f"the Crazyflie preset (format {fmt})"
    return None, "no vehicle is known for a trajectory file; give --limits PRESET|FILE"


# ---------------------------------------------------------------------- summaries
def limits_summary(
    traj: PiecewisePolynomial, limits: Limits, report: LimitsReport | None = None
) -> dict:
    """``check_limits`` of ``traj`` as plain data (the ``--json`` form)."""
    report = check_limits(traj, limits) if report is None else report
    checks = {
        name: {
            "peak": c.peak,
            "time_s": c.peak_time,
            "limit": c.limit,
            "unit": c.unit,
            "margin": c.margin,
            "ok": c.ok,
            "violations_s": c.violations.tolist(),
        }
        for name, c in report.checks.items()
    }
    for name, c in report.checks.items():
        if c.lower_limit == c.lower_limit:  # two-sided: the trough and the lower bound too
            checks[name].update(
                trough=c.trough, trough_time_s=c.trough_time, lower_limit=c.lower_limit
            )
    return {
        "name": limits.name,
        "ok": report.ok,
        "violated": list(report.violated),
        "checks": checks,
    }


def _spans(intervals: list, most: int = 3) -> str:
    if not intervals:
        return "-"
    text = ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in intervals[:most])
    more = len(intervals) - most
    return text + (f" and {more} more" if more > 0 else "")


def limits_lines(s: dict, *, table: bool = False) -> list[str]:
    """Text lines of a :func:`limits_summary`: a short list, or the ``check`` table."""
    label = f"{s['name']}: " if s["name"] else ""
    state = "all met" if s["ok"] else "VIOLATED: " + ", ".join(s["violated"])
    lines = [f"limits        {label}{state}"]
    if table:
        lines.append(
            f"  {'limit':<17}{'peak':>11} {'at (s)':>9} {'bound':>11} {'margin':>11}"
            f"  {'unit':<6} violated on (s)"
        )
    for name, c in s["checks"].items():
        unit = c["unit"] or "x box"
        if table:
            lines.append(
                f"  {name:<17}{c['peak']:>11.5g} {c['time_s']:>9.4f} {c['limit']:>11.5g} "
                f"{c['margin']:>11.4g}  {unit:<6} {_spans(c['violations_s'])}"
            )
            if "lower_limit" in c:
                lines.append(
                    f"  {'  (lowest)':<17}{c['trough']:>11.5g} {c['trough_time_s']:>9.4f} "
                    f"{c['lower_limit']:>11.5g} {c['trough'] - c['lower_limit']:>11.4g}  "
                    f"{unit:<6} (lower bound)"
                )
            continue
        text = (
            f"  {name:<16} peak {c['peak']:.4g} {unit} at {c['time_s']:.3f} s, "
            f"limit {c['limit']:.4g} {unit}, margin {c['margin']:.3g}"
        )
        if "lower_limit" in c:
            text += f", low {c['trough']:.4g} (>= {c['lower_limit']:.4g})"
        if c["violations_s"]:
            text += f"; violated on {_spans(c['violations_s'])} s"
        lines.append(text)
    return lines


# ---------------------------------------------------------------------- check
def cmd_check(args, out) -> int:
    """``quadtraj check``: the limits table; exit 1 on a violation."""
    flag = limits_flag(args.limits)
    loaded = load_any_trajectory(Path(args.input), args)
    limits, source = limits_for(loaded, flag)
    if limits is None:
        raise InvalidInputError(f"check {args.input}: {source}")
    summary = {
        "input": str(args.input),
        "input_kind": loaded.kind,
        "limits_from": source,
        "pieces": loaded.trajectory.num_segments,
        "duration_s": loaded.trajectory.duration,
        "limits": limits_summary(loaded.trajectory, limits, check_for(loaded, limits)),
    }
    traj = loaded.trajectory
    lines = [
        f"{args.input} ({loaded.kind}, {traj.num_segments} segments, {traj.duration:.4f} s), "
        f"limits from {source}",
        *limits_lines(summary["limits"], table=True),
    ]
    out.emit(summary, lines)
    return EXIT_OK if summary["limits"]["ok"] else EXIT_CHECK_FAILED


# ---------------------------------------------------------------------- export guard
def guard_export(loaded: LoadedTrajectory, flag: Limits | None, fmt: str, allow: bool) -> dict:
    """Check an export's trajectory; raise :class:`LimitsRefused` on a violation unless ``allow``.

    Returns the summary entry ``{"limits_from", "ok", ...}`` (``"checked": False`` when
    no limits are known).
    """
    limits, source = limits_for(loaded, flag, fmt)
    if limits is None:
        return {"checked": False, "reason": source}
    report = check_for(loaded, limits, fmt)
    entry = {
        "checked": True,
        "limits_from": source,
        **limits_summary(loaded.trajectory, limits, report),
    }
    if report.ok or allow:
        return entry
    c = report[report.violated[0]]
    low = c.lower_limit == c.lower_limit and c.trough - c.lower_limit < c.limit - c.peak
    unit = c.unit or "x box"
    value, bound, t = (
        (c.trough, f">= {c.lower_limit:.6g} {unit}", c.trough_time)
        if low
        else (c.peak, f"<= {c.limit:.6g} {unit}", c.peak_time)
    )
    others = (
        f"; also violated: {', '.join(report.violated[1:])}" if len(report.violated) > 1 else ""
    )
    raise LimitsRefused(
        f"refused: {c.name} reaches {value:.6g} {unit} at t={t:.4f} s, bound {bound} "
        f"({limits.name or 'limits'}, from {source}){others}; pass --allow-violations to "
        "write it anyway"
    )


def guard_line(guard: dict) -> str:
    """The export summary's line on the limits."""
    if not guard["checked"]:
        return f"limits        not checked: {guard['reason']}"
    if guard["ok"]:
        return f"limits        all met ({guard['name'] or 'limits'}, from {guard['limits_from']})"
    return (
        f"limits        VIOLATED ({', '.join(guard['violated'])}; {guard['name'] or 'limits'}, "
        f"from {guard['limits_from']}), written anyway (--allow-violations)"
    )


# ---------------------------------------------------------------------- plan
def plan_under_limits(
    mission, planned: PlannedMission, limits: Limits, mode: str
) -> PlannedMission:
    """``plan --scale-to-limits`` (``mode="scale"``) or ``--min-time`` (``"min-time"``)."""
    if mode == "scale":
        from ..planning.problem import parse_order
        from ..planning.time_scaling import scale_to_limits

        res = scale_to_limits(planned.trajectory, limits)
        t0 = planned.times[0]
        times = t0 + (planned.times - t0) * res.factor
        # the minimised integral of |r^(r)|^2 dt scales as factor^(1 - 2 r)
        cost = planned.cost * res.factor ** (1 - 2 * parse_order(mission.order))
        return dataclasses.replace(
            planned,
            trajectory=res.trajectory,
            times=times,
            cost=cost,
            timing=f"{planned.timing}, stretched x{res.factor:.9g} to the limits ({res.binding})",
        )
    from ..planning.min_time import allocate_times_under_limits

    t = mission.timing
    allocated = allocate_times_under_limits(
        planned.waypoints,
        limits,
        mission.order,
        min_duration=None if t.min_duration is None else np.array(t.min_duration),
        max_duration=None if t.max_duration is None else np.array(t.max_duration),
        start=thaw(mission.start),
        end=thaw(mission.end),
        derivatives=thaw(mission.derivatives) or None,
        start_time=float(planned.times[0]),
    )
    status = (
        f"minimum time under the limits ({allocated.status}; KKT {allocated.kkt_residual:.2g}; "
        f"active {', '.join(allocated.active) or 'none'})"
    )
    return PlannedMission(
        allocated.trajectory,
        allocated.times,
        allocated.energy,
        allocated.plan.residual,
        status,
        planned.waypoints,
    )
