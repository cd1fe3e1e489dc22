"""quadtraj's own trajectory file (JSON/YAML) and the format registry."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from quadtraj.errors import InvalidInputError
from quadtraj.io.formats import FORMATS, export_trajectory, get_format, read_as
from quadtraj.io.trajectory_json import (
    FORMAT_VERSION,
    dumps_trajectory,
    loads_trajectory,
    read_trajectory,
    read_trajectory_document,
    trajectory_from_dict,
    trajectory_to_dict,
    write_trajectory,
)
from quadtraj.planning import plan
from quadtraj.polynomial import PiecewisePolynomial


def course() -> PiecewisePolynomial:
    nodes = np.array(
        [[0.0, 0.0, 1.0, 0.0], [2.0, 1.0, 1.5, 2.5], [0.0, 2.0, 1.0, 4.0], [-1.0, 0.5, 0.5, -3.5]]
    )
    return plan(nodes, [0.0, 1.5, 4.5, 6.0]).trajectory


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=40, deadline=None)
@given(
    values=st.lists(finite, min_size=12, max_size=12),
    step=st.floats(1e-9, 1e6),
    format=st.sampled_from(["json", "yaml"]),
)
def test_round_trip_is_bit_exact(values, step, format):
    c = np.array(values).reshape(2, 3, 2)
    traj = PiecewisePolynomial([-1.0, -1.0 + step, -1.0 + 3 * step], c, outside="hold")
    doc = loads_trajectory(dumps_trajectory(traj, format=format))
    back = doc.trajectory
    assert back.coefficients.tobytes() == traj.coefficients.tobytes()
    assert back.breaks.tobytes() == traj.breaks.tobytes()
    assert back.outside == "hold"
    assert doc.axes == ("axis0", "axis1")


def test_file_has_the_documented_fields(tmp_path):
    traj = course()
    path = tmp_path / "t.json"
    write_trajectory(
        traj,
        path,
        metadata={"order": "snap", "cost": np.float64(2.5), "times": np.array([0.0, 1.5])},
    )
    data = json.loads(path.read_text())
    assert data["format"] == "quadtraj-trajectory" and data["version"] == FORMAT_VERSION
    assert (data["degree"], data["dimension"]) == (7, 4)
    assert data["axes"] == ["x", "y", "z", "yaw"]
    assert data["outside"] == "raise"
    assert np.shape(data["coefficients"]) == (3, 8, 4)
    assert data["metadata"] == {"order": "snap", "cost": 2.5, "times": [0.0, 1.5]}
    doc = read_trajectory_document(path)
    assert doc.metadata["cost"] == 2.5
    np.testing.assert_array_equal(doc.trajectory(2.0), traj(2.0))


def test_yaml_by_suffix(tmp_path):
    path = tmp_path / "t.yaml"
    write_trajectory(course(), path, axes=["e", "n", "u", "psi"])
    data = yaml.safe_load(path.read_text())
    assert data["axes"] == ["e", "n", "u", "psi"]
    np.testing.assert_array_equal(read_trajectory(path).coefficients, course().coefficients)


def test_bad_files_are_refused_with_the_reason():
    d = trajectory_to_dict(course())
    with pytest.raises(InvalidInputError, match="version: this quadtraj reads version 1; got 2"):
        trajectory_from_dict({**d, "version": 2}, source="t.json")
    with pytest.raises(InvalidInputError, match=r"expected shape \(segments, 7, 4\) from degree 6"):
        trajectory_from_dict({**d, "degree": 6})
    with pytest.raises(InvalidInputError, match="format: expected 'quadtraj-trajectory'"):
        trajectory_from_dict({**d, "format": "other"})
    with pytest.raises(InvalidInputError, match=r"unknown keys \['extra'\]"):
        trajectory_from_dict({**d, "extra": 1})
    with pytest.raises(InvalidInputError, match=r"t\.json: .*strictly increasing"):
        trajectory_from_dict({**d, "breaks": [0, 2, 1, 3]}, source="t.json")
    with pytest.raises(InvalidInputError, match="`axes` must name 4 axes"):
        trajectory_to_dict(course(), axes=["x"])
    for bad in (0.0, "xyzw", ["x", "y", "z", 3], None.__class__):
        with pytest.raises(InvalidInputError, match="`axes` must be a list of 4 axis names"):
            trajectory_to_dict(course(), axes=bad)
    with pytest.raises(InvalidInputError, match="plain values"):
        trajectory_to_dict(course(), metadata={"f": object()})
    with pytest.raises(InvalidInputError, match=r"`metadata` must be a mapping or None; got 1\.0"):
        trajectory_to_dict(course(), metadata=1.0)
    with pytest.raises(InvalidInputError, match=r"`metadata\.cost\[1\]` must be finite .*nan"):
        trajectory_to_dict(course(), metadata={"cost": [1.0, np.float64("nan")]})
    with pytest.raises(InvalidInputError, match="neither JSON nor YAML"):
        loads_trajectory("{: [")


# ---------------------------------------------------------------------- registry
def test_registry_holds_the_eight_formats():
    assert set(FORMATS) == {
        "crazyflie-csv",
        "poly4d",
        "crazyflie-compressed",
        "setpoints-csv",
        "mav-yaml",
        "json",
        "ros-json",
        "rosbag2",
    }
    assert get_format("poly4d").binary and not get_format("json").binary


@pytest.mark.parametrize("name", ["crazyflie-csv", "poly4d", "mav-yaml", "json", "ros-json"])
def test_every_readable_format_round_trips(tmp_path, name):
    traj = course()
    fmt = get_format(name)
    path = tmp_path / f"t{fmt.suffix}"
    export_trajectory(traj, path, name)
    back = read_as(path, name)
    t = np.linspace(0.0, 6.0, 61)
    tol = 1e-5 if name == "poly4d" else 1e-9  # float32 coefficients
    np.testing.assert_allclose(back(np.minimum(t, back.end_time)), traj(t), atol=tol)


def test_setpoints_export_and_options(tmp_path):
    path = tmp_path / "sp.csv"
    export_trajectory(course(), path, "setpoints-csv", rate_hz=10.0, frame="NED")
    assert path.read_text().startswith("t[s],x_north[m]")
    assert len(path.read_text().splitlines()) == 62
    with pytest.raises(InvalidInputError, match="cannot be read back"):
        read_as(path, "setpoints-csv")
    with pytest.raises(InvalidInputError, match=r"takes the options .*got \['rate'\]"):
        export_trajectory(course(), path, "setpoints-csv", rate=10.0)
    with pytest.raises(InvalidInputError, match="`format` must be one of crazyflie-csv"):
        export_trajectory(course(), path, "csv")


# ---------------------------------------------------------------------- format detection
def test_detect_format_names_every_readable_format_and_none_for_a_mission(tmp_path):
    from quadtraj.io.formats import detect_format, formats_for_suffix
    from quadtraj.io.mission_file import dump_mission, mission_from_dict

    traj = plan(np.array([[0.0, 0, 1, 0], [1, 1, 1, 0.5], [2, 0, 1, 1]]), [0, 1, 2]).trajectory
    for name, fmt in FORMATS.items():
        if fmt.read is None or (name == "rosbag2" and not _has_rosbags()):
            continue
        path = tmp_path / f"t_{name.replace('-', '_')}{fmt.suffix}"
        export_trajectory(traj, path, name)
        assert detect_format(path) == name
    mission = tmp_path / "m.yaml"
    dump_mission(mission_from_dict({"waypoints": [[0, 0, 0], [1, 0, 0]], "times": [0, 1]}), mission)
    assert detect_format(mission) is None
    (tmp_path / "w.csv").write_text("0,0,0\n1,0,0\n")
    assert detect_format(tmp_path / "w.csv") is None
    (tmp_path / "t.txt").write_text("x")
    with pytest.raises(InvalidInputError, match=r"unknown file type '\.txt'"):
        detect_format(tmp_path / "t.txt")
    with pytest.raises(InvalidInputError, match="trajectory file not found"):
        detect_format(tmp_path / "absent.json")
    assert formats_for_suffix(".YML") == ["mav-yaml"]
    assert formats_for_suffix(".json") == ["json", "ros-json"]


def _has_rosbags() -> bool:
    import importlib.util

    return importlib.util.find_spec("rosbags") is not None
