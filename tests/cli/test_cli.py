"""The quadtraj command, run in process through ``main(argv)``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from quadtraj.cli import main
from quadtraj.io.formats import read_as
from quadtraj.io.mission_file import load_mission
from quadtraj.io.setpoints import read_setpoints_csv
from quadtraj.io.trajectory_json import read_trajectory, read_trajectory_document
from quadtraj.planning.hoops import Hoop
from quadtraj.planning.plan import plan

MISSIONS = Path(__file__).resolve().parents[2] / "examples" / "missions"
ALL_MISSIONS = sorted(p.name for p in MISSIONS.iterdir() if p.suffix in (".yaml", ".csv"))
FIXED = "paper_sine_cosine.yaml"


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_json(capsys, *argv) -> dict:
    code, out, err = run(capsys, *argv, "--json", "--quiet")
    assert code == 0, err
    assert err == ""
    return json.loads(out)


def write_mission(tmp_path: Path, data: dict, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def dense(traj, k: int = 0, n: int = 20001) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(traj.start_time, traj.end_time, n)
    return t, traj(t, k)


# ---------------------------------------------------------------------- plan
@pytest.mark.parametrize("name", ALL_MISSIONS)
def test_plan_writes_a_trajectory_through_the_missions_waypoints(capsys, tmp_path, name):
    out = tmp_path / "traj.json"
    summary = run_json(capsys, "plan", MISSIONS / name, "-o", out)
    traj = read_trajectory(out)
    mission = load_mission(MISSIONS / name)
    times = np.array(summary["node_times_s"])
    np.testing.assert_allclose(traj(times), mission.waypoint_array, atol=1e-9)
    assert summary["duration_s"] == pytest.approx(times[-1] - times[0])
    # the exact maxima agree with dense sampling (and are never below it)
    for k, key in ((1, "max_speed"), (2, "max_acceleration"), (3, "max_jerk")):
        _, d = dense(traj, k)
        sampled = np.linalg.norm(d[:, :3], axis=1).max()
        assert summary[key]["value"] >= sampled - 1e-9
        assert summary[key]["value"] == pytest.approx(sampled, rel=1e-4)


def test_plan_text_summary_and_yaml_output(capsys, tmp_path):
    out = tmp_path / "traj.yaml"
    code, text, err = run(capsys, "plan", MISSIONS / FIXED, "-o", out)
    assert code == 0 and err == ""
    for word in ("duration", "cost", "max speed", "max acceleration", "max jerk", str(out)):
        assert word in text
    doc = read_trajectory_document(out)
    direct = plan([[0, 0, 1], [2, 1, 0], [0, 0, -1], [-2, -1, 0]], [0, 1.5, 4.5, 6], "snap")
    np.testing.assert_allclose(
        doc.trajectory.coefficients, direct.trajectory.coefficients, rtol=1e-10, atol=1e-10
    )
    assert doc.metadata["cost"] == pytest.approx(direct.cost)
    assert yaml.safe_load(out.read_text())["format"] == "quadtraj-trajectory"


def test_plan_reports_hoop_margins_that_dense_sampling_confirms(capsys, tmp_path):
    out = tmp_path / "traj.json"
    summary = run_json(capsys, "plan", MISSIONS / "paper_hoops.yaml", "-o", out)
    hoops = summary["hoops"]
    assert hoops["passed"] and len(hoops["margins_m"]) == 2
    traj = read_trajectory(out)
    data = yaml.safe_load((MISSIONS / "paper_hoops.yaml").read_text())
    spec, vehicle_radius = data["hoops"], data["vehicle"]["radius"]
    assert hoops["vehicle_radius_m"] == vehicle_radius == 0.1  # explicit, as in the report
    t, p = dense(traj)
    for h, margin, when in zip(spec, hoops["margins_m"], hoops["times_s"], strict=True):
        hoop = Hoop(h["center"], h["normal"], h["radius"])
        side = hoop.signed_distance(p)
        i = int(np.argmin(np.abs(t - when)))
        assert np.sign(side[max(i - 2, 0)]) != np.sign(side[min(i + 2, t.size - 1)])
        assert hoop.radius - hoop.offset(p[i]) - vehicle_radius == pytest.approx(margin, abs=1e-3)


def test_plan_optimizes_the_times_of_an_optimize_mission(capsys, tmp_path):
    summary = run_json(capsys, "plan", MISSIONS / "paper_hoops.yaml", "-o", tmp_path / "t.json")
    times = np.array(summary["node_times_s"])
    assert times[0] == 0.0 and times[-1] == pytest.approx(6.0)
    assert np.all((np.diff(times) >= 1.0 - 1e-9) & (np.diff(times) <= 3.0 + 1e-9))
    w = load_mission(MISSIONS / "paper_hoops.yaml").waypoint_array
    # the optimum beats the paper's fmincon times on the same objective (Eq. 4, tf fixed)
    assert summary["cost"] < plan(w, [0.0, 1.9557, 3.0, 5.9999], "snap").cost


# ---------------------------------------------------------------------- compare
def test_compare_measures_overshoot_and_peaks_like_dense_sampling(capsys, tmp_path):
    fig = tmp_path / "cmp.png"
    s = run_json(capsys, "compare", MISSIONS / FIXED, "--figure", fig)
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    w = np.array([[0, 0, 1], [2, 1, 0], [0, 0, -1], [-2, -1, 0]], dtype=float)
    for order in ("jerk", "snap"):
        traj = plan(w, [0, 1.5, 4.5, 6], order).trajectory
        t, p = dense(traj)
        piece = np.minimum(np.searchsorted(traj.breaks, t, side="right") - 1, 2)
        for d, axis in enumerate("xyz"):
            lo = np.minimum(w[piece, d], w[piece + 1, d])
            hi = np.maximum(w[piece, d], w[piece + 1, d])
            sampled = np.maximum(0, np.maximum(p[:, d] - hi, lo - p[:, d])).max()
            assert max(s[order]["overshoot_per_piece"][axis]) == pytest.approx(sampled, abs=1e-6)
        _, v = dense(traj, 1)
        assert s[order]["peaks"]["speed"]["value"] == pytest.approx(
            np.linalg.norm(v, axis=1).max(), rel=1e-5
        )
    assert s["snap_overshoots_more"] == {"x": True, "y": True, "z": True}


def test_compare_text_names_both_orders(capsys):
    code, text, _ = run(capsys, "compare", MISSIONS / "paper_nodes_0231.yaml")
    assert code == 0
    assert "minimum jerk: cost" in text and "minimum snap: cost" in text and "overshoot" in text


# ---------------------------------------------------------------------- simulate
def test_simulate_pd_writes_figures_and_consistent_metrics(capsys, tmp_path):
    code, out, err = run(
        capsys, "simulate", MISSIONS / "paper_hoops.yaml", "--out", tmp_path, "--json"
    )
    assert code == 0
    s = json.loads(out)
    assert "[2/3]" in err  # progress on stderr, stdout stays JSON
    assert s["status"] == "completed" and s["controller"] == "pd"
    assert np.all(np.array(s["rms_error_m"]) <= np.array(s["max_error_m"]))
    assert 1e-3 < max(s["max_error_m"]) < 0.2
    for name in ("flight_3d.png", "position.png", "velocity.png", "position_error.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"


def test_geometric_controller_tracks_closer_than_pd(capsys):
    pd = run_json(capsys, "simulate", MISSIONS / "paper_hoops.yaml", "--controller", "pd")
    geo = run_json(capsys, "simulate", MISSIONS / "paper_hoops.yaml", "--controller", "geometric")
    assert geo["controller"] == "geometric" and max(geo["max_error_m"]) < 1e-3
    assert max(geo["max_error_m"]) < 0.01 * max(pd["max_error_m"])


def test_simulate_gif_on_a_short_crazyflie_mission(capsys, tmp_path):
    mission = write_mission(
        tmp_path,
        {
            "waypoints": [[0, 0, 1], [0, 0, 1]],
            "times": [0, 1],
            "vehicle": "crazyflie",
            "controller": {"type": "pd", "options": {"tilt_compensation": True}},
            "simulation": {"control_rate_hz": 250, "initial_offset": [0.02, 0, 0]},
        },
    )
    s = run_json(capsys, "simulate", mission, "--out", tmp_path / "out", "--gif")
    assert s["vehicle"] == "Crazyflie 2.x" and s["controller"] == "pd+tilt"
    # hovering with an initial offset: the largest error is the offset, at the start
    assert s["max_error_m"][0] == pytest.approx(0.02, rel=1e-9)
    assert s["max_error_time_s"][0] == 0.0 and max(s["max_error_m"][1:]) < 0.02
    assert (tmp_path / "out" / "flight.gif").read_bytes()[:6] == b"GIF89a"


# ---------------------------------------------------------------------- export
def _planned(name: str = FIXED):
    return plan(**load_mission(MISSIONS / name).plan_arguments()).trajectory


@pytest.mark.parametrize(
    ("fmt", "suffix", "atol"),
    [
        ("crazyflie-csv", ".csv", 1e-12),
        ("poly4d", ".bin", 1e-4),
        ("mav-yaml", ".yaml", 1e-9),
        ("json", ".json", 0.0),
        ("ros-json", ".json", 1e-9),
    ],
)
def test_export_round_trips_through_the_readers(capsys, tmp_path, fmt, suffix, atol):
    out = tmp_path / f"out{suffix}"
    # the paper's node times tilt its vehicle past 60 deg: exported all the same
    s = run_json(
        capsys,
        "export",
        MISSIONS / "paper_nodes_0231.yaml",
        "--format",
        fmt,
        "-o",
        out,
        "--allow-violations",
    )
    assert s["format"] == fmt and s["input_kind"] == "mission" and s["bytes"] == out.stat().st_size
    want = _planned("paper_nodes_0231.yaml")
    back = read_as(out, fmt)
    t = np.linspace(0.0, want.duration, 501)
    scale = np.abs(want(t)).max()
    np.testing.assert_allclose(
        back(t - want.start_time + back.start_time), want(t), atol=max(atol, 1e-12) * scale * 10
    )
    # and the written file is itself a valid input of export
    again = tmp_path / "again.json"
    assert run_json(capsys, "export", out, "--format", "json", "-o", again)["input_kind"] == fmt


def test_export_setpoints_in_ned(capsys, tmp_path):
    src = tmp_path / "traj.json"
    run_json(capsys, "plan", MISSIONS / FIXED, "-o", src)
    out = tmp_path / "sp.csv"
    s = run_json(
        capsys,
        "export",
        src,
        "--format",
        "setpoints-csv",
        "-o",
        out,
        "--rate",
        50,
        "--frame",
        "NED",
        "--yaw",
        0.0,
    )
    assert s["input_kind"] == "json" and s["options"]["rate_hz"] == 50
    sp = read_setpoints_csv(out)
    traj = read_trajectory(src)
    np.testing.assert_allclose(np.diff(sp.t), 0.02, atol=1e-12)
    enu = traj(sp.t)
    np.testing.assert_allclose(
        sp.position, np.column_stack([enu[:, 1], enu[:, 0], -enu[:, 2]]), atol=1e-9
    )
    # PX4's heading: that of the body x axis of quadtraj's attitude (yaw 0 ENU)
    from quadtraj.references import PolynomialReference
    from quadtraj.vehicle.flatness import flat_to_state
    from quadtraj.vehicle.params import PAPER_VEHICLE

    R = flat_to_state(PolynomialReference(traj, yaw=0.0).sample(sp.t), PAPER_VEHICLE).rotation
    heading = np.arctan2(R[:, 0, 0], R[:, 1, 0])  # (east, north) of x_B
    np.testing.assert_allclose(sp.yaw, heading, atol=1e-12)
    assert np.abs(sp.yaw - np.pi / 2).max() > 1e-3  # not the level-flight value


# ---------------------------------------------------------------------- errors
def _bad_yaml(tmp_path: Path) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text("waypoints: [[0, 0, 0], [1, 1\n", encoding="utf-8")
    return p


def _binary(tmp_path: Path) -> Path:
    p = tmp_path / "binary.json"
    p.write_bytes(b"\xff\xfe\x00\x81")
    return p


def _hover(tmp_path: Path, **extra) -> Path:
    return write_mission(tmp_path, {"waypoints": [[0, 0, 1], [1, 0, 1]], "times": [0, 1], **extra})


ERRORS = [
    (lambda tp: ["plan", tp / "missing.yaml", "-o", tp / "o.json"], "mission file not found"),
    (
        lambda tp: [
            "plan",
            write_mission(tp, {"waypoints": [[0, 0, 0], [1, 1]], "times": [0, 1]}),
            "-o",
            tp / "o.json",
        ],
        r"waypoints\[1\]: expected 3 or 4 numbers, got 2",
    ),
    (lambda tp: ["plan", _bad_yaml(tp), "-o", tp / "o.json"], "not valid YAML"),
    (
        lambda tp: [
            "plan",
            write_mission(
                tp, {"waypoints": [[0, 0, 0], [1, 1, 1]], "times": [0, 1], "colour": "red"}
            ),
            "-o",
            tp / "o.json",
        ],
        "colour",
    ),
    (
        lambda tp: ["export", MISSIONS / FIXED, "--format", "png", "-o", tp / "o"],
        "argument --format: invalid choice: 'png'",
    ),
    (
        lambda tp: ["export", tp / "none.json", "--format", "json", "-o", tp / "o.json"],
        "trajectory file not found",
    ),
    (
        lambda tp: ["export", MISSIONS / FIXED, "--format", "json", "-o", tp / "no" / "o.json"],
        "No such file or directory",
    ),
    (lambda tp: ["export", _binary(tp), "--format", "json", "-o", tp / "o.json"], "not UTF-8"),
    (
        lambda tp: [
            "export",
            MISSIONS / FIXED,
            "--format",
            "poly4d",
            "-o",
            tp / "o.bin",
            "--yaw",
            "nan",
        ],
        "yaw_if_missing",
    ),
    (lambda tp: ["simulate", MISSIONS / FIXED, "--gif"], "--gif needs --out"),
    (lambda tp: ["simulate", _hover(tp, vehicle="blimp")], "vehicle.preset: expected one of"),
    (
        lambda tp: ["simulate", _hover(tp, vehicle={"preset": "paper", "wings": 2})],
        r"vehicle\.wings: unknown parameter",
    ),
    (
        lambda tp: ["simulate", _hover(tp, controller={"type": "pd", "gains": {"kq": 1}})],
        r"controller\.gains\.kq: unknown gain of the pd controller; expected one of kd_attitude",
    ),
    # the whole mission is checked by every command, not only by simulate
    (
        lambda tp: ["plan", _hover(tp, vehicle="crazyflie3"), "-o", tp / "o.json"],
        "vehicle.preset: expected one of paper, crazyflie, crazyflie2, got 'crazyflie3'",
    ),
    (lambda tp: ["compare", _hover(tp, vehicle="crazyflie3")], "vehicle.preset: expected"),
    (
        lambda tp: [
            "export",
            _hover(tp, vehicle="crazyflie3"),
            "--format",
            "json",
            "-o",
            tp / "o.json",
        ],
        "vehicle.preset: expected",
    ),
    (
        lambda tp: [
            "plan",
            _hover(tp, controller={"type": "pd", "gains": {"kp_postion": [1] * 3}}),
            "-o",
            tp / "o.json",
        ],
        r"controller\.gains\.kp_postion: unknown gain",
    ),
    (
        lambda tp: [
            "plan",
            _hover(tp, controller={"type": "pd", "gains": {"kp_position": [1, 2]}}),
            "-o",
            tp / "o.json",
        ],
        r"controller\.gains\.kp_position: .*shape \(3,\)",
    ),
    (
        lambda tp: [
            "plan",
            _hover(tp, controller={"type": "geometric", "options": {"ff": 1}}),
            "-o",
            tp / "o.json",
        ],
        r"controller\.options\.ff: unknown option",
    ),
    (
        lambda tp: [
            "plan",
            _hover(tp, vehicle={"preset": "paper", "radius": -1}),
            "-o",
            tp / "o.json",
        ],
        r"vehicle\.radius: expected a number >= 0",
    ),
    # the output's suffix must fit what is written
    (
        lambda tp: ["plan", MISSIONS / FIXED, "-o", tp / "x.csv"],
        r"-o/--output: .*x\.csv' has suffix '\.csv'; plan writes a quadtraj trajectory file",
    ),
    (
        lambda tp: ["export", MISSIONS / FIXED, "--format", "json", "-o", tp / "x.csv"],
        r"does not end in '\.json', the suffix of format 'json'",
    ),
    (
        lambda tp: ["export", MISSIONS / FIXED, "-o", tp / "x.csv"],
        "fits crazyflie-csv and setpoints-csv; choose one",
    ),
    (lambda tp: ["plan", MISSIONS / FIXED], "the following arguments are required: -o/--output"),
    (lambda tp: ["fly", MISSIONS / FIXED], "invalid choice: 'fly'"),
]


@pytest.mark.parametrize(("argv", "pattern"), ERRORS)
def test_errors_are_one_stderr_line_and_exit_code_2(capsys, tmp_path, argv, pattern):
    import re

    code, out, err = run(capsys, *argv(tmp_path))
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("quadtraj") and "error:" in lines[0]
    assert re.search(pattern, lines[0]), lines[0]


def _circle_mission(tmp_path, n=40):
    angle = np.linspace(0, 2 * np.pi, n + 1)
    return write_mission(
        tmp_path,
        {
            "waypoints": np.column_stack([np.cos(angle), np.sin(angle), 1 + 0 * angle]).tolist(),
            "times": np.arange(n + 1.0).tolist(),
        },
    )


def test_warnings_are_one_line(capsys, tmp_path):
    n = 40  # more pieces than the 31 a stock Crazyflie holds
    mission = _circle_mission(tmp_path, n)
    code, out, err = run(
        capsys,
        "export",
        mission,
        "--format",
        "poly4d",
        "-o",
        tmp_path / "cf.bin",
        "--capacity",
        "warn",
    )
    assert code == 0 and "->" in out
    assert err.strip().splitlines() == [err.strip()] and err.startswith("quadtraj: warning:")
    assert "40 segments" in err and (tmp_path / "cf.bin").stat().st_size == n * 132
    code, _, err = run(capsys, "export", mission, "--format", "poly4d", "-o", tmp_path / "cf2.bin")
    assert code == 2 and "--capacity warn" in err and "capacity='warn'" not in err
    # a CSV is not an upload: any number of pieces, no warning
    code, out, err = run(
        capsys, "export", mission, "--format", "crazyflie-csv", "-o", tmp_path / "cf.csv"
    )
    assert code == 0 and err == "" and len((tmp_path / "cf.csv").read_text().splitlines()) == n + 1


def test_split_writes_uploads_of_at_most_31_pieces(capsys, tmp_path):
    mission = _circle_mission(tmp_path, 40)
    s = run_json(capsys, "export", mission, "-o", tmp_path / "up.bin", "--split")
    assert s["format"] == "poly4d"
    assert s["files"] == [str(tmp_path / "up_1.bin"), str(tmp_path / "up_2.bin")]
    whole = read_as(tmp_path / "up_1.bin", "poly4d"), read_as(tmp_path / "up_2.bin", "poly4d")
    assert [w.num_segments for w in whole] == [31, 9]
    code, _, err = run(
        capsys, "export", mission, "--format", "crazyflie-csv", "-o", tmp_path / "x.csv", "--split"
    )
    assert code == 2 and "--split" in err


def test_export_compressed_reads_back_within_a_millimetre(capsys, tmp_path):
    src = tmp_path / "traj.json"
    run_json(capsys, "plan", MISSIONS / FIXED, "-o", src)
    s = run_json(capsys, "export", src, "-o", tmp_path / "c.cbin")
    assert s["format"] == "crazyflie-compressed"
    traj, back = read_trajectory(src), read_as(tmp_path / "c.cbin", "crazyflie-compressed")
    t = np.linspace(0.0, traj.end_time, 501)
    assert np.abs(back(t)[:, :3] - traj(t)).max() < 1e-3
    again = run_json(
        capsys, "export", tmp_path / "c.cbin", "--format", "json", "-o", tmp_path / "again.json"
    )
    assert again["input_kind"] == "crazyflie-compressed"


def test_help_and_version_exit_zero(capsys):
    assert main(["--help"]) == 0
    assert "reproduce" in capsys.readouterr().out
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("quadtraj ")


# ---------------------------------------------------------------------- exit codes
def test_exit_code_table(capsys, tmp_path):
    """0 passed, 1 the result fails its check (files still written), 2 bad input."""
    ok = run(capsys, "plan", MISSIONS / "paper_hoops.yaml", "-o", tmp_path / "ok.json")
    assert ok[0] == 0
    missed = write_mission(
        tmp_path,
        {
            "waypoints": [[0, 0, 0], [2, 0, 0]],
            "times": [0, 2],
            "hoops": [
                {"center": [1, 0, 0], "normal": [1, 0, 0], "radius": 0.5},
                {"center": [1, 3, 0], "normal": [1, 0, 0], "radius": 0.5},
            ],
        },
    )
    code, out, _ = run(capsys, "plan", missed, "-o", tmp_path / "missed.json")
    assert code == 1 and "NOT all passed" in out
    assert read_trajectory(tmp_path / "missed.json").num_segments == 1  # still written
    # the paper's first node set with the PD controller diverges (91 m error)
    code, out, _ = run(capsys, "simulate", MISSIONS / "paper_nodes_0231.yaml", "--quiet")
    assert code == 1 and "diverged" in out
    code, _, err = run(capsys, "plan", tmp_path / "missing.yaml", "-o", tmp_path / "o.json")
    assert code == 2 and "error:" in err


def test_help_and_readme_document_the_exit_codes(capsys):
    from quadtraj.cli import EXIT_CODES

    assert sorted(EXIT_CODES) == [0, 1, 2]
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    for argv in (["--help"], ["simulate", "--help"], ["plan", "--help"]):
        code, out, _ = run(capsys, *argv)
        assert code == 0
        for k, meaning in EXIT_CODES.items():
            assert f"  {k}  {meaning}" in out
    for k in EXIT_CODES:
        assert f"| {k} |" in readme


# ---------------------------------------------------------------------- flights from files
def test_simulate_flies_an_exported_trajectory_file_with_vehicle_and_controller(capsys, tmp_path):
    from quadtraj.control.geometric import GeometricController
    from quadtraj.sim import simulate
    from quadtraj.vehicle.params import CRAZYFLIE_2

    src = tmp_path / "traj.json"
    run_json(capsys, "plan", MISSIONS / "paper_hoops.yaml", "-o", src)
    csv = tmp_path / "traj.csv"
    run_json(capsys, "export", src, "--format", "crazyflie-csv", "-o", csv)
    log = tmp_path / "flight.npz"
    s = run_json(
        capsys, "simulate", csv, "--controller", "geometric", "--vehicle", "crazyflie", "--log", log
    )
    assert s["input_kind"] == "crazyflie-csv" and s["vehicle"] == CRAZYFLIE_2.name
    assert s["controller"] == "geometric" and s["status"] == "completed"
    # the same flight run through the library
    direct = simulate(GeometricController(), read_as(csv, "crazyflie-csv"), CRAZYFLIE_2)
    np.testing.assert_allclose(s["max_error_m"], direct.metrics.max_error_m, rtol=1e-12)
    from quadtraj.io.flight_log import read_flight_log

    logged = read_flight_log(log)
    np.testing.assert_array_equal(logged["x"], direct.position[:, 0])
    assert s["files"] == [str(log)] and "max_tilt_deg" in s and "max_yaw_error_rad" in s


def test_simulate_writes_attitude_and_hoops_figures(capsys, tmp_path):
    s = run_json(
        capsys,
        "simulate",
        MISSIONS / "paper_hoops.yaml",
        "--out",
        tmp_path / "f",
        "--log",
        tmp_path / "f.csv",
    )
    names = sorted(Path(f).name for f in s["files"])
    assert names == [
        "attitude.png",
        "f.csv",
        "flight_3d.png",
        "position.png",
        "position_error.png",
        "velocity.png",
    ]
    code, _, err = run(capsys, "simulate", MISSIONS / FIXED, "--log", tmp_path / "x.txt")
    assert code == 2 and "--log" in err and ".csv or .npz" in err
