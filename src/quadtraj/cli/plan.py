"""``quadtraj plan MISSION -o OUT``: a trajectory file from a mission, and its summary."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .._checks import describe
from ..errors import InvalidInputError
from ..io.files import check_output_path
from ..io.trajectory_json import write_trajectory
from ..missions import PlannedMission, mission_hoops, mission_vehicle_radius, plan_mission
from ..planning.hoops import check_hoops
from ..polynomial import PiecewisePolynomial
from .files import LoadedTrajectory, load_checked_mission
from .limits import (
    check_for,
    limits_flag,
    limits_for,
    limits_lines,
    limits_summary,
    plan_under_limits,
)
from .output import EXIT_CHECK_FAILED, EXIT_OK, Output, vec


def trajectory_summary(
    traj: PiecewisePolynomial, planned: PlannedMission | None, hoops, vehicle_radius: float = 0.0
) -> dict:
    axes = slice(0, min(3, traj.dimension))
    out: dict[str, Any] = {
        "duration_s": traj.duration,
        "pieces": traj.num_segments,
        "degree": traj.degree,
        "dimension": traj.dimension,
        "start_time_s": traj.start_time,
    }
    if planned is not None:
        out.update(
            cost=planned.cost,
            residual=planned.residual,
            timing=planned.timing,
            node_times_s=planned.times.tolist(),
        )
    for k, name in ((1, "speed"), (2, "acceleration"), (3, "jerk")):
        nm = traj.max_norm(k, axes=axes)
        out[f"max_{name}"] = {"value": nm.value, "time_s": nm.time}
    if hoops:
        check = check_hoops(traj, hoops, vehicle_radius=vehicle_radius)
        out["hoops"] = {
            "passed": check.passed,
            "margins_m": check.margins.tolist(),
            "times_s": check.times.tolist(),
            "vehicle_radius_m": vehicle_radius,
            "hoop_radii_m": [h.radius for h in hoops],
        }
    return out


def summary_lines(s: dict) -> list[str]:
    lines = [
        f"duration      {s['duration_s']:.4f} s ({s['pieces']} segments, degree {s['degree']})"
    ]
    if "cost" in s:
        lines += [
            f"node times    {vec(s['node_times_s'], 5)} s ({s['timing']})",
            f"cost          {s['cost']:.6g}",
        ]
    units = {"speed": "m/s", "acceleration": "m/s^2", "jerk": "m/s^3"}
    for name, unit in units.items():
        p = s[f"max_{name}"]
        lines.append(f"max {name:<13} {p['value']:.4g} {unit} at {p['time_s']:.3f} s")
    if "hoops" in s:
        h = s["hoops"]
        lines.append(
            f"hoops         {'all passed' if h['passed'] else 'NOT all passed'}, "
            f"margins {vec(h['margins_m'])} m (hoop radius - offset - vehicle "
            f"radius {h['vehicle_radius_m']:g} m)"
        )
    return lines


_PLAN_SUFFIXES = (".json", ".yaml", ".yml")


def cmd_plan(args, out: Output) -> int:
    check_output_path(args.output, "-o/--output", inputs=[args.mission])
    suffix = Path(args.output).suffix.lower()
    if suffix not in _PLAN_SUFFIXES:
        raise InvalidInputError(
            f"-o/--output: {args.output!r} has suffix {describe(suffix or '(none)')}; plan writes a "
            f"quadtraj trajectory file ({', '.join(_PLAN_SUFFIXES)}); for a flight format use "
            f"`quadtraj export {args.mission} --format FORMAT -o {args.output}`"
        )
    flag = limits_flag(args.limits)
    mission = load_checked_mission(args.mission, args)
    planned = plan_mission(mission)
    limits, _ = limits_for(LoadedTrajectory(planned.trajectory, "mission", mission, planned), flag)
    if args.scale_to_limits or args.min_time:
        planned = plan_under_limits(
            mission, planned, limits, "scale" if args.scale_to_limits else "min-time"
        )
    elif flag is None and mission.limits is None:
        limits = None  # plain plan: the limits are checked only when asked for
    hoops = mission_hoops(mission, planned.trajectory)
    summary = trajectory_summary(
        planned.trajectory, planned, hoops, mission_vehicle_radius(mission)
    )
    if limits is not None:
        loaded = LoadedTrajectory(planned.trajectory, "mission", mission, planned)
        summary["limits"] = limits_summary(planned.trajectory, limits, check_for(loaded, limits))
    meta = {
        "mission": mission.name,
        "source": str(args.mission),
        "order": mission.order,
        "yaw_policy": mission.yaw_policy,
        "timing": planned.timing,
        "cost": planned.cost,
        "node_times": planned.times.tolist(),
    }
    write_trajectory(planned.trajectory, args.output, metadata=meta)
    summary["output"] = str(args.output)
    lines = summary_lines(summary) + (limits_lines(summary["limits"]) if limits else [])
    if mission.has_yaw:
        summary["yaw_policy"] = mission.yaw_policy
        lines.append(
            f"yaw           {mission.yaw_policy.replace('_', ' ')} "
            f"(yaws planned {vec(planned.waypoints[:, 3])} rad)"
        )
    out.emit(summary, [*lines, f"wrote         {args.output}"])
    failed = (hoops and not summary["hoops"]["passed"]) or (limits and not summary["limits"]["ok"])
    return EXIT_CHECK_FAILED if failed else EXIT_OK
