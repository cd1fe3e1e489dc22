"""A mission's ``limits`` block: parsing, round trip, resolution, and the plan summary."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from quadtraj import CRAZYFLIE_2_LIMITS, PAPER_VEHICLE_LIMITS, check_limits, read_trajectory
from quadtraj.cli import main
from quadtraj.io.mission_file import dump_mission, mission_from_dict
from quadtraj.io.mission_spec import MissionError
from quadtraj.missions import mission_limits, plan_mission

BASE = {
    "waypoints": [[0, 0, 0, 0], [1, 1, 0.5, 1], [2, 0, 1, 0], [3, 1, 0.5, 1]],
    "times": [0, 1, 2, 3],
}


def _mission(limits):
    return mission_from_dict({**BASE, "limits": limits}, source="m.yaml")


def test_preset_names_bounds_and_round_trip():
    assert mission_limits(_mission("paper")) is PAPER_VEHICLE_LIMITS
    m = _mission({"preset": "crazyflie", "max_speed": 2, "velocity_box": [1, 1, 0.5]})
    lim = mission_limits(m)
    assert lim.max_speed == 2.0 and lim.velocity_box == (1.0, 1.0, 0.5)
    assert lim.thrust_range == CRAZYFLIE_2_LIMITS.thrust_range
    assert mission_from_dict(yaml.safe_load(dump_mission(m)), source="m.yaml") == m
    alone = mission_limits(_mission({"max_tilt": 0.3, "thrust_range": [2, 15]}))
    assert alone.names == ("tilt", "thrust")
    assert mission_limits(mission_from_dict(BASE)) is None


@pytest.mark.parametrize(
    "limits, match",
    [
        ({"max_sped": 1}, r"m.yaml: limits.max_sped: unknown key"),
        ({"max_speed": "fast"}, r"m.yaml: limits.max_speed: expected a number"),
        ({"preset": "drone"}, r"m.yaml: limits.preset: expected one of paper, crazyflie"),
        ({"max_tilt": 7}, r"m.yaml: limits: `max_tilt` must lie in \(0, pi\]"),
        ({"velocity_box": [1, 1]}, r"m.yaml: limits: `velocity_box` must have shape \(3,\)"),
    ],
)
def test_bad_limits_name_the_key(limits, match):
    with pytest.raises(MissionError, match=match):
        mission_limits(_mission(limits))


def test_plan_summary_reports_the_limits(capsys, tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump({**BASE, "limits": {"preset": "crazyflie", "max_speed": 2.0}}))
    out = tmp_path / "t.json"
    assert main(["plan", str(path), "-o", str(out), "--json", "--quiet"]) == 1  # violated
    summary = json.loads(capsys.readouterr().out)["limits"]
    traj = read_trajectory(out)
    expected = check_limits(
        traj, mission_limits(mission_from_dict(yaml.safe_load(path.read_text())))
    )
    assert summary["ok"] is False and summary["ok"] == expected.ok
    for name, c in expected.checks.items():
        assert summary["checks"][name]["peak"] == pytest.approx(c.peak, rel=1e-12)
        np.testing.assert_allclose(
            np.reshape(summary["checks"][name]["violations_s"], (-1, 2)), c.violations, rtol=1e-12
        )
    assert main(["plan", str(path), "-o", str(out)]) == 1
    text = capsys.readouterr().out
    assert "VIOLATED: speed" in text and "limit 2 m/s" in text and "violated on [" in text


def test_plan_summary_without_limits_has_none(capsys, tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(BASE))
    assert main(["plan", str(path), "-o", str(tmp_path / "t.json"), "--json", "--quiet"]) == 0
    assert "limits" not in json.loads(capsys.readouterr().out)
    assert plan_mission(mission_from_dict(BASE)).trajectory.num_segments == 3
