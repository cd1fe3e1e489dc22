"""Waypoint yaw: the shortest turn (quadtraj.unwrap_yaw) and the missions' yaw policy."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

import quadtraj
from quadtraj.cli import main
from quadtraj.io.mission_file import dump_mission, mission_from_dict
from quadtraj.missions import mission_waypoints, plan_mission
from quadtraj.planning.yaw import long_yaw_steps

SPIN = {"waypoints": [[0, 0, 1, 3.0], [1, 0, 1, -3.0]], "times": [0, 2]}


def _shortest_step(step: float) -> float:
    """Brute force: the step + 2 pi k of least magnitude over k in -10..10."""
    candidates = step + 2 * np.pi * np.arange(-10, 11)
    return float(candidates[np.argmin(np.abs(candidates))])


@given(st.lists(st.floats(-20, 20), min_size=1, max_size=12))
def test_unwrap_keeps_headings_and_takes_the_shortest_turns(yaws):
    out = quadtraj.unwrap_yaw(yaws)
    y = np.asarray(yaws)
    assert out[0] == y[0]
    np.testing.assert_allclose(np.cos(out), np.cos(y), atol=1e-9)
    np.testing.assert_allclose(np.sin(out), np.sin(y), atol=1e-9)
    steps = np.diff(out)
    assert np.all(np.abs(steps) <= np.pi + 1e-9)
    for s, raw in zip(steps, np.diff(y), strict=True):
        assert abs(s) == pytest.approx(abs(_shortest_step(raw)), abs=1e-9)


def test_unwrap_examples_and_errors():
    np.testing.assert_allclose(quadtraj.unwrap_yaw([3.0, -3.0]), [3.0, 2 * np.pi - 3.0])
    np.testing.assert_array_equal(quadtraj.unwrap_yaw([0.0, np.pi, 0.0]), [0.0, np.pi, 0.0])
    assert long_yaw_steps([3.0, -3.0, -2.0]).tolist() == [0]
    with pytest.raises(quadtraj.InvalidInputError, match="`yaw` must have shape"):
        quadtraj.unwrap_yaw([[0.0, 1.0]])
    with pytest.raises(quadtraj.InvalidInputError, match="`yaw` must be finite"):
        quadtraj.unwrap_yaw([0.0, np.nan])


def test_mission_plans_the_short_turn_by_default():
    mission = mission_from_dict(SPIN)
    assert mission.yaw_policy == "shortest"
    assert mission.waypoints[1][3] == -3.0  # the mission keeps what was written
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        planned = plan_mission(mission)
    turn = 2 * np.pi - 6.0
    yaw = planned.trajectory(np.array([0.0, 2.0]))[:, 3]
    np.testing.assert_allclose(yaw, [3.0, 3.0 + turn], atol=1e-12)
    # rest to rest over 2 s: the peak rate is the minimum-snap profile's 35/16 of the mean
    peak = planned.trajectory.max_norm(1, axes=[3]).value
    assert peak == pytest.approx(35 / 16 * turn / 2.0, rel=1e-9)


def test_as_given_plans_the_long_spin_and_warns():
    mission = mission_from_dict({**SPIN, "yaw_policy": "as_given"})
    with pytest.warns(UserWarning, match=r"waypoints\[1\]: yaw steps -6 rad .*more than pi"):
        planned = plan_mission(mission)
    assert planned.trajectory.max_norm(1, axes=[3]).value == pytest.approx(35 / 16 * 3.0, rel=1e-9)
    np.testing.assert_array_equal(planned.waypoints, mission.waypoint_array)


def test_yaw_policy_round_trips_and_is_checked(tmp_path):
    mission = mission_from_dict({**SPIN, "yaw_policy": "as_given"})
    assert mission_from_dict(yaml.safe_load(dump_mission(mission))) == mission
    with pytest.raises(
        quadtraj.MissionError, match="yaw_policy: expected one of shortest, as_given"
    ):
        mission_from_dict({**SPIN, "yaw_policy": "wrap"})
    np.testing.assert_array_equal(
        mission_waypoints(
            mission_from_dict({"waypoints": [[0, 0, 0], [1, 0, 0]], "times": [0, 1]})
        ),
        [[0, 0, 0], [1, 0, 0]],
    )


def test_cli_yaw_policy_flag_and_warning(tmp_path, capsys):
    path = tmp_path / "spin.yaml"
    path.write_text(yaml.safe_dump(SPIN), encoding="utf-8")
    assert main(["plan", str(path), "-o", str(tmp_path / "a.json"), "--json", "-q"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["yaw_policy"] == "shortest" and err == ""
    code = main(["plan", str(path), "-o", str(tmp_path / "b.json"), "--yaw-policy", "as-given"])
    out, err = capsys.readouterr()
    assert code == 0 and "yaw           as given" in out
    assert err.startswith("quadtraj: warning:") and "more than pi" in err
    assert len(err.strip().splitlines()) == 1
