"""Every subcommand on a table of bad inputs: exit code 2, one line on stderr, no
traceback, nothing on stdout, and the existing output file left as it was."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from quadtraj.cli import main
from quadtraj.io.trajectory_json import read_trajectory

OLD = "OLD CONTENT\n"
GOOD = {"waypoints": [[0, 0, 1], [1, 0, 1], [1, 1, 1]], "times": [0, 1, 2]}


def mission(d: Path, name: str = "m.yaml", **changes) -> Path:
    data = {**GOOD, **changes}
    path = d / name
    path.write_text(json.dumps(data) if name.endswith(".json") else yaml.safe_dump(data))
    return path


def text(d: Path, name: str, content: str | bytes) -> Path:
    path = d / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


def fifo(d: Path, name: str) -> Path:
    path = d / name
    os.mkfifo(path)
    return path


def bomb(levels: int = 9) -> str:
    lines = ["  a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9]"]
    lines += [f"  a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


def ring(n: int = 40) -> dict:
    angle = np.linspace(0, 2 * np.pi, n + 1)
    return {
        "waypoints": np.column_stack([np.cos(angle), np.sin(angle), 1 + 0 * angle]).tolist(),
        "times": np.arange(n + 1.0).tolist(),
    }


def plan_to(d: Path, source: Path) -> list:
    return ["plan", source, "-o", d / "out.json"]


def export(d: Path, source: Path, *extra) -> list:
    return ["export", source, "--format", "setpoints-csv", "-o", d / "out.csv", *extra]


CASES = {
    # plan: readers
    "missing mission": (lambda d: plan_to(d, d / "nope.yaml"), "not found"),
    "mission is a folder": (lambda d: plan_to(d, d), "directory"),
    "mission is a FIFO": (lambda d: plan_to(d, fifo(d, "f.yaml")), "not a regular file"),
    "invalid YAML": (
        lambda d: plan_to(d, text(d, "b.yaml", "waypoints: [[0, 0, 0]\n")),
        r"not valid YAML: line \d+, column \d+",
    ),
    "duplicate YAML key": (
        lambda d: plan_to(d, text(d, "b.yaml", yaml.safe_dump(GOOD) + "times: [0, 2, 4]\n")),
        "duplicate key 'times'",
    ),
    "duplicate JSON key": (
        lambda d: plan_to(d, text(d, "b.json", '{"times": [0, 1], "times": [0, 2]}')),
        "duplicate key 'times'",
    ),
    "alias bomb under vehicle": (
        lambda d: plan_to(d, text(d, "b.yaml", yaml.safe_dump(GOOD) + "vehicle:\n" + bomb())),
        "more than 1000000 values",
    ),
    "alias bomb under gains": (
        lambda d: plan_to(
            d,
            text(d, "b.yaml", yaml.safe_dump(GOOD) + "controller:\n type: pd\n gains:\n" + bomb()),
        ),
        "more than",
    ),
    "deep nesting": (
        lambda d: plan_to(d, text(d, "b.yaml", "waypoints: " + "[" * 5000 + "]" * 5000)),
        "deeper than 64",
    ),
    "deep JSON": (
        lambda d: plan_to(d, text(d, "b.json", "[" * 100000 + "]" * 100000)),
        "deeper than 64",
    ),
    "header-only CSV": (lambda d: plan_to(d, text(d, "w.csv", "t,x,y,z\n")), "no waypoint rows"),
    "NaN waypoint": (
        lambda d: plan_to(
            d, text(d, "b.yaml", "waypoints: [[0, 0, .nan], [1, 0, 0]]\ntimes: [0, 1]\n")
        ),
        r"waypoints\[0\]\[2\]: expected a finite number",
    ),
    "NaN in JSON": (
        lambda d: plan_to(
            d, text(d, "b.json", '{"waypoints": [[0, 0, NaN], [1, 0, 0]], "times": [0, 1]}')
        ),
        "NaN is not a JSON number",
    ),
    "bad order": (lambda d: plan_to(d, mission(d, order="abc")), "order: expected jerk, snap"),
    "not UTF-8": (lambda d: plan_to(d, text(d, "b.yaml", b"\xff\xfe\x00waypoints")), "not UTF-8"),
    "overflowing waypoints": (
        lambda d: plan_to(
            d,
            mission(
                d, waypoints=[[0, 0, 0], [1e300, 0, 0], [0, 0, 0]], times=[0, 1, 1.001], order=2
            ),
        ),
        "does not fit the durations",
    ),
    "equal bounds sum too short": (
        lambda d: plan_to(
            d, mission(d, times=None, timing={"mode": "optimize", "bounds": [1, 1], "tf": 5})
        ),
        "timing",
    ),
    # plan: outputs
    "output is the input": (
        lambda d: ["plan", mission(d, "same.json"), "-o", d / "same.json"],
        "is the input file",
    ),
    "output ends in a slash": (
        lambda d: ["plan", mission(d), "-o", str(d) + "/"],
        "names a folder",
    ),
    "output folder missing": (
        lambda d: ["plan", mission(d), "-o", d / "no" / "o.json"],
        "No such file or directory",
    ),
    # compare
    "figure type unknown": (
        lambda d: ["compare", mission(d), "--figure", d / "out.xyz"],
        "unknown figure type 'xyz'",
    ),
    "compare bad mission": (
        lambda d: ["compare", text(d, "b.yaml", "- 1\n")],
        "expected a mapping",
    ),
    # simulate
    "tilt_compensation 'false'": (
        lambda d: [
            "simulate",
            "-q",
            mission(d, controller={"type": "pd", "options": {"tilt_compensation": "false"}}),
        ],
        "tilt_compensation: expected true or false",
    ),
    "control rate 1e12": (
        lambda d: ["simulate", "-q", mission(d, simulation={"control_rate_hz": 1e12})],
        r"simulation.control_rate_hz asks for 2e\+12 control periods; at most 1000000",
    ),
    "hold for 1e12 s": (
        lambda d: [
            "simulate",
            "-q",
            mission(d, simulation={"duration": 1e12, "outside": "hold"}),
        ],
        r"simulation.duration asks for 5e\+14",
    ),
    "integrator step 1e-300": (
        lambda d: ["simulate", "-q", mission(d, simulation={"integration_step": 1e-300})],
        "simulation.integration_step asks for",
    ),
    "duration past the end": (
        lambda d: ["simulate", "-q", mission(d, simulation={"duration": 4})],
        "set simulation.outside: hold in the mission",
    ),
    "unknown controller gain": (
        lambda d: ["simulate", "-q", mission(d, controller={"type": "pd", "gains": {"kp": 1}})],
        "controller.gains.kp: unknown gain of the pd controller",
    ),
    # export
    "rate 1e9": (
        lambda d: export(d, mission(d), "--rate", "1e9"),
        r"--rate asks for 2e\+09 setpoints",
    ),
    "rate nan": (
        lambda d: export(d, mission(d), "--rate", "nan"),
        "--rate must be a positive finite number",
    ),
    "rate negative": (lambda d: export(d, mission(d), "--rate", "-1"), "--rate must be a positive"),
    "yaw nan": (lambda d: export(d, mission(d), "--yaw", "nan"), "--yaw must be finite"),
    "export onto its input": (
        lambda d: [
            "export",
            mission(d, "in.csv") if False else text(d, "out.csv", "x,y,z\n0,0,0\n1,0,0\n"),
            "--format",
            "setpoints-csv",
            "-o",
            d / "out.csv",
        ],
        "is the input file",
    ),
    "trajectory bad JSON": (
        lambda d: export(d, text(d, "t.json", '{"format": "quadtraj-trajectory", ')),
        "not valid JSON",
    ),
    "trajectory duplicate key": (
        lambda d: export(d, text(d, "t.json", '{"format": "quadtraj-trajectory", "format": "x"}')),
        "duplicate key 'format'",
    ),
    "poly4d wrong length": (
        lambda d: export(d, text(d, "t.bin", b"\x00" * 100)),
        "multiple of 132 bytes",
    ),
    "crazyflie CSV header only": (
        lambda d: export(d, text(d, "t.csv", "Duration,x^0\n")),
        "line 1",
    ),
    "device as input": (
        lambda d: export(d, Path("/dev/zero")),
        "not found|not a regular file|unknown file type",
    ),
    "FIFO as input": (lambda d: export(d, fifo(d, "t.json")), "not found|not a regular file"),
    "crazyflie capacity": (
        lambda d: ["export", mission(d, **ring()), "--format", "poly4d", "-o", d / "out.bin"],
        "pass --capacity warn to write it anyway",
    ),
    "compressed capacity": (
        lambda d: ["export", mission(d, **ring(150)), "-o", d / "out.cbin"],
        "pass --capacity warn to write it anyway",
    ),
    "log onto the input": (
        lambda d: ["simulate", "-q", mission(d), "--log", d / "m.yaml"],
        "is the input file",
    ),
    "log into a missing folder": (
        lambda d: ["simulate", "-q", mission(d), "--log", d / "no" / "f.csv"],
        "No such file or directory",
    ),
    "unknown format": (
        lambda d: ["export", mission(d), "--format", "xyz", "-o", d / "out.csv"],
        "invalid choice",
    ),
    # reproduce and usage
    "reproduce into a file": (
        lambda d: ["reproduce", "--out", text(d, "out.json", OLD)],
        "xists|ot a directory",
    ),
    "unknown subcommand": (lambda d: ["fly"], "invalid choice"),
    "missing -o": (lambda d: ["plan", mission(d)], "required"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_one_line_exit_2_and_leaves_outputs(case, tmp_path, capsys):
    build, pattern = CASES[case]
    outputs = [
        tmp_path / name for name in ("out.json", "out.csv", "out.xyz", "out.bin", "out.cbin")
    ]
    for path in outputs:
        path.write_text(OLD)
    argv = [str(a) for a in build(tmp_path)]
    before = {p: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    code = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert captured.out == "" and len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and "np.float64" not in captured.err
    assert lines[0].startswith("quadtraj") and "error:" in lines[0]
    import re

    assert re.search(pattern, lines[0]), lines[0]
    for path, content in before.items():
        assert path.read_bytes() == content, path  # inputs and old outputs untouched
    assert not [p for p in os.listdir(tmp_path) if ".tmp" in p]


def test_equal_duration_bounds_plan_from_the_command_line(tmp_path, capsys):
    source = mission(tmp_path, times=None, timing={"mode": "optimize", "bounds": [1, 1]})
    out = tmp_path / "t.json"
    assert main(["plan", str(source), "-o", str(out), "-q"]) == 0, capsys.readouterr().err
    traj = read_trajectory(out)
    np.testing.assert_allclose(traj.breaks, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(traj(traj.breaks), np.array(GOOD["waypoints"], float), atol=1e-12)
