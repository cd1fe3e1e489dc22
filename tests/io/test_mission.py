"""Mission files: the examples, every form of waypoints and timing, key-path errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from quadtraj.errors import InvalidInputError
from quadtraj.io.mission_file import (
    dump_mission,
    load_mission,
    mission_from_dict,
    mission_from_waypoint_csv,
    mission_to_dict,
)
from quadtraj.io.mission_spec import Mission, MissionError, TimingSpec
from quadtraj.planning import plan

MISSIONS = Path(__file__).parents[2] / "examples" / "missions"
EXAMPLES = sorted(MISSIONS.glob("*.yaml")) + sorted(MISSIONS.glob("*.csv"))


def base(**extra) -> dict:
    return {"waypoints": [[0, 0, 0], [1, 0, 1], [2, 1, 1]], "times": [0, 1, 2], **extra}


def fails(data, match, source="mission.yaml"):
    with pytest.raises(MissionError, match=match):
        mission_from_dict(data, source=source)


# ---------------------------------------------------------------------- examples
def test_there_are_example_missions():
    names = {p.name for p in EXAMPLES}
    assert {"paper_nodes_0231.yaml", "paper_sine_cosine.yaml", "paper_hoops.yaml"} <= names
    assert any(p.suffix == ".csv" for p in EXAMPLES)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_loads_and_survives_a_dump(path, tmp_path):
    mission = load_mission(path)
    assert mission.source == str(path)
    for suffix in (".yaml", ".json"):
        out = tmp_path / f"m{suffix}"
        dump_mission(mission, out)
        assert load_mission(out) == mission


def test_paper_nodes_case_is_eqs_9_and_10():
    m = load_mission(MISSIONS / "paper_nodes_0231.yaml")
    np.testing.assert_array_equal(m.waypoint_array, np.tile([[0.0], [2], [3], [1]], 4))
    assert m.timing == TimingSpec("fixed", times=(0.0, 1.0, 3.0, 5.0), t0=0.0)
    assert m.order == 4 and m.has_yaw and m.start == "rest" and m.end == "rest"
    traj = plan(**m.plan_arguments()).trajectory
    np.testing.assert_allclose(traj([0.0, 1.0, 3.0, 5.0]), m.waypoint_array, atol=1e-9)


def test_paper_sine_cosine_case_is_eq_11():
    m = load_mission(MISSIONS / "paper_sine_cosine.yaml")
    np.testing.assert_array_equal(m.positions.T, [[0, 2, 0, -2], [0, 1, 0, -1], [1, 0, -1, 0]])
    assert m.timing.times == (0.0, 1.5, 4.5, 6.0) and not m.has_yaw


def test_paper_hoops_case_is_section_6b():
    m = load_mission(MISSIONS / "paper_hoops.yaml")
    np.testing.assert_array_equal(m.positions[:, 0], [0.0426, 1.3905, 1.7822, 3.4758])
    np.testing.assert_array_equal(m.positions[:, 1], [-0.0743, 1.2813, 2.3309, 3.4679])
    np.testing.assert_array_equal(m.positions[:, 2], [-0.5, 0.25, 0.75, 0.0])
    t = m.timing
    assert (t.mode, t.t0, t.tf, t.k_tau) == ("optimize", 0.0, 6.0, 1.0)
    assert t.min_duration == (1.0,) * 3 and t.max_duration == (3.0,) * 3
    assert [h.center for h in m.hoops] == [(1.0, 1.0, 0.0), (3.0, 3.0, 0.5)]
    assert all(h.radius == 0.5 for h in m.hoops)
    assert m.vehicle.preset == "paper" and m.controller.type == "pd"
    assert m.controller.gains["kp_attitude"] == (75.0, 100.0, 20.0)
    with pytest.raises(MissionError, match="'optimize' timing; allocate"):
        m.plan_arguments()
    args = m.allocation_arguments()
    assert (args["time_weight"], args["total_duration"], args["start_time"]) == (1.0, 6.0, 0.0)
    np.testing.assert_array_equal(args["min_duration"], [1.0, 1.0, 1.0])
    with pytest.raises(MissionError, match="mode is 'fixed', not 'optimize'"):
        load_mission(MISSIONS / "paper_nodes_0231.yaml").allocation_arguments()


# ---------------------------------------------------------------------- forms
def test_waypoint_row_mappings_with_time_yaw_and_derivatives():
    m = mission_from_dict(
        {
            "waypoints": [
                {"position": [0, 0, 0], "yaw": 0.0, "time": 0.0},
                {"position": [1, 0, 1], "yaw": 0.5, "time": 1.0, "velocity": [1, 0, 0, 0]},
                {
                    "position": [2, 1, 1],
                    "yaw": 1.0,
                    "time": 3.0,
                    "derivatives": {"acceleration": [0, 0, 0, 0]},
                },
                {"position": [2, 2, 2], "yaw": 1.0, "time": 4.0},
            ],
            "order": "jerk",
            "end": {"velocity": "free", 2: [0, 0, 0.5, 0]},
        }
    )
    assert m.timing.times == (0.0, 1.0, 3.0, 4.0) and m.order == 3 and m.dimension == 4
    assert dict(m.derivatives) == {1: {1: (1.0, 0.0, 0.0, 0.0)}, 2: {2: (0.0,) * 4}}
    assert dict(m.end) == {1: "free", 2: (0.0, 0.0, 0.5, 0.0)}
    traj = plan(**m.plan_arguments()).trajectory
    np.testing.assert_allclose(traj(1.0, 1), [1, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(traj(3.0, 2), [0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(traj(4.0, 2), [0, 0, 0.5, 0], atol=1e-9)
    assert load_mission_text(dump_mission(m)) == m


def load_mission_text(text: str) -> Mission:
    return mission_from_dict(yaml.safe_load(text))


def test_node_derivatives_by_number_and_json_string_keys():
    m = mission_from_dict(
        json.loads(
            json.dumps(base(derivatives={1: {"1": [0.5, 0, 0]}}, start={"velocity": [0, 0, 1]}))
        )
    )
    assert dict(m.derivatives) == {1: {1: (0.5, 0.0, 0.0)}}
    assert dict(m.start) == {1: (0.0, 0.0, 1.0)}
    args = m.plan_arguments()
    traj = plan(**args).trajectory
    np.testing.assert_allclose(traj(0.0, 1), [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(traj(1.0, 1), [0.5, 0, 0], atol=1e-9)


def test_timing_modes():
    h = mission_from_dict(
        {"waypoints": [[0, 0, 0], [1, 1, 1]], "timing": {"mode": "heuristic", "speed": 2.0}}
    )
    assert h.timing == TimingSpec("heuristic", speed=2.0, t0=0.0)
    o = mission_from_dict(
        {
            "waypoints": [[0, 0, 0], [1, 1, 1], [2, 0, 0]],
            "timing": {"mode": "optimize", "min_duration": [0.5, 1.0], "max_duration": 4.0},
        }
    )
    assert o.timing.min_duration == (0.5, 1.0) and o.timing.max_duration == (4.0, 4.0)
    assert o.timing.tf is None and o.timing.k_tau == 1.0
    f = mission_from_dict(
        {"waypoints": [[0, 0, 0], [1, 1, 1]], "timing": {"mode": "fixed", "times": [2, 5]}}
    )
    assert f.timing.times == (2.0, 5.0) and f.timing.t0 == 2.0


# ---------------------------------------------------------------------- errors
def test_the_error_of_the_issue():
    data = {"waypoints": [[0, 0, 0], [1, 0, 1], [2, 1, 1], [3, 3]], "times": [0, 1, 2, 3]}
    fails(data, r"^mission\.yaml: waypoints\[3\]: expected 3 or 4 numbers, got 2$")


@pytest.mark.parametrize(
    "data, match",
    [
        ({"times": [0, 1]}, r"mission\.yaml: waypoints: missing"),
        (base(speed=3), r"mission\.yaml: speed: unknown key; expected one of version, name"),
        (base(times=[0, 1]), r"times: expected 3 times \(one per waypoint\), got 2"),
        (base(times=[0, 2, 1]), r"times\[2\]: times must be strictly increasing; 1\.0 <= 2\.0"),
        (base(times=[0, 1, "x"]), r"times\[2\]: expected a number, got 'x'"),
        (
            {"waypoints": [[0, 0, 0], [1, 1, 1, 0.5]], "times": [0, 1]},
            r"waypoints\[1\]: expected 3 numbers like waypoints\[0\]",
        ),
        ({"waypoints": [[0, 0, 0]], "times": [0]}, r"waypoints: expected at least 2 waypoints"),
        ({"waypoints": [[0, 0, 0], [1, 1, 1]]}, r"timing: no node times"),
        (base(order="crackle"), r"order: expected jerk, snap or an integer 1\.\.8, got 'crackle'"),
        (base(order=9), r"order: expected an integer in \[1, 8\], got 9"),
        (base(start="still"), r"start: expected one of rest, free, got 'still'"),
        (
            base(end={"velocity": [1, 0]}),
            r"end\.velocity: expected 3 numbers \(one per axis\), got 2",
        ),
        (base(end={"crackle": [1, 0, 0]}), r"end\.crackle: expected velocity, acceleration"),
        (base(end={4: [1, 0, 0]}), r"end\.4: derivative 4 is out of range 1\.\.3 for order 4"),
        (base(end={"snap": [1, 0, 0]}), r"end\.snap: derivative 4 is out of range 1\.\.3"),
        (
            base(derivatives={2: {"velocity": [0, 0, 0]}}),
            r"derivatives\.2: expected an integer in \[1, 1\], got 2",
        ),
        (
            {
                "waypoints": [{"position": [0, 0, 0], "velocity": [1, 0, 0]}, [1, 1, 1]],
                "times": [0, 1],
            },
            r"waypoints\[0\]: give the derivatives of the first waypoint in `start`",
        ),
        (base(timing={"mode": "optimize"}), r"times: node times are not used by timing mode"),
        (
            base(timing={"mode": "fixed", "times": [0, 1, 2]}),
            r"timing\.times: node times given twice \(also in times\)",
        ),
        (
            base(hoops=[{"center": [1, 1, 0], "radius": 0.5, "normal": [0, 0, 0]}]),
            r"hoops\[0\]\.normal: must be non-zero",
        ),
        (
            base(hoops=[{"center": [1, 1, 0], "radius": -1}]),
            r"hoops\[0\]\.radius: expected a positive number, got -1",
        ),
        (base(hoops=[{"centre": [1, 1, 0], "radius": 1}]), r"hoops\[0\]\.centre: unknown key"),
        (base(controller={"type": "lqr"}), r"controller\.type: expected one of pd, geometric"),
        (
            base(controller={"type": "pd", "gains": {"kp": [1, "a"]}}),
            r"controller\.gains\.kp\[1\]: expected a number, got 'a'",
        ),
        (base(vehicle={"preset": "paper", "mass": "heavy"}), r"vehicle\.mass: expected a number"),
        (base(vehicle={"mass-kg": 1.0}), r"vehicle\.mass-kg: expected a name"),
        (base(simulation={"duration": 0}), r"simulation\.duration: expected a positive number"),
        (base(simulation={"outside": "loop"}), r"simulation\.outside: expected one of hold"),
        (base(simulation={"rate": 100}), r"simulation\.rate: unknown key"),
        (base(version=2), r"version: this quadtraj reads mission version 1"),
    ],
)
def test_errors_name_the_file_and_key_path(data, match):
    fails(data, match)


def test_optimizer_bounds_that_cannot_be_met():
    wp = [[0, 0, 0], [1, 1, 1], [2, 0, 0], [3, 1, 1]]
    fails(
        {"waypoints": wp, "timing": {"mode": "optimize", "tf": 2, "bounds": [1, 3]}},
        r"timing\.bounds: the minima add up to 3\.0 s, more than tf - t0 = 2\.0 s",
    )
    fails(
        {"waypoints": wp, "timing": {"mode": "optimize", "tf": 10, "bounds": [1, 3]}},
        r"timing\.bounds: the maxima add up to 9\.0 s, less than tf - t0 = 10\.0 s",
    )
    fails(
        {"waypoints": wp, "timing": {"mode": "optimize", "bounds": [3, 1]}},
        r"timing\.bounds: segment 0: minimum 3\.0 s exceeds maximum 1\.0 s",
    )
    fails(
        {"waypoints": wp, "timing": {"mode": "optimize", "bounds": [0, 1]}},
        r"timing\.bounds: segment durations must be positive",
    )
    fails(
        {"waypoints": wp, "timing": {"mode": "optimize", "tf": -1}},
        r"timing\.tf: must exceed t0=0\.0",
    )
    fails(
        {"waypoints": wp, "timing": {"mode": "heuristic", "speed": 0}},
        r"timing\.speed: expected a positive number, got 0",
    )


def test_yaml_exponents_are_numbers_and_arrays_are_accepted(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(
        "waypoints: [[0, 0, 0], [1e-3, 0, 2E+1]]\ntiming: {mode: heuristic, speed: 5e-1}\n"
    )
    m = load_mission(path)
    assert m.waypoints[1] == (1e-3, 0.0, 20.0) and m.timing.speed == 0.5
    path.write_text("waypoints: [[0, 0, 0], [1, 0, 2]]\ntimes: [0, '1']\n")
    with pytest.raises(MissionError, match=r"times\[1\]: expected a number, got '1'"):
        load_mission(path)
    m2 = mission_from_dict({"waypoints": np.eye(3), "times": np.arange(3.0)})
    assert m2.waypoints[2] == (0.0, 0.0, 1.0) and m2.timing.times == (0.0, 1.0, 2.0)


def test_time_on_some_waypoints_only():
    fails(
        {"waypoints": [{"position": [0, 0, 0], "time": 0}, {"position": [1, 0, 0]}]},
        r"waypoints\[1\]: `time` must be given for every waypoint or none",
    )


def test_bad_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("waypoints: [[0, 0, 0]\n")
    with pytest.raises(MissionError, match=r"bad\.yaml: not valid YAML"):
        load_mission(bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(MissionError, match=r"bad\.yaml: expected a mapping, got list"):
        load_mission(bad)
    with pytest.raises(InvalidInputError, match="not found"):
        load_mission(tmp_path / "missing.yaml")
    assert issubclass(MissionError, InvalidInputError) and issubclass(MissionError, ValueError)


# ---------------------------------------------------------------------- CSV
def test_crazyflie_waypoint_csv_without_header_is_timed_by_speed():
    m = load_mission(MISSIONS / "crazyflie_waypoints.csv")
    assert m.dimension == 3 and m.timing == TimingSpec("heuristic", speed=1.0, t0=0.0)
    np.testing.assert_array_equal(m.positions[1], [1.0, 0.0, 1.0])
    m2 = mission_from_waypoint_csv("0,0,1\n1,1,1\n", speed=0.5)
    assert m2.timing.speed == 0.5


def test_timed_waypoint_csv_with_header():
    m = load_mission(MISSIONS / "crazyflie_timed_waypoints.csv")
    assert m.has_yaw and m.timing.times == (0.0, 2.0, 4.0, 6.0, 8.0)
    np.testing.assert_allclose(m.waypoint_array[2], [1.0, 1.0, 1.0, np.pi / 2])
    shuffled = mission_from_waypoint_csv("z,t,x,y\n1,0,5,6\n2,1,7,8\n")
    assert shuffled.waypoints == ((5.0, 6.0, 1.0), (7.0, 8.0, 2.0))
    assert shuffled.timing.times == (0.0, 1.0)


def test_waypoint_csv_errors():
    with pytest.raises(MissionError, match=r"w\.csv: line 2: expected 3 numbers, got 2"):
        mission_from_waypoint_csv("0,0,1\n1,1\n", source="w.csv")
    with pytest.raises(MissionError, match="a header line is needed"):
        mission_from_waypoint_csv("0,0,0,1\n1,1,1,1\n")
    with pytest.raises(MissionError, match="line 1: the header must name columns"):
        mission_from_waypoint_csv("t,x,y,w\n0,0,0,0\n1,1,1,1\n")
    with pytest.raises(MissionError, match="times must be strictly increasing"):
        mission_from_waypoint_csv("t,x,y,z\n0,0,0,0\n0,1,1,1\n")


def test_dump_is_canonical_and_complete():
    m = load_mission(MISSIONS / "paper_hoops.yaml")
    d = mission_to_dict(m)
    assert d["timing"]["min_duration"] == [1.0, 1.0, 1.0]
    assert d["hoops"][1] == {
        "name": "hoop2",
        "center": [3.0, 3.0, 0.5],
        "radius": 0.5,
        "normal": [0.843, 0.39, -0.371],
    }
    assert mission_from_dict(json.loads(dump_mission(m, format="json"))) == m
    with pytest.raises(InvalidInputError, match="`format` must be 'yaml' or 'json'"):
        dump_mission(m, format="toml")
