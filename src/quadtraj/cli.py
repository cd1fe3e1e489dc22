"""The ``quadtraj`` command: plan, compare, simulate, export and reproduce.

Subcommands (``quadtraj SUBCOMMAND --help`` for their options)::

    quadtraj plan MISSION -o OUT.json [--limits PRESET|FILE] [--scale-to-limits | --min-time]
                                               a trajectory file from a mission
    quadtraj check MISSION|TRAJ [--limits PRESET|FILE]  the exact limits table
    quadtraj compare MISSION|TRAJ [--figure F.png]  minimum jerk against minimum snap
    quadtraj simulate MISSION|TRAJ [--controller pd|geometric] [--vehicle PRESET]
                      [--out DIR] [--gif] [--log FLIGHT.csv|.npz]
                      [--monte-carlo N [--seed S] [--perturb KEY=VALUE ...]]
    quadtraj export TRAJ [--format FORMAT] -o OUT [--split] [--limits PRESET|FILE]
                    [--allow-violations]
    quadtraj reproduce --out DIR               the paper's Section VI, figures and report
    quadtraj edit [MISSION] [--port N] [--no-open] [--host ADDR] [--output FILE] [--autosave]
                                               the browser editor (needs quadtraj[editor])

``MISSION`` is a mission file (YAML or JSON, see :mod:`quadtraj.io.mission_file`) or a
Crazyflie waypoint CSV. ``TRAJ`` is a trajectory file (quadtraj JSON/YAML, Crazyflie
CSV, poly4d bytes, mav YAML, ROS JSON) or a mission, planned on the fly. ``--json``
prints one JSON document on stdout instead of the text summary; progress lines go
to stderr (``--quiet`` silences them).

Exit codes (:data:`EXIT_CODES`): 0 the command ran and its result passed its check;
1 it ran but the result fails its check (``plan``: a hoop is missed or a limit violated;
``check``: a limit is violated; ``simulate``: the flight diverged or crashed), the files
and the summary are still written; 2 bad usage or bad input (one line on stderr naming
the flag, the file or the mission key), or an export refused because the trajectory
violates the vehicle's limits (``--allow-violations`` writes it anyway; which limits
apply is :mod:`quadtraj._cli_limits`).

How a mission becomes a trajectory, a vehicle and a controller is
:mod:`quadtraj.missions`.

This is the only module of quadtraj that prints.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path
from typing import Any

from ._cli_files import (
    UPLOAD_FORMATS,
    LoadedTrajectory,
    export_format,
    load_any_trajectory,
    load_checked_mission,
    output_size,
)
from ._cli_limits import (
    check_for,
    cmd_check,
    guard_export,
    guard_line,
    limits_flag,
    limits_for,
    limits_lines,
    limits_summary,
    plan_under_limits,
)
from ._json import dumps_strict
from .errors import InvalidInputError, QuadtrajError
from .io.files import atomic_path, check_output_path
from .io.formats import FORMATS, export_trajectory
from .io.mission_spec import thaw as _thawed
from .io.trajectory_json import write_trajectory
from .missions import (
    VEHICLE_PRESETS,
    PlannedMission,
    mission_controller,
    mission_hoops,
    mission_simulation_options,
    mission_vehicle,
    mission_vehicle_radius,
    plan_mission,
)
from .planning.hoops import check_hoops
from .polynomial import PiecewisePolynomial
from .references import PolynomialReference

__all__ = ["main"]

EXIT_OK, EXIT_CHECK_FAILED, EXIT_ERROR = 0, 1, 2
EXIT_CODES = {
    EXIT_OK: "ok: the result passed its check",
    EXIT_CHECK_FAILED: "the result fails its check (a hoop missed, a limit violated, a flight "
    "diverged or crashed); files and summary are still written",
    EXIT_ERROR: "bad usage or bad input, or an export refused by the limits (one line on stderr)",
}
"""Exit code -> meaning, as in ``quadtraj --help``."""


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str):
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message}\n")


class _Output:
    """Where text goes: results on stdout, progress on stderr."""

    def __init__(self, args) -> None:
        self.json = getattr(args, "json", False)
        self.quiet = getattr(args, "quiet", False)

    def progress(self, text: str) -> None:
        if not self.quiet:
            print(text, file=sys.stderr, flush=True)

    def emit(self, data: dict, lines: list[str]) -> None:
        if self.json:
            print(dumps_strict(data, indent=1))
        else:
            print("\n".join(lines))


def _vec(values, digits: int = 4) -> str:
    return "[" + ", ".join(f"{float(v):.{digits}g}" for v in values) + "]"


# ---------------------------------------------------------------------- summaries
def _trajectory_summary(traj: PiecewisePolynomial, planned: PlannedMission | None, hoops,
                        vehicle_radius: float = 0.0) -> dict:
    axes = slice(0, min(3, traj.dimension))
    out: dict[str, Any] = {"duration_s": traj.duration, "pieces": traj.num_segments, "degree": traj.degree,
           "dimension": traj.dimension, "start_time_s": traj.start_time}  # fmt: skip
    if planned is not None:
        out.update(cost=planned.cost, residual=planned.residual, timing=planned.timing,
                   node_times_s=planned.times.tolist())  # fmt: skip
    for k, name in ((1, "speed"), (2, "acceleration"), (3, "jerk")):
        nm = traj.max_norm(k, axes=axes)
        out[f"max_{name}"] = {"value": nm.value, "time_s": nm.time}
    if hoops:
        check = check_hoops(traj, hoops, vehicle_radius=vehicle_radius)
        out["hoops"] = {"passed": check.passed, "margins_m": check.margins.tolist(),
                        "times_s": check.times.tolist(), "vehicle_radius_m": vehicle_radius,
                        "hoop_radii_m": [h.radius for h in hoops]}  # fmt: skip
    return out


def _summary_lines(s: dict) -> list[str]:
    lines = [f"duration      {s['duration_s']:.4f} s ({s['pieces']} pieces, degree {s['degree']})"]
    if "cost" in s:
        lines += [f"node times    {_vec(s['node_times_s'], 5)} s ({s['timing']})",
                  f"cost          {s['cost']:.6g}"]  # fmt: skip
    units = {"speed": "m/s", "acceleration": "m/s^2", "jerk": "m/s^3"}
    for name, unit in units.items():
        p = s[f"max_{name}"]
        lines.append(f"max {name:<13} {p['value']:.4g} {unit} at {p['time_s']:.3f} s")
    if "hoops" in s:
        h = s["hoops"]
        lines.append(f"hoops         {'all passed' if h['passed'] else 'NOT all passed'}, "
                     f"margins {_vec(h['margins_m'])} m (hoop radius - offset - vehicle "
                     f"radius {h['vehicle_radius_m']:g} m)")  # fmt: skip
    return lines


# ---------------------------------------------------------------------- subcommands
_PLAN_SUFFIXES = (".json", ".yaml", ".yml")


def _cmd_plan(args, out: _Output) -> int:
    check_output_path(args.output, "-o/--output", inputs=[args.mission])
    suffix = Path(args.output).suffix.lower()
    if suffix not in _PLAN_SUFFIXES:
        raise InvalidInputError(
            f"-o/--output: {args.output!r} has suffix {suffix or '(none)'!r}; plan writes a "
            f"quadtraj trajectory file ({', '.join(_PLAN_SUFFIXES)}); for a flight format use "
            f"`quadtraj export {args.mission} --format FORMAT -o {args.output}`"
        )
    flag = limits_flag(args.limits)
    mission = load_checked_mission(args.mission, args)
    planned = plan_mission(mission)
    limits, _ = limits_for(LoadedTrajectory(planned.trajectory, "mission", mission, planned), flag)
    if args.scale_to_limits or args.min_time:
        planned = plan_under_limits(mission, planned, limits,
                                    "scale" if args.scale_to_limits else "min-time")  # fmt: skip
    elif flag is None and mission.limits is None:
        limits = None  # plain plan: the limits are checked only when asked for
    hoops = mission_hoops(mission, planned.trajectory)
    summary = _trajectory_summary(planned.trajectory, planned, hoops,
                                  mission_vehicle_radius(mission))  # fmt: skip
    if limits is not None:
        loaded = LoadedTrajectory(planned.trajectory, "mission", mission, planned)
        summary["limits"] = limits_summary(planned.trajectory, limits, check_for(loaded, limits))
    meta = {"mission": mission.name, "source": str(args.mission), "order": mission.order,
            "yaw_policy": mission.yaw_policy, "timing": planned.timing,
            "cost": planned.cost, "node_times": planned.times.tolist()}  # fmt: skip
    write_trajectory(planned.trajectory, args.output, metadata=meta)
    summary["output"] = str(args.output)
    lines = _summary_lines(summary) + (limits_lines(summary["limits"]) if limits else [])
    if mission.has_yaw:
        summary["yaw_policy"] = mission.yaw_policy
        lines.append(f"yaw           {mission.yaw_policy.replace('_', ' ')} "
                     f"(yaws planned {_vec(planned.waypoints[:, 3])} rad)")  # fmt: skip
    out.emit(summary, [*lines, f"wrote         {args.output}"])
    failed = (hoops and not summary["hoops"]["passed"]) or (limits and not summary["limits"]["ok"])
    return EXIT_CHECK_FAILED if failed else EXIT_OK


def _cmd_compare(args, out: _Output) -> int:
    from .experiments.comparison import compare_orders

    if args.figure is not None:
        _check_figure_path(args.figure)
    loaded = load_any_trajectory(Path(args.mission), args)
    if loaded.mission is not None:
        mission, planned = loaded.mission, loaded.planned
        times, name = planned.times, mission.name  # type: ignore[union-attr]  # a mission is planned
        result = compare_orders(
            planned.waypoints, times, start=_thawed(mission.start), end=_thawed(mission.end),  # type: ignore[union-attr]
            derivatives=_thawed(mission.derivatives) or None,
            axis_names=("x", "y", "z", "yaw")[: mission.dimension],
        )  # fmt: skip
        note = []
    else:  # a trajectory file: its breaks as nodes, its ends' velocity and acceleration
        traj = loaded.trajectory
        if traj.dimension not in (3, 4):
            raise InvalidInputError(f"compare needs 3 or 4 axes; {args.mission} has {traj.dimension}")
        times, name = traj.breaks, Path(args.mission).stem
        ends = [{k: traj(t, k).tolist() for k in (1, 2)} for t in (times[0], times[-1])]
        result = compare_orders(traj(times), times, start=ends[0], end=ends[1],
                                axis_names=("x", "y", "z", "yaw")[: traj.dimension])  # fmt: skip
        note = [f"{args.mission} ({loaded.kind}): compared through its {times.size} breaks, "
                "with its velocity and acceleration at both ends"]
    summary = result.summary()
    summary["input_kind"] = loaded.kind
    lines = [*note, f"node times {_vec(times, 5)} s"]
    for order in ("jerk", "snap"):
        s = summary[order]
        pk = s["peaks"]
        lines += [
            f"minimum {order}: cost {s['cost']:.6g}; peaks |v| {pk['speed']['value']:.4g}, "
            f"|a| {pk['acceleration']['value']:.4g}, |j| {pk['jerk']['value']:.4g}, "
            f"|s| {pk['snap']['value']:.4g}",
            *(f"  overshoot {axis:<4} per piece {_vec(v)}"
              for axis, v in s["overshoot_per_piece"].items()),
        ]  # fmt: skip
    more = [a for a, v in summary["snap_overshoots_more"].items() if v]
    tol = _vec(summary["overshoot_tolerance"].values(), 2)
    lines.append(f"minimum snap overshoots more on: {', '.join(more) or 'no axis'} "
                 f"(overshoots up to {tol} per axis, 1e-9 of the node spacing, count as 0)")
    if args.figure is not None:
        _save_comparison_figure(result, args.figure, name)
        summary["figure"] = str(args.figure)
        lines.append(f"wrote {args.figure}")
    out.emit(summary, lines)
    return 0


def _save_comparison_figure(result, path, title) -> None:
    _file_backend()
    import matplotlib.pyplot as plt

    from .plotting.report import plot_comparison_grid

    fig, _ = plot_comparison_grid(result, unit="m", title=title)
    try:
        with atomic_path(path, "--figure") as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format=Path(path).suffix[1:].lower())
    finally:
        plt.close(fig)


def _check_figure_path(path) -> None:
    """Refuse a --figure path matplotlib cannot write (checked before any work)."""
    check_output_path(path, "--figure")
    _file_backend()
    from matplotlib.backend_bases import FigureCanvasBase

    kinds = FigureCanvasBase.get_supported_filetypes()
    suffix = Path(path).suffix[1:].lower()
    if suffix not in kinds:
        raise InvalidInputError(
            f"--figure {str(path)!r}: unknown figure type {suffix!r}; expected one of "
            f"{', '.join(sorted(kinds))}"
        )


def _flight_setup(args, loaded: LoadedTrajectory):
    """Vehicle, controller, simulation options and hoops for ``simulate``."""
    from .control.geometric import GeometricController
    from .control.pd import PDController

    mission = loaded.mission
    vehicle = VEHICLE_PRESETS[args.vehicle] if args.vehicle is not None else None
    if mission is None:
        ctl = GeometricController() if args.controller == "geometric" else PDController()
        return vehicle or VEHICLE_PRESETS["paper"], ctl, {}, []
    params = vehicle or mission_vehicle(mission)
    reference = PolynomialReference(loaded.trajectory)
    options = mission_simulation_options(mission, reference, params)
    return (params, mission_controller(mission, args.controller), options,
            mission_hoops(mission, loaded.trajectory))  # fmt: skip


def _cmd_simulate(args, out: _Output) -> int:
    from ._cli_monte_carlo import check_flags
    from .sim import simulate
    from .sim.attitude import attitude_history

    check_flags(args)
    if args.monte_carlo is not None:
        return _cmd_monte_carlo(args, out)
    if args.gif and args.out is None:
        raise InvalidInputError("--gif needs --out DIR to write the animation into")
    if args.log is not None:
        from .io.flight_log import write_flight_log

        check_output_path(args.log, "--log", inputs=[args.mission])
        if Path(args.log).suffix.lower() not in (".csv", ".npz"):
            raise InvalidInputError(f"--log: {args.log!r} must end in .csv or .npz")
    loaded = load_any_trajectory(Path(args.mission), args)
    params, ctl, options, hoops = _flight_setup(args, loaded)
    out.progress(f"[1/3] {'planned the mission' if loaded.mission else 'read'} "
                 f"{args.mission} ({loaded.trajectory.num_segments} pieces)")
    reference = PolynomialReference(loaded.trajectory)
    out.progress(f"[2/3] flying it with the {ctl.name} controller ({params.name}) ...")
    sim = simulate(ctl, reference, params, **options)
    m = sim.metrics
    attitude = attitude_history(sim, params)
    summary = {"input_kind": loaded.kind, "controller": ctl.name, "vehicle": params.name,
               "status": sim.status, "message": sim.message,
               "flown_s": float(sim.time[-1] - sim.time[0]),
               "max_error_m": m.max_error_m.tolist(), "rms_error_m": m.rms_error_m.tolist(),
               "max_error_time_s": m.max_error_time_s.tolist(),
               "saturation_count": sim.saturation_count, **attitude.metrics()}  # fmt: skip
    files = []
    if args.log is not None:
        files.append(str(write_flight_log(sim, args.log)))
    if args.out is not None:
        out.progress("[3/3] writing figures" + (" and the animation" if args.gif else "") + " ...")
        files += _flight_files(sim, attitude, Path(args.out), args.gif, hoops)
    if files:
        summary["files"] = files
    lines = [f"{ctl.name} on {params.name}: {sim.status} after {summary['flown_s']:.3f} s",
             f"max error [x, y, z] {_vec(m.max_error_m)} m at {_vec(m.max_error_time_s)} s",
             f"rms error [x, y, z] {_vec(m.rms_error_m)} m",
             f"yaw error   max {summary['max_yaw_error_rad']:.4g} rad, rms "
             f"{summary['rms_yaw_error_rad']:.4g} rad; max tilt {summary['max_tilt_deg']:.3g} deg "
             f"at {summary['max_tilt_time_s']:.3f} s",
             f"saturated control periods {sim.saturation_count}"]  # fmt: skip
    lines += [f"wrote {f}" for f in files]
    out.emit(summary, lines)
    return EXIT_OK if sim.status == "completed" else EXIT_CHECK_FAILED


def _cmd_monte_carlo(args, out: _Output) -> int:
    from ._cli_monte_carlo import run_study

    loaded = load_any_trajectory(Path(args.mission), args)
    params, ctl, options, _ = _flight_setup(args, loaded)
    out.progress(f"[1/2] {'planned the mission' if loaded.mission else 'read'} "
                 f"{args.mission} ({loaded.trajectory.num_segments} pieces)")
    out.progress(f"[2/2] flying {args.monte_carlo} perturbed flights with the {ctl.name} "
                 f"controller ({params.name}) ...")
    if args.out is not None:
        _file_backend()
    sim_spec = loaded.mission.simulation if loaded.mission is not None else None
    summary, lines = run_study(args, PolynomialReference(loaded.trajectory), ctl, params, options,
                               out.quiet, sim_spec.seed if sim_spec is not None else None)
    summary["input_kind"] = loaded.kind
    out.emit(summary, lines)
    return EXIT_OK if summary["status_counts"]["completed"] == summary["flights"] else EXIT_CHECK_FAILED


def _flight_files(sim, attitude, folder: Path, gif: bool, hoops) -> list[str]:
    _file_backend()
    import matplotlib.pyplot as plt

    from .plotting.flight import (
        animate_flight,
        plot_attitude,
        plot_flight_3d,
        plot_position_error,
        plot_tracking,
    )

    folder.mkdir(parents=True, exist_ok=True)
    figures = {"flight_3d.png": plot_flight_3d(sim, hoops=hoops)[0],
               "position.png": plot_tracking(sim, "position")[0],
               "velocity.png": plot_tracking(sim, "velocity")[0],
               "position_error.png": plot_position_error(sim)[0],
               "attitude.png": plot_attitude(attitude)[0]}  # fmt: skip
    written = []
    for name, fig in figures.items():
        try:
            with atomic_path(folder / name, "figure") as tmp:
                fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
        finally:
            plt.close(fig)
        written.append(str(folder / name))
    if gif:
        written.append(str(animate_flight(sim, folder / "flight.gif", hoops=hoops)))
    return written


def _cmd_export(args, out: _Output) -> int:
    fmt = export_format(args.format, args.output)
    if fmt.name == "rosbag2" and Path(args.output).exists():
        raise InvalidInputError(
            f"-o/--output: {args.output!r} exists; a rosbag2 bag is written as a new folder"
        )
    check_output_path(args.output, "-o/--output", inputs=[args.traj])
    if args.split and fmt.name not in UPLOAD_FORMATS:
        raise InvalidInputError(
            f"--split: only the upload formats ({', '.join(UPLOAD_FORMATS)}) are bounded by "
            f"the Crazyflie's memory; got --format {fmt.name}"
        )
    flag = limits_flag(args.limits)
    loaded = load_any_trajectory(Path(args.traj))
    traj, kind = loaded.trajectory, loaded.kind
    guard = guard_export(loaded, flag, fmt.name, args.allow_violations)
    given = {"rate_hz": args.rate, "frame": args.frame, "yaw_if_missing": args.yaw,
             "capacity": args.capacity}  # fmt: skip
    options = {k: v for k, v in given.items() if v is not None}
    if fmt.name == "setpoints-csv":
        options.setdefault("rate_hz", 100.0)
    output = Path(args.output)
    if args.split:
        from .io.crazyflie import split_uploads

        parts = split_uploads(traj, UPLOAD_FORMATS[fmt.name])
        files = [check_output_path(output.with_name(f"{output.stem}_{k}{output.suffix}"),
                                   "-o/--output", inputs=[args.traj])
                 for k in range(1, len(parts) + 1)]  # fmt: skip
    else:
        parts, files = [traj], [output]
    for part, path in zip(parts, files, strict=True):
        export_trajectory(part, path, fmt.name, **options)
    size = sum(output_size(f) for f in files)
    summary = {"input": str(args.traj), "input_kind": kind, "format": fmt.name,
               "output": str(args.output), "pieces": traj.num_segments,
               "duration_s": traj.duration, "bytes": size, "options": options,
               "files": [str(f) for f in files], "limits": guard}  # fmt: skip
    where = ", ".join(str(f) for f in files)
    out.emit(summary, [f"{args.traj} ({kind}, {traj.num_segments} pieces, {traj.duration:.4f} s)"
                       f" -> {where} ({fmt.name}, {size} bytes)", guard_line(guard)])  # fmt: skip
    return 0



def _cmd_reproduce(args, out: _Output) -> int:
    from .experiments.reproduce import reproduce

    _file_backend()
    results = reproduce(args.out, progress=out.progress)
    folder = Path(args.out)
    summary = {"out": str(folder), "files": results["files"], "run": results["run"],
               "node_times": results["time_allocation"]["node_times"],
               "helix_pd_max_error_m": results["helix_pd"]["max_error_m"]}  # fmt: skip
    lines = [f"wrote {len(results['files'])} files into {folder} in "
             f"{results['run']['wall_s']:.1f} s ({results['run']['cpu_s']:.1f} s CPU)",
             f"report: {folder / 'report.md'}"]  # fmt: skip
    out.emit(summary, lines)
    return 0


def _cmd_edit(args, out: _Output) -> int:
    from .editor import edit

    if args.host not in ("127.0.0.1", "localhost", "::1"):
        out.progress(f"quadtraj edit: warning: listening on {args.host}, not only this "
                     "machine: anyone who can reach it can edit and save the mission")
    try:
        editor = edit(args.mission, output=args.output, host=args.host, port=args.port,
                      open_browser=False, block=False, autosave=args.autosave)  # fmt: skip
    except ImportError as exc:  # the editor extra is not installed: say how to install it
        print(f"quadtraj edit: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    try:
        if args.port not in (0, editor.port):
            out.progress(f"quadtraj edit: port {args.port} is busy; using {editor.port}")
        out.progress(f"quadtraj edit: serving {editor.save_path or 'a new mission'} at "
                     f"{editor.url} (Ctrl-C stops)")  # fmt: skip
        if not args.no_open:
            import webbrowser

            webbrowser.open(editor.url)
        _serve_until_interrupted()
    finally:
        editor.stop()
    if editor.state.dirty:
        out.progress("quadtraj edit: stopped with unsaved changes (the file on disk is the "
                     "last one saved)")
    return 0


def _serve_until_interrupted() -> None:
    import signal
    import threading

    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)


# ---------------------------------------------------------------------- parser
def _parser() -> argparse.ArgumentParser:
    from . import __version__

    common = _Parser(add_help=False)
    common.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    common.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    epilog = "exit codes:\n" + "\n".join(f"  {k}  {v}" for k, v in EXIT_CODES.items())
    p = _Parser(prog="quadtraj", description="Quadrotor trajectories: plan, compare, fly, export.",
                epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    kw: dict[str, Any] = {"parents": [common], "epilog": epilog,
          "formatter_class": argparse.RawDescriptionHelpFormatter}
    p.add_argument("--version", action="version", version=f"quadtraj {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("plan", **kw, help="plan a mission into a trajectory file")
    s.add_argument("mission", help="mission file (.yaml, .yml, .json) or waypoint .csv")
    s.add_argument("-o", "--output", required=True, help="trajectory file (.json, or .yaml/.yml)")
    _yaw_policy_flag(s)
    _limits_flag(s, "checked and reported (default: the mission's limits block, if any; "
                    "with --scale-to-limits or --min-time, else its vehicle's rotor limits)")
    timing = s.add_mutually_exclusive_group()
    timing.add_argument("--scale-to-limits", action="store_true",
                        help="stretch the planned trajectory uniformly to the smallest factor "
                             "that meets the limits")  # fmt: skip
    timing.add_argument("--min-time", action="store_true",
                        help="re-time the segments for the minimum total time within the limits "
                             "(the mission's per-segment bounds kept, its total duration not)")
    s.set_defaults(run=_cmd_plan)
    s = sub.add_parser("check", **kw, help="check a mission or trajectory against limits, exactly")
    s.add_argument("input", help="mission file, or a trajectory file (any readable format)")
    _limits_flag(s, "checked (default for a mission: its limits block, else its vehicle's "
                    "rotor limits; required for a trajectory file)")
    _yaw_policy_flag(s)
    s.set_defaults(run=cmd_check)
    s = sub.add_parser("compare", **kw, help="minimum jerk against minimum snap")
    s.add_argument("mission", help="mission file, or a trajectory file (compared through its "
                                   "breaks)")
    s.add_argument("--figure", help="write a figure of every axis (PNG, PDF, SVG)")
    _yaw_policy_flag(s)
    s.set_defaults(run=_cmd_compare)
    s = sub.add_parser("simulate", **kw, help="fly a mission or a trajectory file in closed loop")
    s.add_argument("mission", help="mission file, or a trajectory file (planned or exported)")
    s.add_argument("--vehicle", choices=tuple(VEHICLE_PRESETS),
                   help="vehicle preset (default: the mission's, else paper)")
    s.add_argument("--log", help="write the flight's states, commands and errors (.csv or .npz, "
                                 "units in the header)")
    s.add_argument("--controller", choices=("pd", "geometric"),
                   help="default: the mission's controller, else pd")  # fmt: skip
    s.add_argument("--out", help="folder for the figures (3-D path with hoops, position, "
                                 "velocity, error, attitude)")
    s.add_argument("--gif", action="store_true", help="also write an animated flight.gif")
    s.add_argument("--monte-carlo", type=int, metavar="N",
                   help="fly N perturbed flights (1 .. 10^6) and print the error quantiles; "
                        "with --out, write monte_carlo.csv (one row per flight) and "
                        "monte_carlo.png; exit code 1 if any flight diverged or crashed")
    s.add_argument("--seed", type=int, help="--monte-carlo: the seed (default: the mission's "
                                            "simulation.seed, else drawn, and printed)")
    s.add_argument("--perturb", action="append", metavar="KEY=VALUE",
                   help="--monte-carlo: a standard deviation, repeatable: position_std [m], "
                        "velocity_std [m/s], attitude_std [rad], mass_scale_std, "
                        "inertia_scale_std, rotor_gain_std (log-normal factors)")  # fmt: skip
    _yaw_policy_flag(s)
    s.set_defaults(run=_cmd_simulate)
    s = sub.add_parser("export", **kw, help="write a trajectory in a flight format")
    s.add_argument("traj", help="trajectory file or mission")
    s.add_argument("--format", choices=tuple(FORMATS),
                   help="default: the only format whose suffix the output has "
                        "(.bin poly4d, .yaml mav-yaml); a mismatched suffix is refused")
    s.add_argument("-o", "--output", required=True)
    s.add_argument("--rate", type=float, help="setpoints-csv (default 100), rosbag2 (default "
                                              "50): samples per second")
    s.add_argument("--frame", choices=("ENU", "NED"), help="setpoints-csv: output frame")
    s.add_argument("--yaw", type=float, help="yaw (rad) written for a trajectory without one")
    s.add_argument("--capacity", choices=("raise", "warn", "ignore"),
                   help="poly4d, crazyflie-compressed: beyond what a stock Crazyflie "
                        "holds (4096 bytes)")  # fmt: skip
    s.add_argument("--split", action="store_true",
                   help="poly4d (31 pieces per upload), crazyflie-compressed (69): write "
                        "uploads OUT_1.bin, OUT_2.bin, ...")  # fmt: skip
    _limits_flag(s, "the trajectory must meet (default: a mission's limits block or vehicle; "
                    "the Crazyflie preset for the Crazyflie formats; else none)")
    s.add_argument("--allow-violations", action="store_true",
                   help="write a trajectory that violates the limits (refused otherwise)")
    s.set_defaults(run=_cmd_export)
    s = sub.add_parser("reproduce", **kw, help="the paper's Section VI, with a report")
    s.add_argument("--out", required=True, help="folder for figures, results.json, report.md")
    s.set_defaults(run=_cmd_reproduce)
    s = sub.add_parser("edit", help="edit a mission in the browser (needs quadtraj[editor])")
    s.add_argument("mission", nargs="?", help="mission file (created on save if new)")
    s.add_argument("--port", type=int, default=8080, help="port (default 8080; 0: any free)")
    s.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1, this machine only)")
    s.add_argument("--no-open", action="store_true", help="do not open a browser")
    s.add_argument("-o", "--output", help="save to this file instead of MISSION")
    s.add_argument("--autosave", action="store_true", help="save after every accepted edit")
    s.set_defaults(run=_cmd_edit)
    return p


def _limits_flag(parser, what: str) -> None:
    parser.add_argument("--limits", metavar="PRESET|FILE",
                        help="limits preset (paper, crazyflie) or a YAML/JSON file with a "
                             f"mission-style limits block: the limits {what}")  # fmt: skip


def _yaw_policy_flag(parser) -> None:
    parser.add_argument(
        "--yaw-policy", choices=("shortest", "as-given"),
        help="waypoint yaws: the shortest turn between waypoints, or as written (warns on a "
             "step over pi); default: the mission's yaw_policy, else shortest")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_ERROR
    out = _Output(args)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return args.run(args, out)
    except BrokenPipeError:  # stdout closed early (quadtraj ... | head): stop quietly
        _silence_stdout()
        return 1
    except (QuadtrajError, OSError) as exc:  # e.g. "[Errno 2] No such file or directory: 'x'"
        print(f"quadtraj {args.command}: error: {_cli_words(exc)}", file=sys.stderr)
        return EXIT_ERROR


#: Library words in error messages and what a command-line user writes instead.
_CLI_WORDS = (
    ("pass capacity='warn' to write it anyway", "pass --capacity warn to write it anyway"),
    ("pass after_end='hold' to hold the final position, or a shorter `duration`",
     "set simulation.after_end: hold in the mission, or a shorter simulation.duration"),
    ("`min_duration`", "timing.min_duration (or timing.bounds)"),
    ("`max_duration`", "timing.max_duration (or timing.bounds)"),
    ("`time_weight`", "timing.k_tau"),
    ("`total_duration`", "timing.tf"),
    ("`control_rate`", "simulation.control_rate_hz"),
    ("`integration_step`", "simulation.integrator_step"),
    ("`duration`", "simulation.duration"),
    ("`rate_hz`", "--rate"),
    ("`yaw_if_missing`", "--yaw"),
    ("`capacity`", "--capacity"),
)


def _cli_words(exc: BaseException) -> str:
    """One line: the message with the library's keyword names replaced by flags and keys."""
    text = " ".join(str(exc).split())
    for library, cli in _CLI_WORDS:
        text = text.replace(library, cli)
    return text


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (in process)
        pass


def _file_backend() -> None:
    """Draw into files: matplotlib's Agg backend unless MPLBACKEND chooses another."""
    if "MPLBACKEND" not in os.environ:
        import matplotlib

        matplotlib.use("Agg")


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"quadtraj: warning: {' '.join(str(message).split())}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
