"""``quadtraj simulate MISSION --monte-carlo N``, run in process through ``main(argv)``."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

from quadtraj.cli import main
from quadtraj.cli.progress import ProgressBar
from quadtraj.io.mission_file import load_mission
from quadtraj.io.monte_carlo_table import read_monte_carlo_table
from quadtraj.missions import (
    mission_controller,
    mission_simulation_options,
    mission_vehicle,
    plan_mission,
)
from quadtraj.references import PolynomialReference
from quadtraj.sim import monte_carlo

MISSION = Path(__file__).resolve().parents[2] / "examples" / "missions" / "paper_hoops.yaml"
PERTURB = ("--perturb", "position_std=0.05", "--perturb", "mass_scale_std=0.1")


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _library_study(n: int, seed: int, perturb=None):
    """The same study through the Python API, from the mission file."""
    mission = load_mission(MISSION)
    planned = plan_mission(mission)
    ref = PolynomialReference(planned.trajectory)
    params = mission_vehicle(mission)
    options = mission_simulation_options(mission, ref, params)
    perturb = {"position_std": 0.05, "mass_scale_std": 0.1} if perturb is None else perturb
    return monte_carlo(
        ref, mission_controller(mission, None), params, n, seed=seed, perturb=perturb, **options
    )


def test_a_study_prints_its_quantiles_and_writes_the_table_and_figure(capsys, tmp_path):
    code, out, err = run(
        capsys,
        "simulate",
        MISSION,
        "--monte-carlo",
        60,
        "--seed",
        4,
        *PERTURB,
        "--out",
        tmp_path,
        "--json",
    )
    assert code == 0, err
    s = json.loads(out)
    lib = _library_study(60, 4)
    q = lib.quantiles((0.05, 0.5, 0.95))
    assert s["flights"] == 60 and s["seed"] == 4 and s["status_counts"]["completed"] == 60
    assert np.array_equal(s["max_error_m"]["quantiles"], q["max_error_m"])
    assert np.array_equal(s["rms_error_m"]["max"], lib.rms_error_m.max(axis=0))
    table = read_monte_carlo_table(tmp_path / "monte_carlo.csv")
    assert np.array_equal(
        np.column_stack([table["max_ex"], table["max_ey"], table["max_ez"]]), lib.max_error_m
    )
    assert np.array_equal(table["mass_scale"], lib.mass_scale)
    assert (tmp_path / "monte_carlo.png").read_bytes()[:4] == b"\x89PNG"
    assert "[2/2] flying 60 perturbed flights" in err
    assert "\r" not in err  # stderr is not a terminal here: no progress bar


def test_the_text_summary_is_a_quantile_table(capsys):
    code, out, _ = run(capsys, "simulate", MISSION, "--monte-carlo", 30, "--seed", 1, "--quiet")
    lines = out.splitlines()
    assert code == 0 and "30 flights (seed 1): 30 completed" in lines[0]
    assert lines[1] == "perturb none"
    table = {ln.split()[0]: [float(v) for v in ln.split()[1:]] for ln in lines[4:8]}
    lib = _library_study(30, 1, perturb={})
    q = lib.quantiles((0.05, 0.5, 0.95))
    assert list(table) == ["q5", "q50", "q95", "max"]
    assert np.allclose(table["q50"][:3], q["max_error_m"][1], rtol=1e-3, atol=0)  # 4 digits
    assert np.allclose(table["max"][3:], lib.rms_error_m.max(axis=0), rtol=1e-3, atol=0)


def test_without_a_seed_one_is_drawn_and_reported(capsys):
    code, out, _ = run(capsys, "simulate", MISSION, "--monte-carlo", 3, "--json", "--quiet")
    seed = json.loads(out)["seed"]
    assert code == 0 and isinstance(seed, int)
    again = json.loads(
        run(capsys, "simulate", MISSION, "--monte-carlo", 3, "--seed", seed, "--json", "--quiet")[1]
    )
    assert again["max_error_m"] == json.loads(out)["max_error_m"]


def _seeded_mission(tmp_path, seed) -> Path:
    text = MISSION.read_text().replace(
        "simulation:\n  outside: hold", f"simulation:\n  outside: hold\n  seed: {seed}"
    )
    assert f"seed: {seed}" in text
    path = tmp_path / "seeded.yaml"
    path.write_text(text)
    return path


def test_the_missions_seed_seeds_the_study_when_no_seed_flag_is_given(capsys, tmp_path):
    seeded = _seeded_mission(tmp_path, 7)
    code, out, _ = run(
        capsys, "simulate", seeded, "--monte-carlo", 6, *PERTURB, "--json", "--quiet"
    )
    s = json.loads(out)
    lib = _library_study(6, 7)
    assert code == 0 and s["seed"] == 7
    assert np.array_equal(s["max_error_m"]["max"], lib.max_error_m.max(axis=0))
    # --seed wins over the mission's
    code, out, _ = run(
        capsys, "simulate", seeded, "--monte-carlo", 6, "--seed", 4, *PERTURB, "--json", "--quiet"
    )
    s = json.loads(out)
    assert code == 0 and s["seed"] == 4
    assert np.array_equal(s["max_error_m"]["max"], _library_study(6, 4).max_error_m.max(axis=0))


def test_a_missions_seed_out_of_range_is_refused_naming_the_key(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", _seeded_mission(tmp_path, 2**63), "--monte-carlo", 2)
    assert code == 2 and "simulation.seed: expected an integer in [0, 9223372036854775807]" in err


def test_a_diverging_study_exits_1_and_still_writes(capsys, tmp_path):
    code, out, _ = run(
        capsys,
        "simulate",
        MISSION,
        "--monte-carlo",
        20,
        "--seed",
        2,
        "--perturb",
        "position_std=5",
        "--out",
        tmp_path,
        "--json",
        "--quiet",
    )
    s = json.loads(out)
    assert code == 1 and s["status_counts"]["completed"] < 20
    table = read_monte_carlo_table(tmp_path / "monte_carlo.csv")
    assert (table["status"] != "completed").sum() == 20 - s["status_counts"]["completed"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (("--monte-carlo", "0"), "--monte-carlo must be between 1 and 1000000; got 0"),
        (("--monte-carlo", "1000001"), "--monte-carlo must be between 1 and 1000000; got 1000001"),
        (("--monte-carlo", "ten"), "argument --monte-carlo: invalid int value: 'ten'"),
        (
            ("--monte-carlo", "5", "--perturb", "mass=0.1"),
            "--perturb: expected KEY=VALUE with KEY one of",
        ),
        (("--monte-carlo", "5", "--perturb", "position_std"), "got 'position_std'"),
        (
            ("--monte-carlo", "5", "--perturb", "position_std=big"),
            "--perturb position_std: not a number",
        ),
        (("--monte-carlo", "5", "--perturb", "position_std=-1"), "must be a finite number >= 0"),
        (
            ("--monte-carlo", "5", "--perturb", "position_std=1", "--perturb", "position_std=2"),
            "given twice",
        ),
        (("--monte-carlo", "5", "--seed", "-1"), "--seed must be between 0 and"),
        (("--monte-carlo", "5", "--log", "f.csv"), "--log is for one flight"),
        (("--monte-carlo", "5", "--gif"), "--gif is for one flight"),
        (
            (
                "--seed",
                "3",
            ),
            "--seed needs --monte-carlo N",
        ),
        (
            (
                "--perturb",
                "position_std=1",
            ),
            "--perturb needs --monte-carlo N",
        ),
    ],
)
def test_bad_monte_carlo_flags_are_one_line_errors(capsys, argv, message):
    code, out, err = run(capsys, "simulate", MISSION, *argv)
    assert code == 2 and out == ""
    assert message in err and err.count("\n") == 1, err


def test_an_initial_offset_in_the_mission_is_refused_not_dropped(capsys, tmp_path):
    text = MISSION.read_text(encoding="utf-8").replace(
        "outside: hold", "outside: hold\n  initial_offset: [0.1, 0, 0]"
    )
    mission = tmp_path / "offset.yaml"
    mission.write_text(text, encoding="utf-8")
    code, _, err = run(capsys, "simulate", mission, "--monte-carlo", 5)
    assert code == 2 and "simulation.initial_offset" in err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_bar_draws_on_a_terminal_only():
    tty = _Terminal()
    bar = ProgressBar(200, "flights", stream=tty)
    for done in (50, 200):
        bar.update(done, 200)
    bar.close()
    frames = tty.getvalue().split("\r")[1:]
    assert len(frames) == 2 and "[" + "#" * 8 + "-" * 22 + "]  25%  50/200" in frames[0]
    assert "#" * 30 + "] 100%  200/200" in frames[1] and frames[1].endswith("s\n")
    for stream, enabled in ((io.StringIO(), None), (_Terminal(), False)):  # a file; --quiet
        bar = ProgressBar(10, "flights", stream=stream, enabled=enabled)
        bar.update(10)
        bar.close()
        assert stream.getvalue() == ""
