"""Example 05 runs and what it returns is consistent with the exact checks."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from quadtraj import CRAZYFLIE_2_LIMITS, check_limits, plan

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "05_limits.py"


def test_05_limits():
    spec = importlib.util.spec_from_file_location("ex05", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = module.main()
    assert "speed" in out["violated"] and out["speed_peak"] > 2.0 and out["speed_violations"]
    assert out["stretch"] > 1 and out["stretched_duration"] == pytest.approx(3.0 * out["stretch"])
    assert out["min_time_ok"] and out["min_time_duration"] < out["stretched_duration"]
    limits = CRAZYFLIE_2_LIMITS.replace(max_speed=2.0)
    slower = plan(module.NODES, [0.0, 1.0, 2.0, 3.0]).trajectory.scale_time(
        out["stretch"] * (1 - 1e-9)
    )
    assert not check_limits(slower, limits).ok
