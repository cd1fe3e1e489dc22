"""Tests of the minimum-derivative planner against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_qp import solve_clarabel, solve_kkt, solve_mpmath

from quadtraj import InvalidInputError, MinimumDerivativeProblem, plan, plan_batch
from quadtraj.planning.problem import MAX_DURATION, MAX_DURATION_RATIO, MIN_DURATION


def rest_fixed(n, r):
    return {(0, k): 0.0 for k in range(1, r)} | {(n - 1, k): 0.0 for k in range(1, r)}


def normalised(coef, durations):
    """Coefficients in normalised time (c_j T^j): the scale at which to compare."""
    return coef * np.asarray(durations)[:, None] ** np.arange(coef.shape[1])


def assert_coefficients_close(got, want, durations, rtol):
    g, w = normalised(got, durations), normalised(want, durations)
    assert np.abs(g - w).max() <= rtol * max(np.abs(w).max(), 1e-300)


def test_single_segment_minimum_jerk_closed_form():
    T, a, b = 2.5, -1.0, 3.0
    traj = plan([[a], [b]], [1.0, 1.0 + T], "jerk").trajectory
    s = np.linspace(0.0, 1.0, 51)
    want = a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    np.testing.assert_allclose(traj(1.0 + s * T)[:, 0], want, rtol=1e-13, atol=1e-13)
    # the closed form's cost: integral of (x''')^2 = 720 (b - a)^2 / T^5
    assert plan([[a], [b]], [0.0, T], "jerk").cost == pytest.approx(
        720 * (b - a) ** 2 / T**5, rel=1e-12
    )


def test_paper_case_against_dense_kkt():
    nodes = np.array([0.0, 2.0, 3.0, 1.0])
    times = np.array([0.0, 1.0, 3.0, 5.0])
    for r in (3, 4):
        result = plan(np.tile(nodes[:, None], 4), times, r)
        want = solve_kkt(nodes, np.diff(times), r, rest_fixed(4, r))
        for d in range(4):
            assert_coefficients_close(
                result.trajectory.coefficients[:, :, d], want, np.diff(times), 1e-10
            )
        assert result.residual < 1e-12
        # imposing continuity up to 2r-2 as constraints (the paper's Fig. 1) changes nothing
        stiff = solve_kkt(nodes, np.diff(times), r, rest_fixed(4, r), continuity=2 * r - 2)
        assert_coefficients_close(stiff, want, np.diff(times), 1e-9)


@st.composite
def problems(draw):
    r = draw(st.integers(1, 6))
    n = draw(st.integers(max(2, r), 6))
    D = draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    limit = min(MAX_DURATION_RATIO[r], 3.0)
    durations = [float(rng.uniform(0.5, 2.0))]
    for _ in range(n - 2):
        durations.append(durations[-1] * float(rng.uniform(1 / limit, limit) ** 0.5))
    waypoints = rng.normal(size=(n, D)) * 3
    durations = np.diff(np.concatenate([[0.0], np.cumsum(durations)]))  # what plan sees
    start = draw(st.sampled_from(["rest", "free", "given"]))
    end = draw(st.sampled_from(["rest", "free", "given"]))
    if start == end == "free" and n < r + 2:
        # near pure polynomial interpolation: tested on its own with its own tolerance
        end = "rest"
    interior = draw(st.booleans()) and n > 2 and r > 1
    return r, np.array(durations), waypoints, start, end, interior, rng


def to_spec(kind, r, D, rng):
    if kind in ("rest", "free"):
        return kind, {}
    values = {k: rng.normal(size=D) for k in range(1, r) if rng.random() < 0.7}
    return dict(values), values


@settings(max_examples=60, deadline=None)
@given(problems())
def test_random_problems_match_dense_kkt(case):
    r, durations, waypoints, start_kind, end_kind, interior, rng = case
    n, D = waypoints.shape
    times = np.concatenate([[0.0], np.cumsum(durations)])
    start, start_vals = to_spec(start_kind, r, D, rng)
    end, end_vals = to_spec(end_kind, r, D, rng)
    derivatives = {}
    if interior:
        node = int(rng.integers(1, n - 1))
        derivatives = {node: {1: rng.normal(size=D)}}
    try:
        result = plan(waypoints, times, r, start=start, end=end, derivatives=derivatives)
    except InvalidInputError as exc:  # non-unique: only when too few constraints
        assert "unique" in str(exc)
        assert n < r
        return
    for d in range(D):
        fixed = {}
        for node, kind, vals in ((0, start_kind, start_vals), (n - 1, end_kind, end_vals)):
            for k in range(1, r):
                if kind == "rest" or (kind == "given" and k not in vals):
                    fixed[(node, k)] = 0.0
                elif kind == "given":
                    fixed[(node, k)] = vals[k][d]
        for node, spec in derivatives.items():
            fixed[(node, 1)] = spec[1][d]
        want = solve_kkt(waypoints[:, d], durations, r, fixed)
        # the Hermite-basis Hessian of orders 5 and 6 is far worse conditioned than that
        # of jerk and snap: measured agreement 1e-12 (r <= 4) and 1e-7 (r = 5, 6)
        rtol = 1e-8 if r <= 4 else 1e-6
        assert_coefficients_close(result.trajectory.coefficients[:, :, d], want, durations, rtol)
    assert result.residual < 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_agrees_with_generic_qp_solver(seed):
    rng = np.random.default_rng(seed)
    r = [3, 4, 4, 5][seed]
    n = 5
    durations = rng.uniform(0.5, 2.0, n - 1)
    waypoints = rng.normal(size=(n, 2))
    result = plan(waypoints, np.concatenate([[0], np.cumsum(durations)]), r)
    for d in range(2):
        want, status = solve_clarabel(waypoints[:, d], durations, r, rest_fixed(n, r))
        assert status == "Solved"
        assert_coefficients_close(result.trajectory.coefficients[:, :, d], want, durations, 1e-8)
        want_cost = result.trajectory.select(d).cost(r)
        assert result.cost_per_axis[d] == pytest.approx(want_cost, rel=1e-10)


def jumps_from_coefficients(traj, q):
    """|x^(q)(t_i^-) - x^(q)(t_i^+)| at interior breaks, from the raw coefficients."""
    c, T = traj.coefficients, traj.durations
    left = sum(math.perm(j, q) * c[:-1, j] * T[:-1, None] ** (j - q) for j in range(q, c.shape[1]))
    right = math.factorial(q) * c[1:, q]
    return np.abs(left - right), np.abs(left) + np.abs(right)


@pytest.mark.parametrize("r", [2, 3, 4, 5, 6])
def test_continuity_at_every_break(r):
    rng = np.random.default_rng(r)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.8, 1.2, 7))])
    traj = plan(rng.normal(size=(8, 3)), times, r).trajectory
    for q in range(2 * r - 1):  # C^(2r-2) at free interior nodes
        jump, size = jumps_from_coefficients(traj, q)
        assert np.all(jump <= 1e-9 * (1 + size.max())), q
    jump, size = jumps_from_coefficients(traj, 2 * r - 1)
    assert jump.max() > 1e-6 * size.max()  # and not one degree more: a genuine spline


def test_boundary_and_interior_conditions_by_evaluation():
    v0, a1, v2 = np.array([1.0, -0.5, 0.2]), np.array([0.0, 0.3, -0.1]), np.array([0.5, 0.5, 0.0])
    times = [0.0, 1.0, 2.5, 4.0]
    wp = np.array([[0, 0, 0], [1, 2, 0], [2, 1, 1], [3, 0, 0.5]], float)
    result = plan(
        wp, times, "snap", start={1: v0}, end={2: a1, 3: "free"}, derivatives={2: {1: v2}}
    )
    traj = result.trajectory
    np.testing.assert_allclose(traj(times), wp, atol=1e-12)
    np.testing.assert_allclose(traj(0.0, 1), v0, atol=1e-12)
    np.testing.assert_allclose(traj(0.0, 2), 0.0, atol=1e-12)
    np.testing.assert_allclose(traj(0.0, 3), 0.0, atol=1e-12)
    np.testing.assert_allclose(traj(4.0, 1), 0.0, atol=1e-12)
    np.testing.assert_allclose(traj(4.0, 2), a1, atol=1e-12)
    np.testing.assert_allclose(traj(2.5, 1), v2, atol=1e-12)
    # a free end derivative satisfies the natural condition: snap vanishes with it
    # (the derivative of order 2r-1-k vanishes when derivative k is free at an end)
    np.testing.assert_allclose(traj(4.0, 4), 0.0, atol=1e-9)


@pytest.mark.parametrize("r", [3, 4, 5, 6])
def test_free_ends_with_n_equal_r_give_the_interpolating_polynomial(r):
    # zero cost: the optimum is the one polynomial of degree r-1 through the r points;
    # the problem is as ill-conditioned as that interpolation (measured 1e-7 at r = 6)
    rng = np.random.default_rng(r)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.6, 1.5, r - 1))])
    values = rng.normal(size=r)
    traj = plan(values[:, None], times, r, start="free", end="free").trajectory
    poly = np.polynomial.Polynomial.fit(times, values, r - 1)
    ts = np.linspace(times[0], times[-1], 50)
    np.testing.assert_allclose(
        traj(ts)[:, 0], poly(ts), rtol=1e-6, atol=1e-6 * np.abs(values).max()
    )
    assert traj.cost(r) < 1e-8


def test_free_ends_give_natural_boundary_conditions():
    rng = np.random.default_rng(3)
    traj = plan(
        rng.normal(size=(6, 2)), np.arange(6.0), "jerk", start="free", end="free"
    ).trajectory
    for q in (3, 4):  # derivatives r .. 2r-2 vanish at free ends
        np.testing.assert_allclose(traj(0.0, q), 0.0, atol=1e-9)
        np.testing.assert_allclose(traj(5.0, q), 0.0, atol=1e-9)


@pytest.mark.parametrize("scale", [MIN_DURATION, 1e-3, 1e3, MAX_DURATION])
def test_extreme_durations_against_high_precision(scale):
    rng = np.random.default_rng(7)
    durations = scale * (np.array([1.0, 1.5, 1.2]) if scale < 1 else np.array([1.0, 0.6, 0.8]))
    waypoints = rng.normal(size=(4, 1))
    times = np.concatenate([[0.0], np.cumsum(durations)])
    for r in (3, 4, 6):
        result = plan(waypoints, times, r)
        want = solve_mpmath(waypoints[:, 0], durations, r, rest_fixed(4, r), dps=150)
        assert_coefficients_close(result.trajectory.coefficients[:, :, 0], want, durations, 1e-11)


def test_time_scaling_invariance():
    rng = np.random.default_rng(11)
    wp = rng.normal(size=(5, 3))
    times = np.array([0.0, 1.0, 2.2, 3.0, 4.5])
    base = plan(wp, times, "snap").trajectory
    for alpha in (1e-3, 1e3):
        scaled = plan(wp, alpha * times, "snap").trajectory
        ts = np.linspace(0, 4.5, 101)
        np.testing.assert_allclose(scaled(alpha * ts), base(ts), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(
            scaled(alpha * ts, 2) * alpha**2, base(ts, 2), rtol=1e-8, atol=1e-8
        )


def test_batch_matches_individual_solves():
    rng = np.random.default_rng(5)
    wp = rng.normal(size=(50, 4, 3))
    times = np.sort(rng.uniform(0, 1, (50, 4)), axis=1) + np.arange(4) * 1.0
    batch = plan_batch(wp, times, "snap", start={1: rng.normal(size=(50, 3))})
    assert len(batch) == 50
    for b in (0, 17, 49):
        single = plan(wp[b], times[b], "snap", start={1: batch.node_derivatives[b, 0, 1]})
        np.testing.assert_allclose(
            batch.coefficients[b], single.trajectory.coefficients, rtol=1e-12, atol=1e-12
        )
        assert batch.cost[b] == pytest.approx(single.cost, rel=1e-12)
        np.testing.assert_allclose(batch[b].trajectory(times[b]), wp[b], atol=1e-12)


def test_batch_leaves_the_callers_arrays_writeable_and_unchanged():
    rng = np.random.default_rng(6)
    wp = rng.normal(size=(3, 4, 2))
    times = np.tile(np.arange(4.0), (3, 1))
    before = (wp.copy(), times.copy())
    batch = plan_batch(wp, times)
    assert wp.flags.writeable and times.flags.writeable
    np.testing.assert_array_equal(wp, before[0])
    np.testing.assert_array_equal(times, before[1])
    wp[0, 0, 0] += 1.0  # the result does not share the caller's memory
    np.testing.assert_allclose(batch.coefficients[0, 0, 0], before[0][0, 0], atol=1e-12)


def test_a_flat_list_is_one_axis():
    """The paper's [0, 2, 3, 1] as a plain list plans the same as the column (n, 1)."""
    flat = plan([0, 2, 3, 1], [0, 1, 3, 5]).trajectory
    column = plan(np.array([[0.0], [2.0], [3.0], [1.0]]), [0, 1, 3, 5]).trajectory
    assert flat.dimension == 1
    np.testing.assert_array_equal(flat.coefficients, column.coefficients)


def test_orders_by_name_and_number():
    wp, t = [[0.0], [1.0], [0.0]], [0.0, 1.0, 2.0]
    assert plan(wp, t, "snap").trajectory.degree == 7
    assert plan(wp, t, "jerk").trajectory.degree == 5
    assert plan(wp, t, 1).trajectory(0.5)[0] == pytest.approx(0.5)  # piecewise linear
    assert plan(wp, t, 8).trajectory.degree == 15


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"waypoints": [[0.0]], "times": [0.0]}, "at least 2 points"),
        (
            {"times": [0.0, 1.0, 1.0]},
            r"`times` must be strictly increasing; times\[2\]=1.0 <= times\[1\]=1.0",
        ),
        (
            {"waypoints": [[0.0, 0.0], [np.nan, 1.0], [2.0, 2.0]]},
            r"`waypoints` must be finite; waypoints\[1, 0\]=nan",
        ),
        ({"times": [0.0, np.inf, 3.0]}, r"times\[1\]=inf"),
        ({"times": [0.0, 1.0]}, r"one entry per waypoint: 3"),
        ({"waypoints": 5.0}, "must have 2 or 3 dimension"),
        ({"order": "crackles"}, "`order` must be one of"),
        ({"order": 9}, "between 1 and 8"),
        ({"order": 2.5}, "a name or an integer"),
        ({"start": {4: [0.0, 0.0]}}, r"only derivatives 1..3 can be fixed"),
        ({"order": 1, "start": {1: [0.0, 0.0]}}, "piecewise linear and fixes no derivative"),
        ({"times": [[0.0, 1.0, 2.0]]}, "`times` must have 1 dimension"),
        ({"start": {0: [0.0, 0.0]}}, "position at a node is its waypoint"),
        ({"start": {1: [0.0, 0.0, 0.0]}}, r"`start\[1\]` must have shape \(2,\)"),
        ({"start": "moving"}, "'rest', 'free' or a mapping"),
        ({"derivatives": {0: {1: [0.0, 0.0]}}}, "is an end node; give its constraints in `start`"),
        ({"derivatives": {5: {1: [0.0, 0.0]}}}, "out of range for 3 waypoints"),
        ({"derivatives": {1: {1: "fast"}}}, "must be a value or 'free'"),
        ({"times": [0.0, 1e-7, 1.0]}, r"segment 0 lasts 1e-07 s, outside the supported range"),
        ({"times": [0.0, 2e6, 3e6]}, r"segment 0 lasts 2e\+06 s, outside the supported range"),
        (
            {"times": [0.0, 1.0, 20001.0]},
            "for order 4 adjacent durations may differ by a factor of at most 10000",
        ),
        (
            {
                "waypoints": [[0.0, 0.0], [1.0, 1.0]],
                "times": [0.0, 1.0],
                "start": "free",
                "end": "free",
            },
            "unique",
        ),
    ],
)
def test_invalid_input(kwargs, match):
    args = {
        "waypoints": [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]],
        "times": [0.0, 1.0, 2.0],
        "order": "snap",
    }
    args.update(kwargs)
    with pytest.raises(InvalidInputError, match=match):
        plan(**args)


def test_contradictory_node_specifications():
    with pytest.raises(InvalidInputError, match="already constrains"):
        MinimumDerivativeProblem(
            [[0.0], [1.0], [2.0]], [0, 1, 2], derivatives={1: {1: [0.0]}, -2: {2: [0.0]}}
        )
    with pytest.raises(InvalidInputError, match="shape \\(B, n, D\\)"):
        plan_batch([[0.0], [1.0]], [0, 1])
    with pytest.raises(InvalidInputError, match="use `plan_batch`"):
        plan(np.zeros((2, 3, 1)), [0, 1, 2])


def test_result_is_checked_and_inputs_untouched():
    wp = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]])
    times = np.array([0.0, 1.0, 2.0])
    wp0, t0 = wp.copy(), times.copy()
    result = plan(wp, times)
    np.testing.assert_array_equal(wp, wp0)
    np.testing.assert_array_equal(times, t0)
    assert result.residual < 1e-12
    assert result.cost == pytest.approx(result.trajectory.cost(4), rel=1e-12)
    assert result.node_derivatives.shape == (3, 4, 2)


def test_batch_with_constraints_matches_single_solves():
    rng = np.random.default_rng(21)
    wp = rng.normal(size=(6, 9, 3))
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.7, 1.4, 8))])
    kwargs = {
        "start": {1: np.ones(3)},
        "end": "free",
        "derivatives": {3: {2: [0.1, 0.0, -0.2]}, 5: {1: "free"}},
    }
    for r in (3, 4, 6):
        batch = plan_batch(wp, times, r, **kwargs)
        for b in (0, 5):
            single = plan(wp[b], times, r, **kwargs)
            np.testing.assert_allclose(
                batch.coefficients[b], single.trajectory.coefficients, rtol=1e-12, atol=1e-12
            )
        traj = batch[2].trajectory
        np.testing.assert_allclose(traj(times[3], 2), [0.1, 0.0, -0.2], atol=1e-9)
        np.testing.assert_allclose(traj(times[0], 1), np.ones(3), atol=1e-9)


def test_problem_owns_copies_of_its_inputs():
    wp = np.zeros((2, 3, 2))
    wp[:, 1] = 1.0
    wp[:, 2] = [2.0, 0.0]
    times = np.array([[0.0, 1.0, 2.0], [0.0, 1.5, 3.0]])
    problem = MinimumDerivativeProblem(wp, times)
    assert wp.flags.writeable and times.flags.writeable
    wp[0, 1, 0] = 5.0
    times[1, 2] = 9.0
    assert problem.waypoints[0, 1, 0] == 1.0 and problem.times[1, 2] == 3.0
    single = np.array([[0.0], [1.0]])
    p1 = MinimumDerivativeProblem(single, [0.0, 1.0])
    single[1, 0] = 7.0
    assert p1.waypoints[1, 0] == 1.0


def test_a_long_plan_passes_its_waypoints_and_is_smooth():
    rng = np.random.default_rng(9)
    M = 1500
    wp = np.cumsum(rng.normal(size=(M + 1, 3)), axis=0)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.8, 1.2, M))])
    traj = plan(wp, times).trajectory
    np.testing.assert_allclose(traj(times), wp, atol=1e-9)
    for q in range(7):
        jump, size = jumps_from_coefficients(traj, q)
        assert np.all(jump <= 1e-8 * (1 + size.max()))
