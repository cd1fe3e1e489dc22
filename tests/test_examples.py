"""The numbered examples run, and what they print is right."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_01_paper_case(tmp_path):
    summary = load("01_plan_paper_case").main(tmp_path)
    assert summary["jerk"]["cost"] == pytest.approx(977.85033, rel=1e-6)
    assert summary["snap"]["residual"] < 1e-12
    assert (tmp_path / "01_paper_case.png").stat().st_size > 1000


def test_02_time_allocation():
    out = load("02_time_allocation").main()
    durations = np.diff(out["node_times"])
    assert np.all((durations >= 0.5 - 1e-9) & (durations <= 3.0 + 1e-9))
    assert out["status"] == "converged" and out["kkt_residual"] < 1e-5
    assert out["passes_hoop"]


def test_03_fly_helix():
    out = load("03_fly_helix").main()
    pd, geometric = out.values()
    assert max(geometric) < 1e-3 < max(pd)


def test_04_export_crazyflie(tmp_path):
    from quadtraj.io import decode_poly4d, read_crazyflie_csv

    csv, raw = load("04_export_crazyflie").main(tmp_path)
    back = read_crazyflie_csv(csv)
    assert back.num_segments == 3 and back.dimension == 4
    assert raw.stat().st_size == 3 * 132
    assert decode_poly4d(raw.read_bytes()).num_segments == 3
