"""Property-based fuzzing of every public entry point and reader.

The property is always the same: a call either raises a :class:`QuadtrajError` whose
message is one line (no numpy reprs, no YAML marks), or returns a result whose
invariants are checked here (finite values, waypoints met, sorted times, ...). No other
exception and no warning of any kind may escape.

The inputs mix ordinary values with the ones that break code: complex, boolean, masked
and text arrays, NaN, infinities, 1e300, 1e-300, subnormals, empty arrays, deeply
nested and aliased documents. Runs are deterministic (``derandomize``); ``make fuzz``
runs the same suite with many more random examples (``QUADTRAJ_FUZZ_EXAMPLES``).
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import quadtraj
from quadtraj import (
    PAPER_VEHICLE,
    HelixReference,
    Hoop,
    PiecewisePolynomial,
    QuadtrajError,
    check_hoops,
    plan,
    plan_batch,
    simulate,
)
from quadtraj.control.pd import PDController, PDGains
from quadtraj.io import files as io_files
from quadtraj.io.crazyflie import decode_poly4d, parse_crazyflie_csv
from quadtraj.io.formats import FORMATS, export_trajectory
from quadtraj.io.mav import parse_mav_yaml, ros_dict_to_trajectory
from quadtraj.io.mission_file import mission_from_dict, mission_from_waypoint_csv
from quadtraj.io.setpoints import parse_setpoints_csv, sample_setpoints
from quadtraj.io.trajectory_json import loads_trajectory, trajectory_from_dict
from quadtraj.missions import mission_controller, mission_vehicle, plan_mission
from quadtraj.sim.batch import perturbed_initial_states, simulate_batch

_LONG = int(os.environ.get("QUADTRAJ_FUZZ_EXAMPLES", "0"))


def fuzz(examples: int):
    """Deterministic settings for ``make test``; ``QUADTRAJ_FUZZ_EXAMPLES`` for long runs."""
    return settings(
        max_examples=_LONG or examples,
        derandomize=not _LONG,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )


# ---------------------------------------------------------------------- the property
def outcome(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, or None if it raised a well-formed QuadtrajError."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # any warning escaping the library fails
            return fn(*args, **kwargs)
    except QuadtrajError as exc:
        message = str(exc)
        assert message and "\n" not in message, repr(message)
        assert "np.float64(" not in message and "np.int64(" not in message, message
        assert "Traceback" not in message and len(message) < 1500, message
        return None


def finite(*arrays) -> bool:
    return all(np.isfinite(np.asarray(a, dtype=float)).all() for a in arrays)


# ---------------------------------------------------------------------- strategies
NASTY = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    1e300,
    -1e300,
    1e-300,
    5e-324,
    1.7976931348623157e308,
    math.nan,
    math.inf,
    -math.inf,
    1e17,
    1e-20,
    1e6,
    1e-6,
    2.0**53,
]
floats = st.one_of(
    st.floats(-10, 10), st.sampled_from(NASTY), st.floats(allow_nan=True, allow_infinity=True)
)
nice = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
scalars = st.one_of(
    floats,
    st.integers(-(10**400), 10**400),
    st.booleans(),
    st.complex_numbers(),
    st.none(),
    st.text(max_size=6),
    st.just(np.float64(0.002)),
    st.just(np.bool_(True)),
    st.just(np.array([1.0, 2.0])),
    st.just(np.ma.masked_array([1.0], mask=[True])),
)
KINDS = ["float"] * 6 + ["list", "complex", "bool", "masked", "int", "object", "empty", "ragged"]


@st.composite
def arrays(draw, shape, elements=floats):
    """Array-likes of ``shape`` (a tuple of strategies or ints), often not plain floats."""
    dims = tuple(draw(s) if isinstance(s, st.SearchStrategy) else s for s in shape)
    n = int(np.prod(dims))
    arr = np.array(draw(st.lists(elements, min_size=n, max_size=n)), dtype=float).reshape(dims)
    kind = draw(st.sampled_from(KINDS))
    if kind == "list":
        return arr.tolist()
    if kind == "complex":
        return arr + 1j
    if kind == "bool":
        return arr > 0
    if kind == "masked":
        return np.ma.masked_array(arr, mask=arr > 0)
    if kind == "int":
        return np.arange(n, dtype=np.int64).reshape(dims)
    if kind == "object":
        out = arr.astype(object).ravel()
        if out.size:
            out[draw(st.integers(0, out.size - 1))] = draw(scalars)
        return out.reshape(dims).tolist()
    if kind == "empty":
        return np.zeros((0, *dims[1:]))
    if kind == "ragged":
        return [[1.0, 2.0], [3.0]]
    return arr


def times_for(n: int):
    """Mostly valid increasing times (random durations), sometimes nasty ones."""
    durations = st.lists(st.floats(0.2, 5.0), min_size=n - 1, max_size=n - 1)
    good = durations.map(lambda d: np.concatenate([[0.0], np.cumsum(d)]))
    return st.one_of(good, good, good, arrays((n,)))


@st.composite
def problems(draw):
    n = draw(st.integers(2, 6))
    d = draw(st.integers(1, 4))
    wp = draw(st.one_of(arrays((n, d), nice), arrays((n, d), nice), arrays((n, d))))
    return wp, draw(times_for(n))


orders = st.one_of(st.sampled_from(["jerk", "snap", 1, 2, 3, 4, 5]), scalars)
ends = st.one_of(
    st.sampled_from(["rest", "free"]),
    scalars,
    st.dictionaries(
        st.one_of(st.integers(-1, 9), st.text(max_size=3), st.none(), st.booleans(), floats),
        scalars,
        max_size=2,
    ),
    st.builds(lambda v: {1: v}, arrays((st.integers(0, 4),))),
)


# ---------------------------------------------------------------------- planning
def check_plan(result, waypoints, times, order) -> None:
    traj = result.trajectory
    assert finite(traj.coefficients, result.cost, result.cost_per_axis, result.node_derivatives)
    w = np.asarray(waypoints, dtype=float)
    scale = float(np.abs(w).max()) or 1.0
    np.testing.assert_allclose(
        traj(np.asarray(times, dtype=float)), w, atol=1e-7 * scale, rtol=1e-7
    )
    assert result.residual <= 1e-9 and result.cost >= -1e-9 * max(1.0, abs(result.cost))
    # the solver's cost against the exact integral of the returned coefficients
    r = quadtraj.planning.problem.parse_order(order)
    # in units of scale**2, which overflows for waypoints near 1e300 (float ** raises there)
    exact, solved = traj.cost(r) / scale / scale, result.cost / scale / scale
    assert math.isclose(exact, solved, rel_tol=1e-6, abs_tol=1e-9)


@fuzz(200)
@given(problems(), orders, ends, ends)
@example((np.array([[1e300], [1e300]]), np.array([0.0, 1.0])), "jerk", "rest", "rest")
def test_fuzz_plan(problem, order, start, end):
    wp, times = problem
    res = outcome(plan, wp, times, order, start=start, end=end)
    if res is not None:
        check_plan(res, wp, times, order)


@fuzz(120)
@given(st.integers(0, 3), problems(), orders)
def test_fuzz_plan_batch(copies, problem, order):
    wp, times = problem
    if finite_shape(wp):
        w = np.asarray(wp, dtype=float)
        batch = np.stack([w] * copies) if copies else np.zeros((0, *w.shape))
    else:
        batch = wp
    res = outcome(plan_batch, batch, times, order)
    if res is not None:
        assert len(res) == copies
        check_plan(res[0], wp, times, order)
        assert finite(res.coefficients, res.cost, res.cost_per_axis)


def finite_shape(value) -> bool:
    """Whether ``value`` is a plain 2-D array of real numbers (to stack into a batch)."""
    if isinstance(value, np.ma.MaskedArray):
        return False
    try:
        a = np.asarray(value)
    except ValueError:  # ragged
        return False
    return a.ndim == 2 and a.dtype.kind in "fi"


@fuzz(25)
@given(
    st.integers(2, 4),
    st.one_of(floats, scalars),
    st.one_of(st.none(), floats, scalars),
    st.one_of(st.none(), floats),
    st.one_of(st.floats(0.0, 5.0), scalars),
)
def test_fuzz_allocate_times(n, lo, hi, total, weight):
    wp = np.column_stack([np.arange(n, dtype=float), np.zeros(n)])
    res = outcome(
        quadtraj.allocate_times,
        wp,
        min_duration=lo,
        max_duration=hi,
        total_duration=total,
        time_weight=weight,
    )
    if res is not None:
        assert finite(res.durations, res.energy) and np.all(res.durations > 0)
        np.testing.assert_allclose(res.trajectory(res.times), wp, atol=1e-7)


@fuzz(15)
@given(arrays((3,)), arrays((3,)), arrays((3,)), st.one_of(st.floats(0.3, 2.0), scalars))
def test_fuzz_plan_through_hoops(start, center, normal, radius):
    hoop = outcome(Hoop, center, normal, radius)
    if hoop is None:
        return
    res = outcome(quadtraj.plan_through_hoops, start, [0.0, 4.0, 0.0], [hoop])
    if res is not None:
        assert res.check.passed and finite(res.trajectory.coefficients)


@fuzz(200)
@given(
    arrays((3,)),
    arrays((3,)),
    st.one_of(st.floats(0.1, 3.0), scalars),
    st.one_of(st.just(0.0), floats, scalars),
)
def test_fuzz_hoops(center, normal, radius, vehicle_radius):
    hoop = outcome(Hoop, center, normal, radius)
    if hoop is None:
        return
    assert math.isclose(float(np.sqrt(np.sum(hoop.normal**2))), 1.0, rel_tol=1e-12)
    basis = hoop.basis
    np.testing.assert_allclose(basis @ basis.T, np.eye(2), atol=1e-12)
    traj = plan([[0.0, -2.0, 0.0], [0.0, 2.0, 0.0]], [0.0, 2.0], "jerk").trajectory
    res = outcome(check_hoops, traj, [hoop], vehicle_radius=vehicle_radius)
    if res is not None:
        assert res.margins.shape == (1,) and not np.isnan(res.margins).any()


# ---------------------------------------------------------------------- the value type
@st.composite
def trajectories(draw):
    m = draw(st.integers(1, 4))
    k = draw(st.integers(1, 8))
    d = draw(st.integers(1, 4))
    breaks = draw(
        st.one_of(
            st.lists(st.floats(0.01, 10.0), min_size=m, max_size=m).map(
                lambda s: np.concatenate([[0.0], np.cumsum(s)])
            ),
            arrays((m + 1,)),
        )
    )
    coef = draw(st.one_of(arrays((m, k, d), nice), arrays((m, k, d))))
    return breaks, coef


def check_trajectory(p) -> None:
    assert isinstance(p, PiecewisePolynomial)
    assert finite(p.breaks, p.coefficients) and np.all(np.diff(p.breaks) > 0)
    assert p.coefficients.shape[0] == p.breaks.size - 1


@fuzz(200)
@given(
    trajectories(),
    st.one_of(floats, scalars, arrays((st.integers(0, 3),))),
    st.one_of(st.integers(0, 9), scalars),
    st.one_of(st.sampled_from(["raise", "hold", "extrapolate"]), scalars),
)
def test_fuzz_polynomial_evaluation(spec, t, k, policy):
    p = outcome(PiecewisePolynomial, *spec)
    if p is None:
        return
    check_trajectory(p)
    out = outcome(p, t, k, outside=policy)
    if out is not None:
        assert finite(out) and out.shape == (*np.shape(np.asarray(t, dtype=float)), p.dimension)


OPERATIONS = {
    "shift": lambda p, a, b: p.shift(a),
    "scale_time": lambda p, a, b: p.scale_time(a),
    "slice": lambda p, a, b: p.slice(a, b),
    "select": lambda p, a, b: p.select(b),
    "derivative": lambda p, a, b: p.derivative(b),
    "concatenate": lambda p, a, b: PiecewisePolynomial.concatenate(
        [p, p.shift(p.duration)], tolerance=a
    ),
    "with_outside": lambda p, a, b: p.with_outside(b),
}


@fuzz(160)
@given(
    trajectories(),
    st.sampled_from(sorted(OPERATIONS)),
    st.one_of(floats, scalars),
    st.one_of(
        st.integers(-5, 5), scalars, st.lists(st.integers(-5, 5), max_size=3), st.just(slice(0, 2))
    ),
)
def test_fuzz_polynomial_operations(spec, name, a, b):
    p = outcome(PiecewisePolynomial, *spec)
    if p is None:
        return
    q = outcome(OPERATIONS[name], p, a, b)
    if q is not None:
        check_trajectory(q)
        assert q == q and hash(q) == hash(q)


@fuzz(200)
@given(
    trajectories(),
    st.one_of(st.integers(0, 9), scalars),
    st.one_of(st.none(), scalars, st.just(slice(0, 2))),
)
def test_fuzz_polynomial_analysis(spec, k, axes):
    p = outcome(PiecewisePolynomial, *spec)
    if p is None:
        return
    for fn in (
        lambda: p.extrema(k),
        lambda: p.max_norm(k, axes=axes),
        lambda: p.cost(k),
        lambda: p.segment_costs(k),
        lambda: p.to_ppoly(axes if isinstance(axes, int) else None),
    ):
        res = outcome(fn)
        if isinstance(res, float | np.ndarray):
            assert finite(res)
        elif isinstance(res, quadtraj.Extrema):
            assert finite(res.minimum, res.maximum, res.argmin, res.argmax)
        elif isinstance(res, quadtraj.NormMaximum):
            assert finite(res.value, res.time) and res.value >= 0


# ---------------------------------------------------------------------- references, flight
@fuzz(150)
@given(
    st.one_of(st.floats(0.1, 20), scalars),
    st.one_of(st.floats(-5, 5), scalars),
    st.one_of(st.floats(1.0, 30.0), floats, scalars),
    st.one_of(st.floats(0.1, 3), scalars),
    st.one_of(arrays((st.integers(0, 4),)), scalars),
)
def test_fuzz_helix(radius, height, duration, turns, t):
    helix = outcome(HelixReference, radius, height, duration, turns)
    if helix is None:
        return
    flat = outcome(helix.sample, t)
    if flat is not None:
        assert finite(flat.stacked())


@pytest.fixture(scope="module")
def short_reference():
    return plan([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [0.0, 0.2], "snap").trajectory


@fuzz(60)
@given(
    st.one_of(st.none(), st.floats(0.01, 0.5), floats, scalars),
    st.one_of(st.just(100.0), st.sampled_from([50.0, 1e12, 1e-300]), floats, scalars),
    st.one_of(st.none(), st.sampled_from([0.005, 1e-300, 0.02]), floats, scalars),
    st.one_of(st.sampled_from(["raise", "hold"]), scalars),
    st.one_of(st.none(), arrays((13,))),
)
def test_fuzz_simulate(short_reference, duration, rate, step, outside, x0):
    res = outcome(
        simulate,
        PDController(PDGains()),
        short_reference,
        PAPER_VEHICLE,
        duration=duration,
        control_rate=rate,
        integration_step=step,
        outside=outside,
        initial_state=x0,
    )
    if res is not None:
        assert res.status in ("completed", "diverged", "crashed")
        assert np.all(np.diff(res.time) > 0) and finite(res.state, res.command)


@fuzz(30)
@given(
    st.one_of(st.integers(1, 3), scalars),
    st.one_of(st.floats(0, 0.1), floats, scalars),
    st.one_of(st.none(), st.integers(0, 10), scalars),
)
def test_fuzz_simulate_batch(short_reference, n, std, seed):
    states = outcome(
        perturbed_initial_states,
        short_reference,
        PAPER_VEHICLE,
        n,
        position_std=std,
        attitude_std=std,
        seed=seed,
    )
    if states is None:
        return
    assert states.shape == (n, 13) and finite(states)
    res = outcome(
        simulate_batch,
        PDController(PDGains()),
        short_reference,
        PAPER_VEHICLE,
        states,
        control_rate=100.0,
    )
    if res is not None:
        assert set(res.status) <= {"completed", "diverged", "crashed"}


@fuzz(100)
@given(
    st.sampled_from(
        ["mass", "inertia", "rotor_force_max", "rotor_positions", "arm_length", "kp_position"]
    ),
    st.one_of(floats, scalars, arrays((3,)), arrays((3, 3))),
)
def test_fuzz_vehicle_and_gains(name, value):
    params = outcome(PAPER_VEHICLE.replace, **{name: value}) if name != "kp_position" else None
    gains = outcome(PDGains, kp_position=value) if name == "kp_position" else None
    if params is not None:
        assert params.mass > 0 and finite(params.inertia)
    if gains is not None:
        assert finite(gains.kp_position)


# ---------------------------------------------------------------------- exports
@fuzz(120)
@given(
    trajectories(),
    st.sampled_from(sorted(FORMATS)),
    st.dictionaries(
        st.sampled_from(
            [
                "rate_hz",
                "frame",
                "yaw_if_missing",
                "capacity",
                "axes",
                "metadata",
                "frame_id",
                "stamp",
                "bogus",
            ]
        ),
        st.one_of(floats, scalars, st.sampled_from(["ENU", "NED", "warn"])),
        max_size=2,
    ),
)
def test_fuzz_export(spec, fmt, options):
    p = outcome(PiecewisePolynomial, *spec)
    if p is None:
        return
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"out{FORMATS[fmt].suffix}"
        path.write_bytes(b"OLD")
        try:
            export_trajectory(p, path, fmt, **options)
        except QuadtrajError:
            assert path.read_bytes() == b"OLD"  # a refused export leaves the file alone
        outcome(export_trajectory, p, path, fmt, **options)  # the property itself
        assert sorted(os.listdir(folder)) == [path.name]


@fuzz(80)
@given(trajectories(), st.one_of(st.floats(1.0, 200.0), floats, scalars))
def test_fuzz_setpoints(spec, rate):
    p = outcome(PiecewisePolynomial, *spec)
    if p is None or p.dimension not in (3, 4):
        return
    sp = outcome(sample_setpoints, p, rate)
    if sp is not None:
        assert np.all(np.diff(sp.t) > 0) and finite(sp.table())


# ---------------------------------------------------------------------- documents
MISSION_KEYS = [
    "waypoints",
    "times",
    "order",
    "start",
    "end",
    "derivatives",
    "timing",
    "mode",
    "bounds",
    "t0",
    "tf",
    "k_tau",
    "min_duration",
    "max_duration",
    "speed",
    "hoops",
    "center",
    "radius",
    "normal",
    "vehicle",
    "preset",
    "mass",
    "controller",
    "type",
    "gains",
    "options",
    "tilt_compensation",
    "simulation",
    "control_rate_hz",
    "integrator_step",
    "duration",
    "after_end",
    "seed",
    "velocity",
    "position",
    "time",
    "yaw",
    "x",
    "y",
    "z",
    "segments",
    "format",
    "version",
]
leaves = st.one_of(
    st.none(),
    st.booleans(),
    floats,
    st.integers(-3, 10**20),
    st.text(max_size=6),
    st.sampled_from(
        [
            "rest",
            "free",
            "snap",
            "jerk",
            "optimize",
            "fixed",
            "heuristic",
            "paper",
            "pd",
            "geometric",
            "hold",
            "false",
        ]
    ),
)
documents = st.recursive(
    leaves,
    lambda inner: (
        st.lists(inner, max_size=5)
        | st.dictionaries(
            st.one_of(st.sampled_from(MISSION_KEYS), st.integers(0, 4)), inner, max_size=5
        )
    ),
    max_leaves=40,
)

BASE_MISSION = {"waypoints": [[0, 0, 1], [1, 0, 1], [1, 1, 1]], "times": [0, 1, 2]}
MISSION_EDITS = [
    ("order", None),
    ("start", None),
    ("end", None),
    ("derivatives", None),
    ("vehicle", None),
    ("controller", None),
    ("simulation", None),
    ("hoops", None),
    ("waypoints", None),
    ("timing", {"mode": "optimize", "bounds": [1, 1]}),
    ("timing", {"mode": "heuristic"}),
]


@fuzz(200)
@given(st.sampled_from(MISSION_EDITS), documents, st.booleans())
def test_fuzz_missions(edit, value, drop_times):
    key, fixed = edit
    data = dict(BASE_MISSION)
    data[key] = fixed if fixed is not None else value
    if drop_times or key == "timing":
        data.pop("times")
    mission = outcome(mission_from_dict, data)
    if mission is None:
        return
    planned = outcome(plan_mission, mission)
    if planned is not None:
        assert finite(planned.trajectory.coefficients, planned.cost)
        np.testing.assert_allclose(
            planned.trajectory(planned.times), mission.waypoint_array, atol=1e-7
        )
    for fn in (mission_vehicle, lambda m: mission_controller(m, None)):
        outcome(fn, mission)


def alias_bomb(levels: int, width: int) -> str:
    lines = ["a0: &a0 [1, 2]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


yaml_texts = st.one_of(
    documents.map(lambda d: yaml.safe_dump(d, default_flow_style=None)),
    st.text(alphabet="[]{}:,-&*!|>?%@ \n\t'\"#abcxyz019.eE+", max_size=120),
    st.integers(1, 3000).map(lambda d: "[" * d + "]" * d),
    st.integers(1, 200).map(
        lambda d: "".join(f"{' ' * i}k:\n" for i in range(d)) + " " * d + "1\n"
    ),
    st.sampled_from([(2, 2), (3, 4), (5, 3), (12, 12)]).map(lambda lw: alias_bomb(*lw)),
    st.just("a: 1\na: 2\n"),
    st.just("--- 1\n--- 2\n"),
    st.just("x: !!python/object:os.system ls\n"),
)


@fuzz(160)
@given(yaml_texts)
def test_fuzz_yaml_and_json_readers(text):
    for loader in (io_files.load_yaml, io_files.load_json):
        data = outcome(loader, text, "doc")
        if data is not None:
            outcome(io_files.check_structure, data, "doc")
            outcome(mission_from_dict, data)
            outcome(trajectory_from_dict, data)
            outcome(ros_dict_to_trajectory, data)
    for parse in (loads_trajectory, parse_mav_yaml):
        res = outcome(parse, text)
        if res is not None:
            check_trajectory(res if isinstance(res, PiecewisePolynomial) else res.trajectory)


cells = st.one_of(
    st.floats(-5, 5).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "", "abc", "1e400", "0", "-0.0", "1e-320", " 2 "]),
)
csv_texts = st.builds(
    lambda header, rows: "\n".join(([header] if header else []) + [",".join(r) for r in rows]),
    st.sampled_from(
        [
            None,
            "t,x,y,z",
            "x,y,z",
            "t,x,y,z,yaw",
            "t,t,x",
            "Duration",
            quadtraj.io.crazyflie.CSV_HEADER,
            quadtraj.io.setpoints.setpoints_header(),
        ]
    ),
    st.lists(st.lists(cells, min_size=1, max_size=34), max_size=5),
)


@fuzz(160)
@given(csv_texts, st.binary(max_size=400))
def test_fuzz_csv_and_binary_readers(text, data):
    for parse in (parse_crazyflie_csv, parse_setpoints_csv, mission_from_waypoint_csv):
        res = outcome(parse, text)
        if isinstance(res, PiecewisePolynomial):
            check_trajectory(res)
        elif res is not None and hasattr(res, "t"):
            assert np.all(np.diff(res.t) > 0) and finite(res.table())
    for blob in (data, data * (132 // max(1, len(data)) + 1)):
        res = outcome(decode_poly4d, blob[: 132 * (len(blob) // 132)] or blob)
        if res is not None:
            check_trajectory(res)


# ---------------------------------------------------------------------- limits, corridors
LIMIT_KEYS = [
    "max_speed",
    "max_acceleration",
    "max_jerk",
    "velocity_box",
    "max_tilt",
    "thrust_range",
    "max_body_rate",
    "max_yaw_rate",
]


@fuzz(120)
@given(
    st.dictionaries(
        st.sampled_from(LIMIT_KEYS),
        st.one_of(st.floats(0.5, 20.0), floats, scalars, arrays((3,)), arrays((2,))),
        min_size=1,
        max_size=3,
    ),
    st.one_of(st.just(None), trajectories()),
)
def test_fuzz_limits(values, spec):
    limits = outcome(quadtraj.Limits, **values)
    if limits is None:
        return
    traj = (
        plan([[0.0, 0.0, 1.0], [1.0, 1.0, 1.0]], [0.0, 2.0], "snap").trajectory
        if spec is None
        else outcome(PiecewisePolynomial, *spec)
    )
    if traj is None:
        return
    report = outcome(quadtraj.check_limits, traj, limits)
    if report is not None:
        assert isinstance(report.ok, bool | np.bool_) if hasattr(report, "ok") else True
    scaled = outcome(quadtraj.scale_to_limits, traj, limits)
    if scaled is not None:
        check_trajectory(scaled.trajectory)


@fuzz(40)
@given(arrays((3,)), arrays((3,)), st.one_of(st.none(), arrays((3,)), scalars))
def test_fuzz_corridors(lower, upper, vbox):
    box = outcome(quadtraj.Box, lower, upper)
    if box is None:
        return
    wp = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]
    res = outcome(
        quadtraj.plan_in_corridors,
        wp,
        [0.0, 1.0, 2.0],
        "snap",
        corridors=[box, None],
        velocity_box=vbox,
    )
    if res is not None:
        check_trajectory(res.trajectory)
