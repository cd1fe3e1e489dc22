"""``quadtraj simulate MISSION --monte-carlo N``: a seeded study, its table and its figure.

Private to :mod:`quadtraj.cli`, which parses the flags and prints what :func:`run_study`
returns. The study flies ``N`` perturbed starts (``--perturb KEY=VALUE``, the keys of
:data:`quadtraj.sim.monte_carlo.PERTURBATION_KEYS`) under ``--seed`` (else the
mission's ``simulation.seed``; drawn and reported when neither is given, so any study
can be run again), shows a progress bar on a
terminal's stderr, and with ``--out DIR`` writes ``monte_carlo.csv`` (one row per
flight) and ``monte_carlo.png`` (error histograms and a fan of 20 sampled paths).
"""

from __future__ import annotations

import math
import secrets
from pathlib import Path

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ..io.files import atomic_path, check_output_path
from ..io.mission_parse import SEED_LIMIT
from ..io.monte_carlo_table import write_monte_carlo_table
from ..sim.monte_carlo import MAX_FLIGHTS, PERTURBATION_KEYS, monte_carlo
from .progress import ProgressBar

#: The quantiles of the summary table and the figure.
QUANTILES = (0.05, 0.5, 0.95)
_PATHS = 20


def check_flags(args) -> None:
    """Refuse flags that do not go with ``--monte-carlo`` (or need it), before any work."""
    if args.monte_carlo is None:
        for flag, value in (("--seed", args.seed), ("--perturb", args.perturb)):
            if value is not None:
                raise InvalidInputError(f"{flag} needs --monte-carlo N")
        return
    n = args.monte_carlo
    if not 1 <= n <= MAX_FLIGHTS:
        raise InvalidInputError(f"--monte-carlo must be between 1 and {MAX_FLIGHTS}; got {n}")
    for flag, value in (("--log", args.log), ("--gif", args.gif or None)):
        if value is not None:
            raise InvalidInputError(f"{flag} is for one flight; it does not go with --monte-carlo")
    if args.seed is not None and not 0 <= args.seed <= SEED_LIMIT:
        raise InvalidInputError(f"--seed must be between 0 and {SEED_LIMIT}; got {args.seed}")
    parse_perturb(args.perturb)


def parse_perturb(items) -> dict[str, float]:
    """``["position_std=0.05", ...]`` -> ``{"position_std": 0.05}``, checked per item."""
    out: dict[str, float] = {}
    for item in items or ():
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or key not in PERTURBATION_KEYS:
            raise InvalidInputError(
                f"--perturb: expected KEY=VALUE with KEY one of {', '.join(PERTURBATION_KEYS)}; "
                f"got {describe(item)}"
            )
        try:
            value = float(text)
        except ValueError:
            raise InvalidInputError(f"--perturb {key}: not a number: {describe(text)}") from None
        if not (math.isfinite(value) and value >= 0):
            raise InvalidInputError(
                f"--perturb {key}: must be a finite number >= 0; got {describe(text)}"
            )
        if key in out:
            raise InvalidInputError(f"--perturb: {key} is given twice")
        out[key] = value
    return out


def _chunk_size(n: int) -> int:
    """About 100 progress updates, with chunks of 100 .. 1000 flights."""
    return max(1, min(n, 1000, max(100, math.ceil(n / 100))))


def run_study(
    args, reference, controller, params, options: dict, quiet: bool, mission_seed: int | None = None
) -> tuple[dict, list[str]]:
    """Fly the study; write the files; return the JSON summary and the text lines.

    The seed is ``--seed``, else ``mission_seed`` (the mission's ``simulation.seed``),
    else drawn.
    """
    if "initial_state" in options:
        raise InvalidInputError(
            "--monte-carlo: the mission's simulation.initial_offset is not used by a study; the "
            "flights start about the reference's start, scattered by --perturb position_std=..."
        )
    folder = None if args.out is None else Path(args.out)
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        for name in ("monte_carlo.csv", "monte_carlo.png"):
            check_output_path(folder / name, "--out")
    n, perturb = args.monte_carlo, parse_perturb(args.perturb)
    seed = args.seed if args.seed is not None else mission_seed
    if seed is None:
        seed = secrets.randbelow(2**32)
    bar = ProgressBar(n, "flights", enabled=None if not quiet else False)
    bar.update(0)
    try:
        study = monte_carlo(
            reference,
            controller,
            params,
            n,
            perturb=perturb,
            seed=seed,
            chunk_size=_chunk_size(n),
            paths=min(n, _PATHS) if folder else 0,
            progress=bar.update,
            **options,
        )
    finally:
        bar.close()
    summary = _summary(study, controller, params, perturb, seed)
    lines = _lines(summary)
    if folder is not None:
        files = [
            str(write_monte_carlo_table(study, folder / "monte_carlo.csv")),
            _write_figure(study, folder / "monte_carlo.png", controller, params),
        ]
        summary["files"] = files
        lines += [f"wrote {f}" for f in files]
    return summary, lines


def _summary(study, controller, params, perturb: dict, seed: int) -> dict:
    q = study.quantiles(QUANTILES)
    ok = study.status == "completed"
    counts = {
        s: int(np.count_nonzero(study.status == s)) for s in ("completed", "diverged", "crashed")
    }
    worst = {
        name: (getattr(study, name)[ok].max(axis=0).tolist() if ok.any() else [math.nan] * 3)
        for name in ("max_error_m", "rms_error_m")
    }
    return {
        "controller": controller.name,
        "vehicle": params.name,
        "flights": study.n,
        "seed": seed,
        "perturb": perturb,
        "status_counts": counts,
        "quantiles": list(QUANTILES),
        "max_error_m": {"quantiles": q["max_error_m"].tolist(), "max": worst["max_error_m"]},
        "rms_error_m": {"quantiles": q["rms_error_m"].tolist(), "max": worst["rms_error_m"]},
    }


def _lines(s: dict) -> list[str]:
    c = s["status_counts"]
    given = ", ".join(f"{k}={v:g}" for k, v in s["perturb"].items()) or "none"
    lines = [
        f"{s['controller']} on {s['vehicle']}: {s['flights']} flights (seed {s['seed']}): "
        f"{c['completed']} completed, {c['diverged']} diverged, {c['crashed']} crashed",
        f"perturb {given}",
        "errors over the completed flights [m]:",
        f"{'':>8}"
        + "".join(f"{h:>10}" for h in ("max ex", "max ey", "max ez", "rms ex", "rms ey", "rms ez")),
    ]
    rows = [
        (f"q{100 * q:g}", s["max_error_m"]["quantiles"][i] + s["rms_error_m"]["quantiles"][i])
        for i, q in enumerate(s["quantiles"])
    ]
    rows.append(("max", s["max_error_m"]["max"] + s["rms_error_m"]["max"]))
    lines += [f"{name:>8}" + "".join(f"{v:>10.4g}" for v in vals) for name, vals in rows]
    return lines


def _write_figure(study, path: Path, controller, params) -> str:
    import matplotlib.pyplot as plt

    from ..plotting.monte_carlo import plot_monte_carlo

    title = (
        f"{controller.name} on {params.name}: {study.n} flights, "
        f"{int(np.count_nonzero(study.status == 'completed'))} completed"
    )
    fig, _ = plot_monte_carlo(study, quantiles=QUANTILES, title=title)
    try:
        with atomic_path(path, "figure") as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    finally:
        plt.close(fig)
    return str(path)
