"""From mission files to the library's objects."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadtraj import PAPER_VEHICLE, GeometricController, PDController, allocate_times, plan
from quadtraj.io import MissionError, load_mission, mission_from_dict
from quadtraj.missions import (
    DEFAULT_TIME_WEIGHT,
    mission_controller,
    mission_hoops,
    mission_vehicle,
    plan_mission,
)

MISSIONS = Path(__file__).resolve().parents[1] / "examples" / "missions"


def test_fixed_and_optimised_missions_plan_like_the_library():
    fixed = load_mission(MISSIONS / "paper_nodes_0231.yaml")
    planned = plan_mission(fixed)
    direct = plan(**fixed.plan_arguments())
    np.testing.assert_array_equal(planned.trajectory.coefficients, direct.trajectory.coefficients)
    hoops = load_mission(MISSIONS / "paper_hoops.yaml")
    args = hoops.allocation_arguments()
    args["time_weight"] = args["time_weight"] or DEFAULT_TIME_WEIGHT
    np.testing.assert_allclose(plan_mission(hoops).times, allocate_times(**args).times, rtol=1e-12)
    assert len(mission_hoops(hoops, plan_mission(hoops).trajectory)) == 2


def test_heuristic_timing_uses_the_speed():
    m = mission_from_dict(
        {
            "waypoints": [[0, 0, 0], [2, 0, 0], [2, 1, 0]],
            "timing": {"mode": "heuristic", "speed": 0.5},
        }
    )
    np.testing.assert_allclose(plan_mission(m).times, [0.0, 4.0, 6.0])


def test_hoop_without_normal_faces_the_travel():
    m = mission_from_dict(
        {
            "waypoints": [[0, 0, 0], [2, 0, 0]],
            "timing": {"mode": "fixed", "times": [0, 2]},
            "hoops": [{"center": [1, 0, 0], "radius": 0.3}],
        }
    )
    (hoop,) = mission_hoops(m, plan_mission(m).trajectory)
    np.testing.assert_allclose(np.abs(hoop.normal), [1.0, 0.0, 0.0], atol=1e-9)


def test_hoop_without_normal_at_a_rest_point_raises():
    m = mission_from_dict(
        {
            "waypoints": [[0, 0, 0], [2, 0, 0]],
            "timing": {"mode": "fixed", "times": [0, 2]},
            "hoops": [{"center": [1, 0, 0], "radius": 0.3}, {"center": [-1, 0, 0], "radius": 0.3}],
        }
    )
    with pytest.raises(MissionError, match=r"hoops\[1\]: no `normal` given .* at rest .*t=0 s"):
        mission_hoops(m, plan_mission(m).trajectory)


def test_vehicle_and_controller_specs():
    base = {"waypoints": [[0, 0, 0], [1, 0, 0]], "times": [0, 1]}
    assert mission_vehicle(mission_from_dict(base)) is PAPER_VEHICLE
    heavy = mission_vehicle(
        mission_from_dict({**base, "vehicle": {"preset": "paper", "mass": 0.3}})
    )
    assert heavy.mass == 0.3
    with pytest.raises(MissionError, match="preset: expected one of"):
        mission_vehicle(mission_from_dict({**base, "vehicle": {"preset": "hummingbird"}}))
    assert isinstance(mission_controller(mission_from_dict(base), None), PDController)
    assert isinstance(mission_controller(mission_from_dict(base), "geometric"), GeometricController)
