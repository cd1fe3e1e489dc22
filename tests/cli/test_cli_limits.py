"""The command line's limits: ``check``, ``plan --limits/--scale-to-limits/--min-time`` and
the export guard, against the library's own results."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from quadtraj import (
    CRAZYFLIE_2,
    CRAZYFLIE_2_LIMITS,
    PAPER_VEHICLE,
    PAPER_VEHICLE_LIMITS,
    Limits,
    allocate_times_under_limits,
    check_limits,
    read_trajectory,
    scale_to_limits,
)
from quadtraj.cli import main
from quadtraj.io.mission_file import mission_from_dict
from quadtraj.missions import plan_mission

# 1 m steps in 0.6 s: a top speed near 3 m/s, tilts near 40 deg
FAST = {
    "waypoints": [[0, 0, 0], [1, 0.5, 0.2], [2, 0, 0.4], [3, 0.5, 0.2]],
    "times": [0, 0.6, 1.2, 1.8],
}
SLOW = {"waypoints": FAST["waypoints"], "times": [0, 3, 6, 9]}


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _write(tmp_path: Path, data: dict, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _traj(data: dict):
    return plan_mission(mission_from_dict(data)).trajectory


def _same_report(summary: dict, report) -> None:
    assert summary["ok"] == report.ok and summary["violated"] == list(report.violated)
    assert list(summary["checks"]) == list(report.checks)
    for name, c in report.checks.items():
        s = summary["checks"][name]
        assert s["peak"] == pytest.approx(c.peak, rel=1e-12, abs=1e-15)
        assert s["time_s"] == pytest.approx(c.peak_time, rel=1e-12, abs=1e-15)
        assert s["limit"] == c.limit and s["margin"] == pytest.approx(c.margin, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(np.reshape(s["violations_s"], (-1, 2)), c.violations, rtol=1e-12)


# ---------------------------------------------------------------------- check
def test_check_violated_exits_1_and_reports_what_check_limits_finds(capsys, tmp_path):
    limits = CRAZYFLIE_2_LIMITS.replace(max_speed=2.0)
    path = _write(tmp_path, {**FAST, "limits": {"preset": "crazyflie", "max_speed": 2.0}})
    code, out, err = run(capsys, "check", path, "--json", "--quiet")
    assert code == 1 and err == ""
    summary = json.loads(out)
    expected = check_limits(_traj(FAST), limits)
    assert not expected.ok and "speed" in expected.violated
    _same_report(summary["limits"], expected)
    assert summary["limits_from"] == "the mission's limits block"
    code, text, _ = run(capsys, "check", path)
    assert code == 1
    row = next(line for line in text.splitlines() if line.split()[:1] == ["speed"])
    c = expected["speed"]
    assert row.split()[1:5] == [f"{c.peak:.5g}", f"{c.peak_time:.4f}", "2", f"{c.margin:.4g}"]
    assert f"[{c.violations[0, 0]:.4f}, {c.violations[0, 1]:.4f}]" in row
    assert "VIOLATED: speed" in text


def test_check_all_met_exits_0(capsys, tmp_path):
    path = _write(tmp_path, SLOW)
    code, out, _ = run(capsys, "check", path, "--limits", "crazyflie", "--json", "-q")
    assert code == 0
    summary = json.loads(out)
    _same_report(summary["limits"], check_limits(_traj(SLOW), CRAZYFLIE_2_LIMITS))
    assert summary["limits"]["ok"] and summary["limits_from"] == "--limits"


def test_check_a_mission_without_limits_uses_its_vehicle(capsys, tmp_path):
    path = _write(tmp_path, {**FAST, "vehicle": "paper"})
    code, out, _ = run(capsys, "check", path, "--json", "-q")
    summary = json.loads(out)
    expected = check_limits(_traj(FAST), Limits.from_vehicle(PAPER_VEHICLE))
    _same_report(summary["limits"], expected)
    assert code == (0 if expected.ok else 1)


def test_check_a_trajectory_file_with_a_limits_file(capsys, tmp_path):
    traj_path = tmp_path / "t.json"
    assert main(["plan", str(_write(tmp_path, FAST)), "-o", str(traj_path), "-q"]) == 0
    capsys.readouterr()
    code, _, err = run(capsys, "check", traj_path)
    assert code == 2 and "give --limits PRESET|FILE" in err and err.count("\n") == 1
    lim = _write(tmp_path, {"limits": {"max_speed": 5.0, "max_tilt": 0.3}}, "lim.yaml")
    code, out, _ = run(capsys, "check", traj_path, "--limits", lim, "--json", "-q")
    expected = check_limits(read_trajectory(traj_path), Limits(max_speed=5.0, max_tilt=0.3))
    assert code == (0 if expected.ok else 1) and "tilt" in expected.violated
    _same_report(json.loads(out)["limits"], expected)
    # a bare block at the top level of the file is read the same way
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"max_speed": 5.0, "max_tilt": 0.3}), encoding="utf-8")
    code, again, _ = run(capsys, "check", traj_path, "--limits", bare, "--json", "-q")
    assert json.loads(again)["limits"] == json.loads(out)["limits"]


@pytest.mark.parametrize(
    ("flag", "match"),
    [
        (
            "drone",
            "--limits: 'drone' is neither a preset (paper, crazyflie, crazyflie2) nor a file",
        ),
        ("lim.yaml:max_sped", "--limits {path}: limits.max_sped: unknown key"),
        ("lim.yaml:max_tilt", "--limits {path}: limits: `max_tilt` must lie in (0, pi]"),
        ("lim.txt:", "must be a .yaml, .yml or .json file"),
    ],
)
def test_bad_limits_flag_is_one_line_exit_2(capsys, tmp_path, flag, match):
    mission = _write(tmp_path, FAST)
    if ":" in flag:
        name, key = flag.split(":")
        path = tmp_path / name
        path.write_text(yaml.safe_dump({key: 7} if key else {}), encoding="utf-8")
        flag, match = str(path), match.format(path=path)
    for argv in (
        ["check", mission],
        ["plan", mission, "-o", tmp_path / "o.json"],
        ["export", mission, "-o", tmp_path / "o.bin"],
    ):
        code, out, err = run(capsys, *argv, "--limits", flag)
        assert code == 2 and out == "" and match in err and err.count("\n") == 1
    assert not (tmp_path / "o.json").exists() and not (tmp_path / "o.bin").exists()


# ---------------------------------------------------------------------- plan
def test_plan_scale_to_limits_writes_the_stretched_trajectory(capsys, tmp_path):
    out = tmp_path / "t.json"
    code, text, _ = run(
        capsys,
        "plan",
        _write(tmp_path, FAST),
        "-o",
        out,
        "--limits",
        "crazyflie",
        "--scale-to-limits",
        "--json",
        "-q",
    )
    assert code == 0
    summary = json.loads(text)
    expected = scale_to_limits(_traj(FAST), CRAZYFLIE_2_LIMITS)
    written = read_trajectory(out)
    np.testing.assert_allclose(written.breaks, expected.trajectory.breaks, rtol=1e-12)
    np.testing.assert_allclose(written.coefficients, expected.trajectory.coefficients, rtol=1e-12)
    np.testing.assert_allclose(
        summary["node_times_s"], np.array(FAST["times"]) * expected.factor, rtol=1e-12
    )
    assert summary["limits"]["ok"] and check_limits(written, CRAZYFLIE_2_LIMITS).ok
    assert f"stretched x{expected.factor:.9g}" in summary["timing"]


def test_plan_min_time_is_faster_than_the_stretch_and_meets_the_limits(capsys, tmp_path):
    limits = Limits(max_speed=2.0, max_acceleration=6.0)
    lim = _write(tmp_path, {"limits": {"max_speed": 2.0, "max_acceleration": 6.0}}, "lim.yaml")
    out = tmp_path / "t.json"
    code, text, _ = run(
        capsys,
        "plan",
        _write(tmp_path, FAST),
        "-o",
        out,
        "--limits",
        lim,
        "--min-time",
        "--json",
        "-q",
    )
    assert code == 0
    summary = json.loads(text)
    expected = allocate_times_under_limits(np.array(FAST["waypoints"], float), limits)
    np.testing.assert_allclose(summary["node_times_s"], expected.times, rtol=1e-9)
    written = read_trajectory(out)
    assert check_limits(written, limits).ok and summary["limits"]["ok"]
    assert written.duration < scale_to_limits(_traj(FAST), limits).trajectory.duration
    code, _, err = run(
        capsys, "plan", _write(tmp_path, FAST), "-o", out, "--min-time", "--scale-to-limits"
    )
    assert code == 2 and "not allowed with argument" in err


def test_plan_with_a_violated_limits_flag_exits_1_and_still_writes(capsys, tmp_path):
    out = tmp_path / "t.json"
    code, text, _ = run(capsys, "plan", _write(tmp_path, FAST), "-o", out, "--limits", "paper")
    assert code == 1 and out.exists()
    expected = check_limits(read_trajectory(out), PAPER_VEHICLE_LIMITS)
    assert not expected.ok and f"VIOLATED: {', '.join(expected.violated)}" in text


# ---------------------------------------------------------------------- export guard
def test_export_refuses_a_violating_trajectory_naming_limit_peak_and_bound(capsys, tmp_path):
    mission = _write(tmp_path, {**FAST, "limits": {"max_speed": 2.0}})
    out = tmp_path / "t.csv"
    code, stdout, err = run(capsys, "export", mission, "--format", "crazyflie-csv", "-o", out)
    peak = check_limits(_traj(FAST), Limits(max_speed=2.0))["speed"]
    assert code == 2 and stdout == "" and err.count("\n") == 1 and not out.exists()
    assert f"speed reaches {peak.peak:.6g} m/s at t={peak.peak_time:.4f} s, bound <= 2" in err
    assert "--allow-violations" in err
    code, stdout, err = run(
        capsys,
        "export",
        mission,
        "--format",
        "crazyflie-csv",
        "-o",
        out,
        "--allow-violations",
        "--json",
        "-q",
    )
    assert code == 0 and out.exists()
    guard = json.loads(stdout)["limits"]
    assert guard["checked"] and not guard["ok"] and guard["violated"] == ["speed"]


def test_export_of_a_trajectory_file_to_a_crazyflie_format_checks_the_crazyflie_limits(
    capsys, tmp_path
):
    src = tmp_path / "t.json"
    assert main(["plan", str(_write(tmp_path, FAST)), "-o", str(src), "-q"]) == 0
    capsys.readouterr()
    report = check_limits(read_trajectory(src), CRAZYFLIE_2_LIMITS.replace(max_tilt=0.3))
    assert not report.ok
    code, _, err = run(
        capsys,
        "export",
        src,
        "-o",
        tmp_path / "t.bin",
        "--limits",
        _write(tmp_path, {"preset": "crazyflie", "max_tilt": 0.3}, "l.yaml"),
    )
    assert code == 2 and f"{report.violated[0]} reaches" in err
    # without --limits: the Crazyflie preset, which this trajectory meets
    code, stdout, _ = run(capsys, "export", src, "-o", tmp_path / "t.bin", "--json", "-q")
    guard = json.loads(stdout)["limits"]
    assert code == 0 and guard["ok"] == check_limits(read_trajectory(src), CRAZYFLIE_2_LIMITS).ok
    assert guard["limits_from"] == "the Crazyflie preset (format poly4d)"
    # a format flown by nothing known: nothing checked, and the summary says so
    code, stdout, _ = run(capsys, "export", src, "-o", tmp_path / "t.yaml")
    assert code == 0 and "limits        not checked: no vehicle is known" in stdout


def test_rotor_thrust_from_a_mission_block_checks_the_missions_vehicle(capsys, tmp_path):
    from quadtraj.planning.limit_rotors import check_rotor_thrust

    path = _write(
        tmp_path,
        {**FAST, "vehicle": "crazyflie", "limits": {"preset": "crazyflie", "rotor_thrust": True}},
    )
    code, out, _ = run(capsys, "check", path, "--json", "-q")
    rotors = json.loads(out)["limits"]["checks"]["rotor_thrust"]
    expected = check_rotor_thrust(_traj(FAST), CRAZYFLIE_2)
    assert rotors["peak"] == expected.peak and rotors["limit"] == CRAZYFLIE_2.rotor_force_max
    assert rotors["unit"] == "N" and rotors["ok"] == expected.ok
    assert code == (0 if json.loads(out)["limits"]["ok"] else 1)
    bad = _write(tmp_path, {**FAST, "limits": {"rotor_thrust": "yes"}}, "bad.yaml")
    code, _, err = run(capsys, "check", bad)
    assert code == 2 and "limits.rotor_thrust: expected true or false, got 'yes'" in err
