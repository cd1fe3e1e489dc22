"""``quadtraj compare MISSION|TRAJ``: minimum jerk against minimum snap, and a figure."""

from __future__ import annotations

from pathlib import Path

from .._checks import describe
from ..errors import InvalidInputError
from ..io.files import atomic_path, check_output_path
from ..io.mission_spec import thaw
from .files import load_any_trajectory
from .output import Output, file_backend, vec


def cmd_compare(args, out: Output) -> int:
    if args.figure is not None:
        check_figure_path(args.figure)
    loaded = load_any_trajectory(Path(args.mission), args)
    if loaded.mission is not None:
        result, times, name, note = _compare_mission(loaded)
    else:
        result, times, name, note = _compare_trajectory(loaded, args.mission)
    summary = result.summary()
    summary["input_kind"] = loaded.kind
    lines = [*note, f"node times {vec(times, 5)} s", *_order_lines(summary)]
    if args.figure is not None:
        save_comparison_figure(result, args.figure, name)
        summary["figure"] = str(args.figure)
        lines.append(f"wrote {args.figure}")
    out.emit(summary, lines)
    return 0


def _compare_mission(loaded):
    """Both orders through a mission's waypoints, at its node times and end conditions."""
    from ..experiments.comparison import compare_orders

    mission, planned = loaded.mission, loaded.planned
    assert planned is not None  # a loaded mission is always planned
    result = compare_orders(
        planned.waypoints,
        planned.times,
        start=thaw(mission.start),
        end=thaw(mission.end),
        derivatives=thaw(mission.derivatives) or None,
        axis_names=("x", "y", "z", "yaw")[: mission.dimension],
    )
    return result, planned.times, mission.name, []


def _compare_trajectory(loaded, source):
    """Both orders through a trajectory file's breaks, with its ends' velocity and acceleration."""
    from ..experiments.comparison import compare_orders

    traj = loaded.trajectory
    if traj.dimension not in (3, 4):
        raise InvalidInputError(f"compare needs 3 or 4 axes; {source} has {traj.dimension}")
    times = traj.breaks
    ends = [{k: traj(t, k).tolist() for k in (1, 2)} for t in (times[0], times[-1])]
    result = compare_orders(
        traj(times),
        times,
        start=ends[0],
        end=ends[1],
        axis_names=("x", "y", "z", "yaw")[: traj.dimension],
    )
    note = [
        f"{source} ({loaded.kind}): compared through its {times.size} breaks, "
        "with its velocity and acceleration at both ends"
    ]
    return result, times, Path(source).stem, note


def _order_lines(summary: dict) -> list[str]:
    """Cost, peaks and overshoots of each order, then the axes where snap overshoots more."""
    lines = []
    for order in ("jerk", "snap"):
        s = summary[order]
        pk = s["peaks"]
        lines += [
            f"minimum {order}: cost {s['cost']:.6g}; peaks |v| {pk['speed']['value']:.4g}, "
            f"|a| {pk['acceleration']['value']:.4g}, |j| {pk['jerk']['value']:.4g}, "
            f"|s| {pk['snap']['value']:.4g}",
            *(
                f"  overshoot {axis:<4} per segment {vec(v)}"
                for axis, v in s["overshoot_per_piece"].items()
            ),
        ]
    more = [a for a, v in summary["snap_overshoots_more"].items() if v]
    tol = vec(summary["overshoot_tolerance"].values(), 2)
    lines.append(
        f"minimum snap overshoots more on: {', '.join(more) or 'no axis'} "
        f"(overshoots up to {tol} per axis, 1e-9 of the node spacing, count as 0)"
    )
    return lines


def save_comparison_figure(result, path, title) -> None:
    file_backend()
    import matplotlib.pyplot as plt

    from ..plotting.report import plot_comparison_grid

    fig, _ = plot_comparison_grid(result, unit="m", title=title)
    try:
        with atomic_path(path, "--figure") as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format=Path(path).suffix[1:].lower())
    finally:
        plt.close(fig)


def check_figure_path(path) -> None:
    """Refuse a --figure path matplotlib cannot write (checked before any work)."""
    check_output_path(path, "--figure")
    file_backend()
    from matplotlib.backend_bases import FigureCanvasBase

    kinds = FigureCanvasBase.get_supported_filetypes()
    suffix = Path(path).suffix[1:].lower()
    if suffix not in kinds:
        raise InvalidInputError(
            f"--figure {str(path)!r}: unknown figure type {describe(suffix)}; expected one of "
            f"{', '.join(sorted(kinds))}"
        )
