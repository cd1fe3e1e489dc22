"""``quadtraj export TRAJ -o OUT``: a trajectory in a flight format, guarded by the limits."""

from __future__ import annotations

from pathlib import Path

from ..errors import InvalidInputError
from ..io.files import check_output_path
from ..io.formats import export_trajectory
from .files import UPLOAD_FORMATS, export_format, load_any_trajectory, output_size
from .limits import guard_export, guard_line, limits_flag
from .output import Output


def cmd_export(args, out: Output) -> int:
    fmt = export_format(args.format, args.output)
    _check_export_flags(args, fmt.name)
    flag = limits_flag(args.limits)
    loaded = load_any_trajectory(Path(args.traj))
    traj, kind = loaded.trajectory, loaded.kind
    guard = guard_export(loaded, flag, fmt.name, args.allow_violations)
    options = _export_options(args, fmt.name)
    parts, files = _parts_and_files(args, traj, fmt.name)
    for part, path in zip(parts, files, strict=True):
        export_trajectory(part, path, fmt.name, **options)
    size = sum(output_size(f) for f in files)
    summary = {
        "input": str(args.traj),
        "input_kind": kind,
        "format": fmt.name,
        "output": str(args.output),
        "pieces": traj.num_segments,
        "duration_s": traj.duration,
        "bytes": size,
        "options": options,
        "files": [str(f) for f in files],
        "limits": guard,
    }
    where = ", ".join(str(f) for f in files)
    out.emit(
        summary,
        [
            f"{args.traj} ({kind}, {traj.num_segments} segments, {traj.duration:.4f} s)"
            f" -> {where} ({fmt.name}, {size} bytes)",
            guard_line(guard),
        ],
    )
    return 0


def _check_export_flags(args, name: str) -> None:
    """Refuse an existing bag folder, an unwritable output and --split of a non-upload format."""
    if name == "rosbag2" and Path(args.output).exists():
        raise InvalidInputError(
            f"-o/--output: {args.output!r} exists; a rosbag2 bag is written as a new folder"
        )
    check_output_path(args.output, "-o/--output", inputs=[args.traj])
    if args.split and name not in UPLOAD_FORMATS:
        raise InvalidInputError(
            f"--split: only the upload formats ({', '.join(UPLOAD_FORMATS)}) are bounded by "
            f"the Crazyflie's memory; got --format {name}"
        )


def _export_options(args, name: str) -> dict:
    """The format's options from the flags given (setpoints at 100 Hz unless --rate)."""
    given = {
        "rate_hz": args.rate,
        "frame": args.frame,
        "yaw_if_missing": args.yaw,
        "capacity": args.capacity,
    }
    options = {k: v for k, v in given.items() if v is not None}
    if name == "setpoints-csv":
        options.setdefault("rate_hz", 100.0)
    return options


def _parts_and_files(args, traj, name: str) -> tuple[list, list[Path]]:
    """The trajectory and its output file, or with --split its uploads, ``OUT_1``, ``OUT_2``, ..."""
    output = Path(args.output)
    if not args.split:
        return [traj], [output]
    from ..io.crazyflie import split_uploads

    parts = split_uploads(traj, UPLOAD_FORMATS[name])
    files = [
        check_output_path(
            output.with_name(f"{output.stem}_{k}{output.suffix}"),
            "-o/--output",
            inputs=[args.traj],
        )
        for k in range(1, len(parts) + 1)
    ]
    return parts, files
