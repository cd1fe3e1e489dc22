"""The ``quadtraj`` command: plan, compare, simulate, export and reproduce.

Subcommands (``quadtraj SUBCOMMAND --help`` for their options)::

    quadtraj plan MISSION -o OUT.json          a trajectory file from a mission
    quadtraj compare MISSION [--figure F.png]  minimum jerk against minimum snap
    quadtraj simulate MISSION [--controller pd|geometric] [--out DIR] [--gif]
    quadtraj export TRAJ --format FORMAT -o OUT
    quadtraj reproduce --out DIR               the paper's Section VI, figures and report

``MISSION`` is a mission file (YAML or JSON, see :mod:`quadtraj.io.mission`) or a
Crazyflie waypoint CSV. ``TRAJ`` is a trajectory file (quadtraj JSON/YAML, Crazyflie
CSV, poly4d bytes, mav YAML, ROS JSON) or a mission, planned on the fly. ``--json``
prints one JSON document on stdout instead of the text summary; progress lines go
to stderr (``--quiet`` silences them). Errors are one line on stderr, exit code 2.

How a mission becomes a trajectory, a vehicle and a controller is
:mod:`quadtraj.missions`.

This is the only module of quadtraj that prints.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from pathlib import Path

import numpy as np

from .errors import InvalidInputError, QuadtrajError
from .io._common import atomic_path, check_output_path, load_json, load_yaml, read_text
from .io._mission_parse import thaw as _thawed
from .io.formats import FORMATS, export_trajectory, read_as
from .io.mission import load_mission
from .io.trajectory_json import FORMAT_NAME, read_trajectory, write_trajectory
from .missions import (
    PlannedMission,
    mission_controller,
    mission_hoops,
    mission_limits,
    mission_simulation_options,
    mission_vehicle,
    plan_mission,
)
from .planning.hoops import check_hoops
from .polynomial import PiecewisePolynomial
from .references import PolynomialReference

__all__ = ["main"]

EXIT_ERROR = 2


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
            print(json.dumps(_plain(data), indent=1))
        else:
            print("\n".join(lines))


def _plain(value):
    """JSON-safe values: numpy to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _vec(values, digits: int = 4) -> str:
    return "[" + ", ".join(f"{float(v):.{digits}g}" for v in values) + "]"


# ---------------------------------------------------------------------- summaries
def _trajectory_summary(traj: PiecewisePolynomial, planned: PlannedMission | None, hoops) -> dict:
    axes = slice(0, min(3, traj.dimension))
    out = {"duration_s": traj.duration, "pieces": traj.num_segments, "degree": traj.degree,
           "dimension": traj.dimension, "start_time_s": traj.start_time}  # fmt: skip
    if planned is not None:
        out.update(cost=planned.cost, residual=planned.residual, timing=planned.timing,
                   node_times_s=planned.times.tolist())  # fmt: skip
    for k, name in ((1, "speed"), (2, "acceleration"), (3, "jerk")):
        nm = traj.max_norm(k, axes=axes)
        out[f"max_{name}"] = {"value": nm.value, "time_s": nm.time}
    if hoops:
        check = check_hoops(traj, hoops)
        out["hoops"] = {"passed": check.passed, "margins_m": check.margins.tolist(),
                        "times_s": check.times.tolist()}  # fmt: skip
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
                     f"margins {_vec(h['margins_m'])} m")  # fmt: skip
    return lines


def _limits_summary(traj: PiecewisePolynomial, limits) -> dict:
    from .planning.limit_check import check_limits

    report = check_limits(traj, limits)
    checks = {name: {"peak": c.peak, "time_s": c.peak_time, "limit": c.limit, "unit": c.unit,
                     "margin": c.margin, "ok": c.ok, "violations_s": c.violations.tolist()}
              for name, c in report.checks.items()}  # fmt: skip
    if "thrust" in report.checks:
        c = report["thrust"]
        checks["thrust"].update(trough=c.trough, trough_time_s=c.trough_time, lower_limit=c.lower_limit)
    return {"name": limits.name, "ok": report.ok, "checks": checks}


def _limits_lines(s: dict) -> list[str]:
    bad = [n for n, c in s["checks"].items() if not c["ok"]]
    label = f"{s['name']}: " if s["name"] else ""
    lines = [f"limits        {label}{'all met' if s['ok'] else 'VIOLATED: ' + ', '.join(bad)}"]
    for name, c in s["checks"].items():
        unit = f" {c['unit']}" if c["unit"] else " x box"
        text = (f"  {name:<16} peak {c['peak']:.4g}{unit} at {c['time_s']:.3f} s, "
                f"limit {c['limit']:.4g}{unit}, margin {c['margin']:.3g}")  # fmt: skip
        if "lower_limit" in c:
            text += f", low {c['trough']:.4g} (>= {c['lower_limit']:.4g})"
        if c["violations_s"]:
            spans = ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in c["violations_s"][:3])
            more = len(c["violations_s"]) - 3
            text += f"; violated on {spans}{f' and {more} more' if more > 0 else ''} s"
        lines.append(text)
    return lines


# ---------------------------------------------------------------------- subcommands
def _cmd_plan(args, out: _Output) -> int:
    check_output_path(args.output, "-o/--output", inputs=[args.mission])
    mission = load_mission(args.mission)
    planned = plan_mission(mission)
    hoops = mission_hoops(mission, planned.trajectory)
    summary = _trajectory_summary(planned.trajectory, planned, hoops)
    limits = mission_limits(mission)
    if limits is not None:
        summary["limits"] = _limits_summary(planned.trajectory, limits)
    meta = {"mission": mission.name, "source": str(args.mission), "order": mission.order,
            "cost": planned.cost, "node_times": planned.times.tolist()}  # fmt: skip
    write_trajectory(planned.trajectory, args.output, metadata=meta)
    summary["output"] = str(args.output)
    lines = _summary_lines(summary) + (_limits_lines(summary["limits"]) if limits else [])
    out.emit(summary, [*lines, f"wrote         {args.output}"])
    return 0


def _cmd_compare(args, out: _Output) -> int:
    from .experiments.comparison import compare_orders

    if args.figure is not None:
        _check_figure_path(args.figure)
    mission = load_mission(args.mission)
    times = plan_mission(mission).times
    result = compare_orders(
        mission.waypoint_array, times, start=_thawed(mission.start), end=_thawed(mission.end),
        derivatives=_thawed(mission.derivatives) or None,
        axis_names=("x", "y", "z", "yaw")[: mission.dimension],
    )  # fmt: skip
    summary = result.summary()
    lines = [f"node times {_vec(times, 5)} s"]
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
    lines.append(f"minimum snap overshoots more on: {', '.join(more) or 'no axis'}")
    if args.figure is not None:
        _save_comparison_figure(result, args.figure, mission.name)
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


def _cmd_simulate(args, out: _Output) -> int:
    from .sim import simulate

    if args.gif and args.out is None:
        raise InvalidInputError("--gif needs --out DIR to write the animation into")
    mission = load_mission(args.mission)
    params, ctl = mission_vehicle(mission), mission_controller(mission, args.controller)
    out.progress("[1/3] planning the mission's trajectory ...")
    planned = plan_mission(mission)
    reference = PolynomialReference(planned.trajectory)
    out.progress(f"[2/3] flying it with the {ctl.name} controller ({params.name}) ...")
    sim = simulate(ctl, reference, params, **mission_simulation_options(mission, reference, params))
    m = sim.metrics
    summary = {"controller": ctl.name, "vehicle": params.name, "status": sim.status,
               "message": sim.message, "flown_s": float(sim.time[-1] - sim.time[0]),
               "max_error_m": m.max_error_m.tolist(), "rms_error_m": m.rms_error_m.tolist(),
               "max_error_time_s": m.max_error_time_s.tolist(),
               "saturation_count": sim.saturation_count}  # fmt: skip
    if args.out is not None:
        out.progress("[3/3] writing figures" + (" and the animation" if args.gif else "") + " ...")
        summary["files"] = _flight_files(sim, Path(args.out), args.gif)
    lines = [f"{ctl.name} on {params.name}: {sim.status} after {summary['flown_s']:.3f} s",
             f"max error [x, y, z] {_vec(m.max_error_m)} m at {_vec(m.max_error_time_s)} s",
             f"rms error [x, y, z] {_vec(m.rms_error_m)} m",
             f"saturated control periods {sim.saturation_count}"]  # fmt: skip
    lines += [f"wrote {f}" for f in summary.get("files", [])]
    out.emit(summary, lines)
    return 0


def _flight_files(sim, folder: Path, gif: bool) -> list[str]:
    _file_backend()
    import matplotlib.pyplot as plt

    from .plotting.flight import animate_flight, plot_flight_3d, plot_position_error, plot_tracking

    folder.mkdir(parents=True, exist_ok=True)
    figures = {"flight_3d.png": plot_flight_3d(sim)[0],
               "position.png": plot_tracking(sim, "position")[0],
               "velocity.png": plot_tracking(sim, "velocity")[0],
               "position_error.png": plot_position_error(sim)[0]}  # fmt: skip
    written = []
    for name, fig in figures.items():
        try:
            with atomic_path(folder / name, "figure") as tmp:
                fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
        finally:
            plt.close(fig)
        written.append(str(folder / name))
    if gif:
        written.append(str(animate_flight(sim, folder / "flight.gif")))
    return written


def _load_any_trajectory(path: Path) -> tuple[PiecewisePolynomial, str]:
    """A trajectory file of any readable format, or a mission planned on the fly."""
    if not path.is_file():
        raise InvalidInputError(f"trajectory file not found: {str(path)!r}")
    suffix = path.suffix.lower()
    if suffix == ".bin":
        return read_as(path, "poly4d"), "poly4d"
    if suffix not in (".yaml", ".yml", ".json", ".csv"):
        raise InvalidInputError(
            f"{path}: unknown file type {suffix!r}; expected .json, .yaml, .yml, .csv or .bin"
        )
    text = read_text(path, "trajectory")
    if suffix == ".csv":
        if text.lstrip().lower().startswith("duration"):
            return read_as(path, "crazyflie-csv"), "crazyflie-csv"
    else:
        data = _parse_document(text, path)
        if isinstance(data, dict) and data.get("format") == FORMAT_NAME:
            return read_trajectory(path), "json"
        if isinstance(data, dict) and "segments" in data and "waypoints" not in data:
            kind = "ros-json" if "header" in data else "mav-yaml"
            return read_as(path, kind), kind
    return plan_mission(load_mission(path)).trajectory, "mission"


def _parse_document(text: str, path: Path):
    if path.suffix.lower() == ".json":
        return load_json(text, str(path))
    return load_yaml(text, str(path))


def _cmd_export(args, out: _Output) -> int:
    check_output_path(args.output, "-o/--output", inputs=[args.traj])
    traj, kind = _load_any_trajectory(Path(args.traj))
    fmt = FORMATS[args.format]
    given = {"rate_hz": args.rate, "frame": args.frame, "yaw_if_missing": args.yaw,
             "capacity": args.capacity}  # fmt: skip
    options = {k: v for k, v in given.items() if v is not None}
    if fmt.name == "setpoints-csv":
        options.setdefault("rate_hz", 100.0)
    export_trajectory(traj, args.output, fmt.name, **options)
    summary = {"input": str(args.traj), "input_kind": kind, "format": fmt.name,
               "output": str(args.output), "pieces": traj.num_segments,
               "duration_s": traj.duration, "bytes": Path(args.output).stat().st_size,
               "options": options}  # fmt: skip
    out.emit(summary, [f"{args.traj} ({kind}, {traj.num_segments} pieces, {traj.duration:.4f} s)"
                       f" -> {args.output} ({fmt.name}, {summary['bytes']} bytes)"])  # fmt: skip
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


# ---------------------------------------------------------------------- parser
def _parser() -> argparse.ArgumentParser:
    from . import __version__

    common = _Parser(add_help=False)
    common.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    common.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    p = _Parser(prog="quadtraj", description="Quadrotor trajectories: plan, compare, fly, export.")
    p.add_argument("--version", action="version", version=f"quadtraj {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("plan", parents=[common], help="plan a mission into a trajectory file")
    s.add_argument("mission", help="mission file (.yaml, .yml, .json) or waypoint .csv")
    s.add_argument("-o", "--output", required=True, help="trajectory file (.json, or .yaml/.yml)")
    s.set_defaults(run=_cmd_plan)
    s = sub.add_parser("compare", parents=[common], help="minimum jerk against minimum snap")
    s.add_argument("mission")
    s.add_argument("--figure", help="write a figure of every axis (PNG, PDF, SVG)")
    s.set_defaults(run=_cmd_compare)
    s = sub.add_parser("simulate", parents=[common], help="fly a mission in closed loop")
    s.add_argument("mission")
    s.add_argument("--controller", choices=("pd", "geometric"),
                   help="default: the mission's controller, else pd")  # fmt: skip
    s.add_argument("--out", help="folder for the figures (3-D path, position, velocity, error)")
    s.add_argument("--gif", action="store_true", help="also write an animated flight.gif")
    s.set_defaults(run=_cmd_simulate)
    s = sub.add_parser("export", parents=[common], help="write a trajectory in a flight format")
    s.add_argument("traj", help="trajectory file or mission")
    s.add_argument("--format", required=True, choices=tuple(FORMATS))
    s.add_argument("-o", "--output", required=True)
    s.add_argument("--rate", type=float, help="setpoints-csv: samples per second (default 100)")
    s.add_argument("--frame", choices=("ENU", "NED"), help="setpoints-csv: output frame")
    s.add_argument("--yaw", type=float, help="yaw (rad) written for a trajectory without one")
    s.add_argument("--capacity", choices=("raise", "warn", "ignore"),
                   help="Crazyflie formats: beyond the 31 pieces a Crazyflie holds")  # fmt: skip
    s.set_defaults(run=_cmd_export)
    s = sub.add_parser("reproduce", parents=[common], help="the paper's Section VI, with a report")
    s.add_argument("--out", required=True, help="folder for figures, results.json, report.md")
    s.set_defaults(run=_cmd_reproduce)
    return p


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
