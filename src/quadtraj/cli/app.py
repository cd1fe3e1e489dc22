"""The argument parser of every subcommand, and :func:`main`."""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Any

from ..errors import QuadtrajError
from ..io.formats import FORMATS
from ..missions import VEHICLE_PRESETS
from .compare import cmd_compare
from .edit import cmd_edit
from .export import cmd_export
from .limits import cmd_check
from .output import (
    EXIT_CODES,
    EXIT_ERROR,
    CliParser,
    Output,
    cli_words,
    one_line_warning,
    silence_stdout,
)
from .plan import cmd_plan
from .reproduce import cmd_reproduce
from .simulate import cmd_simulate


def build_parser() -> argparse.ArgumentParser:
    """The ``quadtraj`` parser: common flags, then one subparser per subcommand."""
    from .. import __version__

    common = CliParser(add_help=False)
    common.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    common.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    epilog = "exit codes:\n" + "\n".join(f"  {k}  {v}" for k, v in EXIT_CODES.items())
    p = CliParser(
        prog="quadtraj",
        description="Quadrotor trajectories: plan, compare, fly, export.",
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    kw: dict[str, Any] = {
        "parents": [common],
        "epilog": epilog,
        "formatter_class": argparse.RawDescriptionHelpFormatter,
    }
    p.add_argument("--version", action="version", version=f"quadtraj {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=CliParser)
    for add in (
        _add_plan,
        _add_check,
        _add_compare,
        _add_simulate,
        _add_export,
        _add_reproduce,
        _add_edit,
    ):
        add(sub, kw)
    return p


def _add_plan(sub, kw: dict[str, Any]) -> None:
    s = sub.add_parser("plan", **kw, help="plan a mission into a trajectory file")
    s.add_argument("mission", help="mission file (.yaml, .yml, .json) or waypoint .csv")
    s.add_argument("-o", "--output", required=True, help="trajectory file (.json, or .yaml/.yml)")
    _yaw_policy_flag(s)
    _limits_flag(
        s,
        "checked and reported (default: the mission's limits block, if any; "
        "with --scale-to-limits or --min-time, else its vehicle's rotor limits)",
    )
    timing = s.add_mutually_exclusive_group()
    timing.add_argument(
        "--scale-to-limits",
        action="store_true",
        help="stretch the planned trajectory uniformly to the smallest factor "
        "that meets the limits",
    )
    timing.add_argument(
        "--min-time",
        action="store_true",
        help="re-time the segments for the minimum total time within the limits "
        "(the mission's per-segment bounds kept, its total duration not)",
    )
    s.set_defaults(run=cmd_plan)


def _add_check(sub, kw: dict[str, Any]) -> None:
    s = sub.add_parser("check", **kw, help="check a mission or trajectory against limits, exactly")
    s.add_argument("input", help="mission file, or a trajectory file (any readable format)")
    _limits_flag(
        s,
        "checked (default for a mission: its limits block, else its vehicle's "
        "rotor limits; required for a trajectory file)",
    )
    _yaw_policy_flag(s)
    s.set_defaults(run=cmd_check)


def _add_compare(sub, kw: dict[str, Any]) -> None:
    s = sub.add_parser("compare", **kw, help="minimum jerk against minimum snap")
    s.add_argument(
        "mission", help="mission file, or a trajectory file (compared through its breaks)"
    )
    s.add_argument("--figure", help="write a figure of every axis (PNG, PDF, SVG)")
    _yaw_policy_flag(s)
    s.set_defaults(run=cmd_compare)


def _add_simulate(sub, kw: dict[str, Any]) -> None:
    s = sub.add_parser("simulate", **kw, help="fly a mission or a trajectory file in closed loop")
    s.add_argument("mission", help="mission file, or a trajectory file (planned or exported)")
    s.add_argument(
        "--vehicle",
        choices=tuple(VEHICLE_PRESETS),
        help="vehicle preset (default: the mission's, else paper)",
    )
    s.add_argument(
        "--log",
        help="write the flight's states, commands and errors (.csv or .npz, units in the header)",
    )
    s.add_argument(
        "--controller",
        choices=("pd", "geometric"),
        help="default: the mission's controller, else pd",
    )
    s.add_argument(
        "--out",
        help="folder for the figures (3-D path with hoops, position, velocity, error, attitude)",
    )
    s.add_argument("--gif", action="store_true", help="also write an animated flight.gif")
    s.add_argument(
        "--monte-carlo",
        type=int,
        metavar="N",
        help="fly N perturbed flights (1 .. 10^6) and print the error quantiles; "
        "with --out, write monte_carlo.csv (one row per flight) and "
        "monte_carlo.png; exit code 1 if any flight diverged or crashed",
    )
    s.add_argument(
        "--seed",
        type=int,
        help="--monte-carlo: the seed (default: the mission's "
        "simulation.seed, else drawn, and printed)",
    )
    s.add_argument(
        "--perturb",
        action="append",
        metavar="KEY=VALUE",
        help="--monte-carlo: a standard deviation, repeatable: position_std [m], "
        "velocity_std [m/s], attitude_std [rad], mass_scale_std, "
        "inertia_scale_std, rotor_gain_std (log-normal factors)",
    )
    _yaw_policy_flag(s)
    s.set_defaults(run=cmd_simulate)


def _add_export(sub, kw: dict[str, Any]) -> None:
    s = sub.add_parser("export", **kw, help="write a trajectory in a flight format")
    s.add_argument("traj", help="trajectory file or mission")
    s.add_argument(
        "--format",
        choices=tuple(FORMATS),
        help="default: the only format whose suffix the output has "
        "(.bin poly4d, .yaml mav-yaml); a mismatched suffix is refused",
    )
    s.add_argument("-o", "--output", required=True)
    s.add_argument(
        "--rate",
        type=float,
        help="setpoints-csv (default 100), rosbag2 (default 50): samples per second",
    )
    s.add_argument("--frame", choices=("ENU", "NED"), help="setpoints-csv: output frame")
    s.add_argument("--yaw", type=float, help="yaw (rad) written for a trajectory without one")
    s.add_argument(
        "--capacity",
        choices=("raise", "warn", "ignore"),
        help="poly4d, crazyflie-compressed: beyond what a stock Crazyflie holds (4096 bytes)",
    )
    s.add_argument(
        "--split",
        action="store_true",
        help="poly4d (31 segments per upload), crazyflie-compressed (69): write "
        "uploads OUT_1.bin, OUT_2.bin, ...",
    )
    _limits_flag(
        s,
        "the trajectory must meet (default: a mission's limits block or vehicle; "
        "the Crazyflie preset for the Crazyflie formats; else none)",
    )
    s.add_argument(
        "--allow-violations",
        action="store_true",
        help="write a trajectory that violates the limits (refused otherwise)",
    )
    s.set_defaults(run=cmd_export)


def _add_reproduce(sub, kw: dict[str, Any]) -> None:
    s = sub.add_parser("reproduce", **kw, help="the paper's Section VI, with a report")
    s.add_argument("--out", required=True, help="folder for figures, results.json, report.md")
    s.set_defaults(run=cmd_reproduce)


def _add_edit(sub, kw: dict[str, Any]) -> None:
    s = sub.add_parser("edit", help="edit a mission in the browser (needs quadtraj[editor])")
    s.add_argument("mission", nargs="?", help="mission file (created on save if new)")
    s.add_argument("--port", type=int, default=8080, help="port (default 8080; 0: any free)")
    s.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1, this machine only)",
    )
    s.add_argument("--no-open", action="store_true", help="do not open a browser")
    s.add_argument("-o", "--output", help="save to this file instead of MISSION")
    s.add_argument("--autosave", action="store_true", help="save after every accepted edit")
    s.set_defaults(run=cmd_edit)


def _limits_flag(parser, what: str) -> None:
    parser.add_argument(
        "--limits",
        metavar="PRESET|FILE",
        help="limits preset (paper, crazyflie) or a YAML/JSON file with a "
        f"mission-style limits block: the limits {what}",
    )


def _yaw_policy_flag(parser) -> None:
    parser.add_argument(
        "--yaw-policy",
        choices=("shortest", "as-given"),
        help="waypoint yaws: the shortest turn between waypoints, or as written (warns on a "
        "step over pi); default: the mission's yaw_policy, else shortest",
    )


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (0 on success; the codes are listed in ``quadtraj --help``).
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_ERROR
    out = Output(args)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line_warning
            return args.run(args, out)
    except BrokenPipeError:  # stdout closed early (quadtraj ... | head): stop quietly
        silence_stdout()
        return 1
    except (QuadtrajError, OSError) as exc:  # e.g. "[Errno 2] No such file or directory: 'x'"
        print(f"quadtraj {args.command}: error: {cli_words(exc)}", file=sys.stderr)
        return EXIT_ERROR
