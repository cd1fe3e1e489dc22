"""``quadtraj reproduce --out DIR``: the paper's Section VI, figures and report."""

from __future__ import annotations

from pathlib import Path

from .output import Output, file_backend


def cmd_reproduce(args, out: Output) -> int:
    from ..experiments.reproduce import reproduce

    file_backend()
    results = reproduce(args.out, progress=out.progress)
    folder = Path(args.out)
    summary = {
        "out": str(folder),
        "files": results["files"],
        "run": results["run"],
        "node_times": results["time_allocation"]["node_times"],
        "helix_pd_max_error_m": results["helix_pd"]["max_error_m"],
    }
    lines = [
        f"wrote {len(results['files'])} files into {folder} in "
        f"{results['run']['wall_s']:.1f} s ({results['run']['cpu_s']:.1f} s CPU)",
        f"report: {folder / 'report.md'}",
    ]
    out.emit(summary, lines)
    return 0
