"""``plan``'s compiled fast path returns what the validated path returns, and declines
(so that the validated path names the problem) exactly where that path refuses."""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest

from quadtraj import InvalidInputError, _core, plan
from quadtraj._checks import MAX_ARRAY_SIZE
from quadtraj.planning.problem import (
    MAX_DURATION,
    MAX_DURATION_RATIO,
    MIN_DURATION,
    MinimumDerivativeProblem,
)
from quadtraj.planning.solver import RESIDUAL_TOLERANCE, solve


def fast(r, times, waypoints, start_free=False, end_free=False):
    return _core.plan_one(
        r,
        times,
        waypoints,
        start_free,
        end_free,
        MIN_DURATION,
        MAX_DURATION,
        MAX_DURATION_RATIO[r],
        RESIDUAL_TOLERANCE,
    )


def random_problem(rng, r, n, D):
    durations = rng.uniform(0.3, 3.0, size=n - 1)
    times = rng.uniform(-5, 5) + np.concatenate([[0.0], np.cumsum(durations)])
    return times, rng.normal(scale=3.0, size=(n, D))


@pytest.mark.parametrize("r", range(1, 9))
@pytest.mark.parametrize(
    "ends", [("rest", "rest"), ("free", "rest"), ("rest", "free"), ("free", "free")]
)
def test_fast_path_equals_the_validated_solve_bit_for_bit(r, ends):
    rng = np.random.default_rng(r)
    for n, D in ((max(r, 2), 1), (r + 3, 3), (r + 5, 4), (9, 9)):
        times, waypoints = random_problem(rng, r, n, D)
        start, end = ends
        out = fast(r, times, waypoints, start == "free", end == "free")
        assert out is not None, "the fast path must take this ordinary problem"
        got = plan(waypoints, times, r, start=start, end=end)
        want = solve(MinimumDerivativeProblem(waypoints, times, r, start=start, end=end))
        assert np.array_equal(got.trajectory.breaks, want.trajectory.breaks)
        assert np.array_equal(got.trajectory.coefficients, want.trajectory.coefficients)
        assert np.array_equal(got.cost_per_axis, want.cost_per_axis)
        assert got.cost == want.cost and got.residual == want.residual
        assert np.array_equal(got.node_derivatives, want.node_derivatives)
        for arr in (
            got.trajectory.breaks,
            got.trajectory.coefficients,
            got.cost_per_axis,
            got.node_derivatives,
        ):
            assert not arr.flags.writeable


def test_arrays_the_fast_path_cannot_read_go_the_validated_way_to_the_same_plan():
    rng = np.random.default_rng(11)
    times, waypoints = random_problem(rng, 4, 7, 3)
    want = plan(waypoints, times, "snap")
    strided_times = np.repeat(times, 2)[::2]
    swapped = waypoints.astype(">f8")
    for t, w in (
        (times, np.asfortranarray(waypoints)),
        (strided_times, waypoints),
        (times, swapped),
    ):
        assert fast(4, t, w) is None  # not an aligned C-contiguous native float64 array
        got = plan(w, t, "snap")
        assert np.array_equal(got.trajectory.coefficients, want.trajectory.coefficients)
        assert got.cost == want.cost
    assert fast(4, times.astype(np.float32), waypoints) is None
    assert fast(4, times, waypoints[None]) is None  # 3-D waypoints: declined


def test_fast_path_results_do_not_follow_the_callers_arrays():
    times, waypoints = np.array([0.0, 1.0, 3.0]), np.array([[0.0], [1.0], [0.0]])
    result = plan(waypoints, times, "snap")
    before = result.trajectory.coefficients.copy()
    times[1], waypoints[1, 0] = 2.0, 5.0
    assert np.array_equal(result.trajectory.coefficients, before)
    assert result.trajectory.breaks.tolist() == [0.0, 1.0, 3.0]


@pytest.mark.parametrize(
    ("times", "waypoints", "message"),
    [
        ([0.0, 1.0, 1.0, 2.0], [[0.0], [1.0], [2.0], [3.0]], "times"),
        ([0.0, 1.0, np.nan, 3.0], [[0.0], [1.0], [2.0], [3.0]], "times"),
        ([0.0, 1.0, 2.0, 3.0], [[0.0], [np.inf], [2.0], [3.0]], "waypoints"),
        ([0.0, 1.0, 1.0 + 1e-7, 3.0], [[0.0], [1.0], [2.0], [3.0]], "supported range"),
        ([0.0, 1.0, 1.0 + 2e-5, 3.0], [[0.0], [1.0], [2.0], [3.0]], "factor of at most"),
        ([0.0, 2e6], [[0.0], [1.0]], "supported range"),
    ],
)
def test_fast_path_declines_and_the_validated_path_names_the_problem(times, waypoints, message):
    times, waypoints = np.array(times), np.array(waypoints)
    assert fast(4, times, waypoints) is None
    with pytest.raises(InvalidInputError, match=message):
        plan(waypoints, times, "snap")


def test_fast_path_declines_at_exactly_the_ratio_limit_plus_one_ulp():
    r, limit = 5, MAX_DURATION_RATIO[5]
    times = np.array([0.0, 1.0, 1.0 + 1.0 / limit, 2.0 + 1.0 / limit])
    waypoints = np.arange(8.0).reshape(4, 2)
    ratio = (times[1] - times[0]) / (times[2] - times[1])
    accepted = fast(r, times, waypoints) is not None
    try:
        plan(waypoints, times, r, start="rest", end="rest", derivatives={})  # validated path only
        validated = True
    except InvalidInputError:
        validated = False
    assert accepted == validated == (ratio <= limit)


def test_short_problems_go_through_the_uniqueness_check():
    # n < r: the fast path leaves it to the validated path, which refuses free ends here
    times, waypoints = np.array([0.0, 1.0, 2.0]), np.array([[0.0], [1.0], [0.0]])
    assert fast(4, times, waypoints, True, True) is None
    with pytest.raises(InvalidInputError, match="unique"):
        plan(waypoints, times, "snap", start="free", end="free")
    assert plan(waypoints, times, "snap").residual <= RESIDUAL_TOLERANCE


def test_residual_check_of_the_fast_path_declines_an_inaccurate_solve():
    # order 8 at alternating durations 1 and 100 (beyond its ratio limit, which is passed
    # as inf here): the refined solve's error estimate is about 1e-10; a tolerance below
    # it makes the fast path decline, one above it accepts
    durations = np.array([1.0, 100.0] * 4)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    waypoints = np.random.default_rng(0).normal(size=(9, 1))
    loose = _core.plan_one(
        8, times, waypoints, False, False, MIN_DURATION, MAX_DURATION, np.inf, 1.0
    )
    assert loose is not None
    residual = loose[4]
    assert 1e-13 < residual < 1.0
    tight = _core.plan_one(
        8, times, waypoints, False, False, MIN_DURATION, MAX_DURATION, np.inf, residual / 2
    )
    assert tight is None
    with pytest.raises(InvalidInputError, match="factor of at most"):
        plan(waypoints, times, 8)


@pytest.mark.parametrize(
    ("value", "taken"),
    [
        (np.nan, False),
        (-np.nan, False),
        (np.inf, False),
        (-np.inf, False),
        (-0.0, True),
        (5e-324, True),  # the smallest subnormal
        (-1e150, True),  # large, and its cost (squared) still finite
    ],
)
def test_fast_path_finiteness_check_at_the_edges_of_float64(value, taken):
    # the compiled check reads the exponent bits; numpy's isfinite is the reference
    times = np.array([0.0, 1.0, 3.0, 5.0])
    waypoints = np.array([[0.0, 1.0], [2.0, 0.0], [3.0, -1.0], [1.0, 0.0]])
    waypoints[2, 1] = value
    out = fast(4, times, waypoints)
    assert (out is not None) == taken == bool(np.isfinite(waypoints).all())
    if taken:
        coef = out[1]
        assert np.isfinite(coef).all() and np.array_equal(
            coef, plan(waypoints, times).trajectory.coefficients
        )


def test_plan_result_is_the_validated_result_object_for_object():
    rng = np.random.default_rng(5)
    times, waypoints = random_problem(rng, 4, 6, 3)
    got = _core.plan_result("snap", times, waypoints, "rest", "free")
    assert got is not None
    want = solve(MinimumDerivativeProblem(waypoints, times, 4, start="rest", end="free"))
    assert type(got) is type(want) and type(got.trajectory) is type(want.trajectory)
    assert got.trajectory == want.trajectory  # breaks, coefficients, outside
    for field in ("order", "cost", "residual"):
        assert getattr(got, field) == getattr(want, field)
    assert np.array_equal(got.cost_per_axis, want.cost_per_axis)
    assert np.array_equal(got.node_derivatives, want.node_derivatives)
    assert hash(got.trajectory) == hash(want.trajectory)
    assert got.trajectory.outside == want.trajectory.outside == "raise"
    t = np.linspace(times[0], times[-1], 7)
    assert np.array_equal(got.trajectory(t, derivative=2), want.trajectory(t, derivative=2))
    assert type(got.order) is int and type(got.cost) is float and type(got.residual) is float
    with pytest.raises(AttributeError):
        got.cost = 0.0  # frozen, as the dataclass
    with pytest.raises(AttributeError):
        got.trajectory._breaks = times
    again = pickle.loads(pickle.dumps(got))
    assert again.trajectory == got.trajectory and again.cost == got.cost


class _Subclass(np.ndarray):
    pass


@pytest.mark.parametrize(
    ("order", "start", "end", "wrap"),
    [
        (np.int64(4), "rest", "rest", None),  # numpy integer order
        (True, "rest", "rest", None),  # a bool is not an order here
        (4.0, "rest", "rest", None),
        (9, "rest", "rest", None),
        (0, "rest", "rest", None),
        (2**80, "rest", "rest", None),
        ("Snap", "rest", "rest", None),  # the validated path reads case and spaces
        (" snap ", "rest", "rest", None),
        ("snap", "Rest", "rest", None),
        ("snap", "rest", None, None),
        ("snap", {1: [0.0, 0.0]}, "rest", None),
        ("snap", "rest", "rest", "subclass"),
        ("snap", "rest", "rest", "list"),
    ],
)
def test_plan_result_declines_what_it_does_not_read_and_plan_decides(order, start, end, wrap):
    times = np.array([0.0, 1.0, 2.5, 4.0])
    waypoints = np.array([[0.0, 1.0], [1.0, 0.0], [3.0, 2.0], [1.0, 1.0]])
    if wrap == "subclass":
        waypoints = waypoints.view(_Subclass)
    elif wrap == "list":
        waypoints = waypoints.tolist()
    assert _core.plan_result(order, times, waypoints, start, end) is None
    try:
        want = plan(np.asarray(waypoints), times, order, start=start, end=end)
    except InvalidInputError as exc:
        with pytest.raises(InvalidInputError, match=re.escape(str(exc))):
            plan(waypoints, times, order, start=start, end=end)
    else:
        got = plan(waypoints, times, order, start=start, end=end)
        assert np.array_equal(got.trajectory.coefficients, want.trajectory.coefficients)


def test_plan_result_applies_the_registered_limits():
    # the same problem just inside and just outside the snap ratio limit and the size bound
    limit = MAX_DURATION_RATIO[4]
    waypoints = np.arange(8.0).reshape(4, 2)
    inside = np.cumsum([0.0, 1.0, 1.001 / limit, 1.0])
    assert _core.plan_result("snap", inside, waypoints, "rest", "rest") is not None
    outside = np.cumsum([0.0, 1.0, 0.999 / limit, 1.0])
    assert _core.plan_result("snap", outside, waypoints, "rest", "rest") is None
    with pytest.raises(InvalidInputError, match="factor of at most"):
        plan(waypoints, outside)
    big = np.zeros((MAX_ARRAY_SIZE // 2 + 1, 2))
    assert (
        _core.plan_result("snap", np.arange(big.shape[0], dtype=float), big, "rest", "rest") is None
    )


@pytest.mark.parametrize("r", [2, 3, 4])
@pytest.mark.parametrize("D", [3, 4])
def test_wide_node_lanes_give_the_same_bits_as_pairs(r, D):
    # the node system takes three or four axes per AVX vector where the processor has AVX2;
    # its lanes round as the pairs and single axes do
    rng = np.random.default_rng(10 * r + D)
    cases = []
    for n in (max(r, 2), 6, 40):
        times, waypoints = random_problem(rng, r, n, D)
        cases.append((times, waypoints, "rest", "free", None))
    times, waypoints = random_problem(rng, r, 7, D)
    cases.append((times, waypoints, {1: rng.normal(size=D)}, "rest", {3: {1: rng.normal(size=D)}}))
    before = _core.set_wide_nodes(False)
    try:
        narrow = [plan(w, t, r, start=s, end=e, derivatives=f) for t, w, s, e, f in cases]
        _core.set_wide_nodes(True)
        wide = [plan(w, t, r, start=s, end=e, derivatives=f) for t, w, s, e, f in cases]
    finally:
        _core.set_wide_nodes(before)
    for a, b in zip(narrow, wide, strict=True):
        assert np.array_equal(a.trajectory.coefficients, b.trajectory.coefficients)
        assert np.array_equal(a.node_derivatives, b.node_derivatives)
        assert a.cost == b.cost and a.residual == b.residual
