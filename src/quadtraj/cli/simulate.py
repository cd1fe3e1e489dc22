"""``quadtraj simulate MISSION|TRAJ``: one closed-loop flight, or a Monte-Carlo study."""

from __future__ import annotations

from pathlib import Path

from .._checks import describe
from ..errors import InvalidInputError
from ..io.files import atomic_path, check_output_path
from ..missions import (
    VEHICLE_PRESETS,
    mission_controller,
    mission_hoops,
    mission_simulation_options,
    mission_vehicle,
)
from ..references import PolynomialReference
from .files import LoadedTrajectory, load_any_trajectory
from .output import EXIT_CHECK_FAILED, EXIT_OK, Output, file_backend, vec


def flight_setup(args, loaded: LoadedTrajectory):
    """Vehicle, controller, simulation options and hoops for ``simulate``."""
    from ..control.geometric import GeometricController
    from ..control.pd import PDController

    mission = loaded.mission
    vehicle = VEHICLE_PRESETS[args.vehicle] if args.vehicle is not None else None
    if mission is None:
        ctl = GeometricController() if args.controller == "geometric" else PDController()
        return vehicle or VEHICLE_PRESETS["paper"], ctl, {}, []
    params = vehicle or mission_vehicle(mission)
    reference = PolynomialReference(loaded.trajectory)
    options = mission_simulation_options(mission, reference, params)
    return (
        params,
        mission_controller(mission, args.controller),
        options,
        mission_hoops(mission, loaded.trajectory),
    )


def cmd_simulate(args, out: Output) -> int:
    from ..sim import simulate
    from ..sim.attitude import attitude_history
    from .monte_carlo import check_flags

    check_flags(args)
    if args.monte_carlo is not None:
        return cmd_monte_carlo(args, out)
    _check_output_flags(args)
    loaded = load_any_trajectory(Path(args.mission), args)
    params, ctl, options, hoops = flight_setup(args, loaded)
    out.progress(
        f"[1/3] {'planned the mission' if loaded.mission else 'read'} "
        f"{args.mission} ({loaded.trajectory.num_segments} segments)"
    )
    reference = PolynomialReference(loaded.trajectory)
    out.progress(f"[2/3] flying it with the {ctl.name} controller ({params.name}) ...")
    sim = simulate(ctl, reference, params, **options)
    m = sim.metrics
    attitude = attitude_history(sim, params)
    summary = {
        "input_kind": loaded.kind,
        "controller": ctl.name,
        "vehicle": params.name,
        "status": sim.status,
        "message": sim.message,
        "flown_s": float(sim.time[-1] - sim.time[0]),
        "max_error_m": m.max_error_m.tolist(),
        "rms_error_m": m.rms_error_m.tolist(),
        "max_error_time_s": m.max_error_time_s.tolist(),
        "saturation_count": sim.saturation_count,
        **attitude.metrics(),
    }
    files = []
    if args.log is not None:
        from ..io.flight_log import write_flight_log

        files.append(str(write_flight_log(sim, args.log)))
    if args.out is not None:
        out.progress("[3/3] writing figures" + (" and the animation" if args.gif else "") + " ...")
        files += flight_files(sim, attitude, Path(args.out), args.gif, hoops)
    if files:
        summary["files"] = files
    lines = _flight_lines(ctl.name, params.name, sim, summary)
    lines += [f"wrote {f}" for f in files]
    out.emit(summary, lines)
    return EXIT_OK if sim.status == "completed" else EXIT_CHECK_FAILED


def _check_output_flags(args) -> None:
    """Refuse --gif without --out, and a --log path that cannot be written or is not .csv/.npz."""
    if args.gif and args.out is None:
        raise InvalidInputError("--gif needs --out DIR to write the animation into")
    if args.log is not None:
        check_output_path(args.log, "--log", inputs=[args.mission])
        if Path(args.log).suffix.lower() not in (".csv", ".npz"):
            raise InvalidInputError(f"--log: {describe(args.log)} must end in .csv or .npz")


def _flight_lines(controller: str, vehicle: str, sim, summary: dict) -> list[str]:
    """The flight's status, position and yaw errors, tilt and saturation, one per line."""
    m = sim.metrics
    return [
        f"{controller} on {vehicle}: {sim.status} after {summary['flown_s']:.3f} s",
        f"max error [x, y, z] {vec(m.max_error_m)} m at {vec(m.max_error_time_s)} s",
        f"rms error [x, y, z] {vec(m.rms_error_m)} m",
        f"yaw error   max {summary['max_yaw_error_rad']:.4g} rad, rms "
        f"{summary['rms_yaw_error_rad']:.4g} rad; max tilt {summary['max_tilt_deg']:.3g} deg "
        f"at {summary['max_tilt_time_s']:.3f} s",
        f"saturated control periods {sim.saturation_count}",
    ]


def cmd_monte_carlo(args, out: Output) -> int:
    from .monte_carlo import run_study

    loaded = load_any_trajectory(Path(args.mission), args)
    params, ctl, options, _ = flight_setup(args, loaded)
    out.progress(
        f"[1/2] {'planned the mission' if loaded.mission else 'read'} "
        f"{args.mission} ({loaded.trajectory.num_segments} segments)"
    )
    out.progress(
        f"[2/2] flying {args.monte_carlo} perturbed flights with the {ctl.name} "
        f"controller ({params.name}) ..."
    )
    if args.out is not None:
        file_backend()
    sim_spec = loaded.mission.simulation if loaded.mission is not None else None
    summary, lines = run_study(
        args,
        PolynomialReference(loaded.trajectory),
        ctl,
        params,
        options,
        out.quiet,
        sim_spec.seed if sim_spec is not None else None,
    )
    summary["input_kind"] = loaded.kind
    out.emit(summary, lines)
    return (
        EXIT_OK
        if summary["status_counts"]["completed"] == summary["flights"]
        else EXIT_CHECK_FAILED
    )


def flight_files(sim, attitude, folder: Path, gif: bool, hoops) -> list[str]:
    file_backend()
    import matplotlib.pyplot as plt

    from ..plotting.flight import (
        animate_flight,
        plot_attitude,
        plot_flight_3d,
        plot_position_error,
        plot_tracking,
    )

    folder.mkdir(parents=True, exist_ok=True)
    figures = {
        "flight_3d.png": plot_flight_3d(sim, hoops=hoops)[0],
        "position.png": plot_tracking(sim, "position")[0],
        "velocity.png": plot_tracking(sim, "velocity")[0],
        "position_error.png": plot_position_error(sim)[0],
        "attitude.png": plot_attitude(attitude)[0],
    }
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
