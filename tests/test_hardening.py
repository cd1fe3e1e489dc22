"""Regression tests of the hardening: each bad input raises a named, one-line error.

Grouped as the classes of failure they guard against: unverified outputs, lax array
reading, leaked numpy warnings, unbounded counts, readers, writers, argument handling,
the value type's invariants, and messages.
"""

from __future__ import annotations

import copy
import os
import pickle
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import quadtraj
from quadtraj import (
    PAPER_VEHICLE,
    HelixReference,
    Hoop,
    InvalidInputError,
    NumericalError,
    PiecewisePolynomial,
    QuadtrajError,
    allocate_times,
    load_mission,
    plan,
    plan_batch,
    simulate,
)
from quadtraj._checks import scaled_norm
from quadtraj.control.pd import PDController, PDGains
from quadtraj.io import files as io_files
from quadtraj.io.mission_file import mission_from_dict, mission_from_waypoint_csv
from quadtraj.io.mission_spec import MissionError
from quadtraj.io.setpoints import parse_setpoints_csv, sample_setpoints, setpoints_header
from quadtraj.missions import mission_controller
from quadtraj.sim.batch import perturbed_initial_states
from quadtraj.vehicle.rotations import quat_to_rotation


def one_line(exc_info) -> str:
    text = str(exc_info.value)
    assert "\n" not in text and "np.float64" not in text, text
    return text


@pytest.fixture(scope="module")
def line():
    """x(t) = 1 + t + t**2 + t**3 on two axes over [0, 2] (two pieces)."""
    return PiecewisePolynomial([0.0, 1.0, 2.0], np.ones((2, 4, 2)))


@pytest.fixture(scope="module")
def hover_line():
    return plan([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]], [0.0, 1.0], "snap").trajectory


# ---------------------------------------------------------------------- 1. outputs
@pytest.mark.parametrize(
    ("waypoints", "times", "order"),
    [
        ([[0.0], [1e300], [0.0]], [0, 1, 1.001], 2),
        ([[0, 0, 0], [1e200, 2e200, 3e200], [2e200, 0, 1e200]], [0, 1, 2], "snap"),
    ],
)
def test_overflowing_plans_raise_naming_the_scale(waypoints, times, order):
    with pytest.raises(NumericalError, match=r"waypoint scale.* does not fit the durations") as e:
        plan(waypoints, times, order)
    one_line(e)
    w = np.asarray(waypoints, dtype=float)
    with pytest.raises(NumericalError, match="waypoint scale"):
        plan_batch(np.stack([w, w]), times, order)


def test_a_plan_at_a_large_but_representable_scale_is_returned_exactly():
    w = np.array([[0.0], [1e100], [3e100]])
    res = plan(w, [0.0, 1.0, 2.0], "jerk")
    np.testing.assert_allclose(res.trajectory([0.0, 1.0, 2.0]), w, rtol=1e-12)
    unit = plan(w / 1e100, [0.0, 1.0, 2.0], "jerk")
    np.testing.assert_allclose(res.cost, unit.cost * 1e200, rtol=1e-12)  # cost is quadratic


# ---------------------------------------------------------------------- 2. arrays
@pytest.mark.parametrize(
    ("value", "what"),
    [
        (np.array([[1 + 1j], [2 + 1j]]), "complex"),
        ([[1.0], [2 + 0j]], "complex"),
        (np.array([[True], [False]]), "booleans"),
        ([[True], [2.0]], "booleans"),
        (np.ma.masked_array([[1.0], [2.0]], mask=[[0], [1]]), "masked"),
        ([["1"], ["2"]], "array of numbers"),
    ],
)
def test_complex_bool_masked_and_text_arrays_are_refused_by_name(value, what):
    with pytest.raises(InvalidInputError, match=f"`waypoints` .*{what}") as e:
        plan(value, [0.0, 1.0])
    one_line(e)


def test_every_array_argument_uses_the_strict_check():
    with pytest.raises(InvalidInputError, match=r"`normal` .*complex"):
        Hoop([0, 0, 0], [1j, 0, 1], 1.0)
    with pytest.raises(InvalidInputError, match=r"`center` .*booleans"):
        Hoop([True, 0, 0], [0, 0, 1], 1.0)
    with pytest.raises(InvalidInputError, match=r"`coefficients` .*complex"):
        PiecewisePolynomial([0, 1], np.ones((1, 2, 1)) * (1 + 1j))
    with pytest.raises(InvalidInputError, match=r"`times` .*masked"):
        plan([[0.0], [1.0]], np.ma.masked_array([0.0, 1.0]))
    with pytest.raises(InvalidInputError, match="`radius`"):
        Hoop([0, 0, 0], [0, 0, 1], True)


# ---------------------------------------------------------------------- 3. warnings
def test_norms_are_scaled():
    v = np.array([[1e300, 1e300, 0.0], [1e-300, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(scaled_norm(v, axis=1), [np.sqrt(2) * 1e300, 1e-300, 5.0, 0.0])


def test_huge_hoop_normal_is_normalised_with_a_finite_basis():
    hoop = Hoop([0, 0, 0], [1e300, 1e300, 0], 1.0)
    np.testing.assert_allclose(hoop.normal, [2**-0.5, 2**-0.5, 0.0])
    basis = hoop.basis
    np.testing.assert_allclose(basis @ basis.T, np.eye(2), atol=1e-15)
    np.testing.assert_allclose(basis @ hoop.normal, 0.0, atol=1e-15)


def test_huge_quaternion_normalises_to_a_rotation():
    R = quat_to_rotation([0.0, 0.0, 1e300, 1e300])  # 90 degrees about z
    np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_the_test_suite_turns_runtime_warnings_into_errors():
    with pytest.raises(RuntimeWarning):
        np.float64(1e300) * np.float64(1e300)


# ---------------------------------------------------------------------- 4. counts
@pytest.fixture(scope="module")
def pd():
    return PDController(PDGains())


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"integration_step": 1e-300}, r"`integration_step` asks for 2e\+297 .*at most 10000000"),
        (
            {"control_rate": 1e12},
            r"`control_rate` asks for 1e\+12 control periods; at most 1000000",
        ),
        ({"duration": 1e12, "outside": "hold"}, r"`duration` asks for 5e\+14 .*at most 1000000"),
    ],
)
def test_simulation_counts_are_bounded(pd, hover_line, kwargs, pattern):
    with pytest.raises(InvalidInputError, match=pattern):
        simulate(pd, hover_line, PAPER_VEHICLE, **kwargs)


def test_setpoint_and_helix_counts_are_bounded(hover_line):
    with pytest.raises(InvalidInputError, match=r"`rate_hz` asks for 1e\+09 setpoints"):
        sample_setpoints(hover_line, 1e9)
    with pytest.raises(InvalidInputError, match="`duration` must be between"):
        HelixReference(duration=1e300)
    helix = HelixReference(duration=1e6)
    assert np.isfinite(helix.sample([0.0, 5e5, 1e6]).stacked()).all()


class _BadReference:
    def __init__(self, start, end):
        self.start_time, self.end_time = start, end

    def sample(self, t):  # pragma: no cover - never reached
        raise AssertionError


@pytest.mark.parametrize(
    ("start", "end", "label"),
    [
        (0.0, np.inf, "end_time"),
        (np.nan, 1.0, "start_time"),
        (1.0, 1.0, "end_time"),
    ],
)
def test_reference_time_ranges_must_be_finite(pd, start, end, label):
    with pytest.raises(InvalidInputError, match=f"`reference.{label}`"):
        simulate(pd, _BadReference(start, end), PAPER_VEHICLE)


# ---------------------------------------------------------------------- 5. readers
def test_deep_nesting_is_refused_with_the_limit():
    deep = "[" * 100_000 + "]" * 100_000
    with pytest.raises(InvalidInputError, match=f"deeper than {io_files.MAX_DEPTH}"):
        io_files.load_json(deep, "d.json")
    with pytest.raises(InvalidInputError, match=f"deeper than {io_files.MAX_DEPTH}"):
        io_files.load_yaml(deep, "d.yaml")
    ok = "[" * io_files.MAX_DEPTH + "]" * io_files.MAX_DEPTH
    assert io_files.load_json(ok) is not None and io_files.load_yaml(ok) is not None


def alias_bomb(levels: int = 9, width: int = 9) -> str:
    lines = ["a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


def test_alias_bombs_are_refused_before_they_are_walked(tmp_path):
    with pytest.raises(InvalidInputError, match=f"more than {io_files.MAX_NODES} values"):
        io_files.load_yaml(alias_bomb())
    mission = tmp_path / "bomb.yaml"
    mission.write_text(
        "waypoints: [[0, 0, 0], [1, 0, 0]]\ntimes: [0, 1]\nvehicle:\n"
        + textwrap.indent(alias_bomb(), "  ")
    )
    with pytest.raises(MissionError, match="more than"):
        load_mission(mission)
    small = io_files.load_yaml(alias_bomb(levels=3, width=3))
    assert small["a2"] == [[list(range(1, 10))] * 3] * 3


def test_fifos_and_devices_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "m.yaml"
    os.mkfifo(fifo)
    with pytest.raises(InvalidInputError, match="not a regular file"):
        load_mission(fifo)
    if os.path.exists("/dev/zero"):
        with pytest.raises(InvalidInputError, match="not a regular file"):
            io_files.read_bytes("/dev/zero", "poly4d")
    with pytest.raises(InvalidInputError, match="is a directory"):
        load_mission(tmp_path)


def test_file_size_is_bounded(tmp_path):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:
        f.truncate(io_files.MAX_FILE_BYTES + 1)  # sparse: no disk used
    with pytest.raises(InvalidInputError, match=f"at most {io_files.MAX_FILE_BYTES} are read"):
        load_mission(big)


def test_duplicate_keys_are_refused(tmp_path):
    with pytest.raises(InvalidInputError, match="duplicate key 'a'"):
        io_files.load_json('{"a": 1, "a": 2}')
    with pytest.raises(InvalidInputError, match="line 2: duplicate key 'a'"):
        io_files.load_yaml("a: 1\na: 2\n")
    merged = io_files.load_yaml("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  y: 3\n")
    assert merged["d"] == {"x": 1, "y": 3}  # a merge key may be overridden
    m = tmp_path / "m.json"
    m.write_text('{"waypoints": [[0, 0, 0], [1, 0, 0]], "times": [0, 1], "times": [0, 2]}')
    with pytest.raises(MissionError, match="duplicate key 'times'"):
        load_mission(m)


def test_yaml_errors_are_one_line_without_marks():
    with pytest.raises(InvalidInputError) as e:
        io_files.load_yaml("a: [1, 2\nb: 3\n", "m.yaml")
    assert re.fullmatch(r"m\.yaml: not valid YAML: line \d+, column \d+: .*", one_line(e))


def test_header_only_waypoint_csv_is_refused():
    with pytest.raises(MissionError, match="no waypoint rows"):
        mission_from_waypoint_csv("t,x,y,z\n", source="w.csv")


@pytest.mark.parametrize("value", ["false", "no", "true", 0, 1])
def test_mission_booleans_are_strict(value):
    m = mission_from_dict(
        {
            "waypoints": [[0, 0, 0], [1, 0, 0]],
            "times": [0, 1],
            "controller": {"type": "pd", "options": {"tilt_compensation": value}},
        }
    )
    with pytest.raises(MissionError, match="tilt_compensation: expected true or false"):
        mission_controller(m, None)


def test_mission_boolean_true_and_false_are_read():
    for value in (True, False):
        m = mission_from_dict(
            {
                "waypoints": [[0, 0, 0], [1, 0, 0]],
                "times": [0, 1],
                "controller": {"type": "pd", "options": {"tilt_compensation": value}},
            }
        )
        assert mission_controller(m, None).tilt_compensation is value


@pytest.mark.parametrize(
    ("times", "pattern"),
    [
        ([0.0, float("nan")], "not finite"),
        ([0.0, 1.0, 0.5], "strictly increasing"),
        ([0.0, 0.0], "strictly increasing"),
    ],
)
def test_setpoint_files_need_finite_increasing_times(times, pattern):
    rows = [",".join([repr(t)] + ["0.0"] * 11) for t in times]
    with pytest.raises(InvalidInputError, match=pattern):
        parse_setpoints_csv("\n".join([setpoints_header("ENU"), *rows]) + "\n")


# ---------------------------------------------------------------------- 6. writers
def test_output_paths_that_are_folders_or_the_input_are_refused(tmp_path, line):
    with pytest.raises(InvalidInputError, match="names a folder"):
        quadtraj.write_trajectory(line, str(tmp_path) + "/")
    with pytest.raises(InvalidInputError, match="names a folder"):
        quadtraj.write_trajectory(line, tmp_path)
    src = tmp_path / "a.json"
    src.write_text("{}")
    with pytest.raises(InvalidInputError, match="is the input file"):
        io_files.check_output_path(tmp_path / "." / "a.json", inputs=[src])


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, line):
    out = tmp_path / "t.json"
    out.write_text("OLD\n")

    class Boom(Exception):
        pass

    with pytest.raises(Boom), io_files.atomic_path(out) as tmp:
        tmp.write_text("partial")
        raise Boom
    assert out.read_text() == "OLD\n" and sorted(os.listdir(tmp_path)) == ["t.json"]
    quadtraj.write_trajectory(line, out)
    assert quadtraj.read_trajectory(out) == line


_FSIZE_SCRIPT = r"""
import os, resource, signal, sys
from pathlib import Path
import numpy as np
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write beyond the limit then fails with EFBIG
from quadtraj import PiecewisePolynomial, export_trajectory
from quadtraj import PDController, PAPER_VEHICLE, plan, simulate
from quadtraj.cli import main
from quadtraj.io.flight_log import write_flight_log
from quadtraj.io.mission_file import dump_mission, load_mission
folder = Path(sys.argv[1])
rng = np.random.default_rng(0)
traj = PiecewisePolynomial(np.arange(31.0), rng.normal(size=(30, 8, 4)))
smooth = plan(rng.normal(size=(61, 4)), np.arange(61.0)).trajectory  # compressed needs continuity
flight = simulate(PDController(), plan([[0, 0, 1], [1, 0, 1]], [0, 1]).trajectory, PAPER_VEHICLE,
                  control_rate=100.0)
mission = load_mission(folder / "mission.yaml")
jobs = {f"out-{name}": (lambda p, n=name: export_trajectory(traj, p, n)) for name in
        ("crazyflie-csv", "poly4d", "setpoints-csv", "mav-yaml", "json", "ros-json")}
jobs["out-crazyflie-compressed"] = lambda p: export_trajectory(smooth, p, "crazyflie-compressed")
jobs["out-log.csv"] = lambda p: write_flight_log(flight, p)
jobs["out-log.npz"] = lambda p: write_flight_log(flight, p)
jobs["out-mission.yaml"] = lambda p: dump_mission(mission, p)
for name in jobs:
    (folder / name).write_text("OLD\n")
(folder / "cli.json").write_text("OLD\n")
(folder / "naive.txt").write_text("OLD\n")
limit = 2000
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
for name, job in jobs.items():
    try:
        job(folder / name)
    except OSError as exc:
        print(name, "failed", exc.errno)
code = main(["plan", str(folder / "mission.yaml"), "-o", str(folder / "cli.json"), "-q"])
print("cli", code)
try:  # what a plain write does under the same limit: truncates, then fails midway
    (folder / "naive.txt").write_text("x" * 5000)
except OSError:
    print("naive failed")
"""


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX resource limits")
def test_writes_under_a_file_size_limit_keep_the_old_file(tmp_path):
    n = 60
    angle = np.linspace(0, 2 * np.pi, n + 1)
    wp = np.column_stack([np.cos(angle), np.sin(angle), 1 + 0 * angle]).tolist()
    (tmp_path / "mission.yaml").write_text(
        f"waypoints: {wp}\ntimes: {np.arange(n + 1.0).tolist()}\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", _FSIZE_SCRIPT, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert sum(ln.endswith("failed 27") for ln in lines) == 10, run.stdout  # EFBIG each time
    assert "cli 2" in lines and "naive failed" in lines
    assert "error:" in run.stderr and "Traceback" not in run.stderr
    for name in os.listdir(tmp_path):
        if name.startswith("out-") or name == "cli.json":
            assert (tmp_path / name).read_text() == "OLD\n", name
    naive = (tmp_path / "naive.txt").read_text()
    assert naive != "OLD\n" and 0 < len(naive) < 5000  # the failure the helper prevents
    assert not [p for p in os.listdir(tmp_path) if ".tmp" in p]


# ---------------------------------------------------------------------- 7. arguments
@pytest.mark.parametrize(
    ("call", "pattern"),
    [
        (
            lambda L: plan([[0.0], [1.0], [2.0]], [0, 1, 2], derivatives="abc"),
            "`derivatives` must be a mapping",
        ),
        (
            lambda L: plan([[0.0], [1.0], [2.0]], [0, 1, 2], derivatives=np.array([1.0, 2.0])),
            "`derivatives`",
        ),
        (lambda L: plan_batch(np.zeros((0, 3, 1)), [0, 1, 2]), "at least one problem"),
        (lambda L: L("abc"), "`t` must be an array of numbers"),
        (lambda L: L(0.5, outside=np.array(["hold", "raise"])), "`outside` must be one of"),
        (lambda L: L.to_ppoly(2), r"`axis` must be an integer in \[-2, 2\)"),
        (
            lambda L: PiecewisePolynomial.concatenate([L, L.shift(2.0)], tolerance="x"),
            "`tolerance`",
        ),
        (
            lambda L: perturbed_initial_states(L.select([0, 1, 0]), PAPER_VEHICLE, 2, seed="x"),
            "`seed`",
        ),
        (lambda L: load_mission(42), "`path` must be a str or os.PathLike"),
        (
            lambda L: quadtraj.io.mav.format_mav_yaml(
                PiecewisePolynomial([1e300, 2e300], np.ones((1, 2, 3)))
            ),
            "integer nanoseconds",
        ),
    ],
)
def test_argument_handling_raises_named_errors(line, call, pattern):
    with pytest.raises(QuadtrajError, match=pattern) as e:
        call(line)
    one_line(e)


def test_equal_duration_bounds_are_valid_and_plan():
    w = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    res = allocate_times(w, min_duration=0.05, max_duration=0.05)
    np.testing.assert_allclose(res.durations, [0.05, 0.05])
    ref = plan(w, [0.0, 0.05, 0.1])
    np.testing.assert_allclose(res.trajectory.coefficients, ref.trajectory.coefficients)


# ---------------------------------------------------------------------- 8. value type
def test_time_operations_that_float64_cannot_hold_raise(line):
    with pytest.raises(InvalidInputError, match="collapses to zero length"):
        line.shift(1e17)
    with pytest.raises(InvalidInputError, match="collapses to zero length"):
        line.shift(1.0).scale_time(1e-20)
    with pytest.raises(InvalidInputError, match="overflow"):
        line.scale_time(1e-300)
    with pytest.raises(InvalidInputError, match="`axes`"):
        line.select(None)
    fast = line.scale_time(1e-3)  # a representable scale still works, exactly as defined
    np.testing.assert_allclose(fast(1e-3), line(1.0))
    np.testing.assert_allclose(fast(1e-3, 1), line(1.0, 1) * 1e3)


def test_the_value_type_is_immutable_and_compares_by_value(line):
    with pytest.raises(AttributeError):
        line._breaks = np.zeros(3)
    with pytest.raises(AttributeError):
        line.extra = 1
    assert not hasattr(line, "__dict__")
    with pytest.raises(ValueError, match="read-only"):
        line.coefficients[0, 0, 0] = 5.0
    twin = PiecewisePolynomial([0.0, 1.0, 2.0], np.ones((2, 4, 2)))
    assert twin == line and hash(twin) == hash(line) and len({twin, line}) == 1
    assert line != line.with_outside("hold") and line != line.shift(1.0)
    zero = PiecewisePolynomial([0.0, 1.0], np.zeros((1, 1, 1)))
    negzero = PiecewisePolynomial([0.0, 1.0], -np.zeros((1, 1, 1)))
    assert zero == negzero and hash(zero) == hash(negzero)
    assert pickle.loads(pickle.dumps(line)) == line and copy.deepcopy(line) == line


def test_the_fast_constructor_checks_its_invariants():
    b, c = np.array([0.0, 1.0]), np.ones((1, 2, 1))
    with pytest.raises(NumericalError, match="overflow"):
        PiecewisePolynomial._trusted(b, c * np.inf)
    with pytest.raises(NumericalError, match="increasing"):
        PiecewisePolynomial._trusted(np.array([1.0, 1.0]), c)
    with pytest.raises(NumericalError, match="wrong shape"):
        PiecewisePolynomial._trusted(b, np.ones((2, 2, 1)))


def test_evaluation_overflow_raises():
    p = PiecewisePolynomial([0.0, 1e10], np.array([[[0.0], [0.0], [1e300]]]))
    assert np.isfinite(p(1e-100)).all()
    with pytest.raises(NumericalError, match=r"overflows float64 at t=100000\.0"):
        p([0.0, 1e5])


# ---------------------------------------------------------------------- 9. messages
def test_messages_show_plain_floats():
    with pytest.raises(InvalidInputError) as e:
        Hoop([0, 0, 0], [0, 0, 1], np.float64(-0.002))
    assert "got -0.002" in one_line(e)
    with pytest.raises(InvalidInputError) as e:
        plan(np.zeros((40, 3)) + np.eye(40, 3), np.arange(40.0) * 1j)
    assert len(one_line(e)) < 200


def test_hoop_course_overflow_blames_the_first_waypoint():
    with pytest.raises(InvalidInputError, match="`first` has a coordinate of 1e\\+308 m"):
        quadtraj.plan_through_hoops([0, 0, 1e308], [0, 0, 1], [Hoop([1, 0, 0], [1, 0, 0], 0.5)])


def test_limit_check_polish_emits_no_overflow_warning():
    traj = plan([[0.0, 0.0, 1.0], [1.0, 1.0, 1.0]], [0.0, 2.0], "snap").trajectory
    report = quadtraj.check_limits(traj, quadtraj.Limits(max_speed=1.0))  # warned before
    t = np.linspace(0.0, 2.0, 20001)
    dense = float(np.sqrt((traj(t, 1)[:, :3] ** 2).sum(axis=1)).max())
    assert report["speed"].peak == pytest.approx(dense, rel=1e-6) and report.ok == (dense <= 1.0)


def _limits_tilt():
    from quadtraj.planning.limits import Limits

    Limits(max_tilt=np.float64(4.0))


def _rotorpy_time():
    from quadtraj.interop.rotorpy import RotorPyTrajectory

    waypoints = np.repeat(np.array([[0.0], [1.0], [0.0]]), 3, axis=1)
    traj = quadtraj.plan(waypoints, [0.0, 1.0, 2.0]).trajectory
    RotorPyTrajectory(traj, outside="raise").update(np.float64(-5.0))


@pytest.mark.parametrize("call", [_limits_tilt, _rotorpy_time])
def test_messages_print_numpy_scalars_as_numbers(call):
    with pytest.raises(quadtraj.InvalidInputError) as info:
        call()
    assert "np." not in str(info.value) and "float64" not in str(info.value)
