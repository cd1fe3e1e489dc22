"""Time allocation: exact gradients, KKT points, bounds, search and errors."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import minimize

from quadtraj.errors import InfeasibleError, InvalidInputError
from quadtraj.planning.allocation import KKT_TOLERANCE, allocate_times, kkt_residual
from quadtraj.planning.allocation_solver import duration_ratio_limit
from quadtraj.planning.plan import plan
from quadtraj.planning.problem import MAX_DURATION, MIN_DURATION
from quadtraj.planning.sensitivity import duration_gradient, waypoint_gradient

PAPER_NODES = np.array(
    [[0.0426, -0.0743, -0.5], [1.3905, 1.2813, 0.25], [1.7822, 2.3309, 0.75], [3.4758, 3.4679, 0.0]]
)


def _energy(waypoints, durations, order="snap", **kw) -> float:
    return plan(waypoints, np.r_[0.0, np.cumsum(durations)], order, **kw).cost


def _fd_gradient(waypoints, durations, order="snap", rel=1e-5, **kw) -> np.ndarray:
    """Central differences of the planner's cost, independent of the analytic formula."""
    g = np.zeros(durations.size)
    for i in range(durations.size):
        h = rel * durations[i]
        up, dn = durations.copy(), durations.copy()
        up[i] += h
        dn[i] -= h
        g[i] = (_energy(waypoints, up, order, **kw) - _energy(waypoints, dn, order, **kw)) / (2 * h)
    return g


CONDITIONS = [
    {},
    {"start": {1: [0.5, -0.2, 0.1]}, "end": "free"},
    {"derivatives": {2: {1: [0.0, 1.0, 0.0]}}},
]


@pytest.mark.parametrize("order", ["jerk", "snap", 2, 5])
@pytest.mark.parametrize("conditions", CONDITIONS)
def test_duration_gradient_matches_finite_differences(order, conditions):
    rng = np.random.default_rng(7)
    for _ in range(3):
        w = rng.normal(size=(6, 3))
        t = rng.uniform(0.4, 2.5, size=5)
        res = plan(w, np.r_[0.0, np.cumsum(t)], order, **conditions)
        exact = duration_gradient(res)
        fd = _fd_gradient(w, t, order, **conditions)
        np.testing.assert_allclose(exact, fd, rtol=2e-6, atol=2e-6 * np.abs(exact).max())


def test_waypoint_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    w = rng.normal(size=(5, 2))
    times = np.r_[0.0, np.cumsum(rng.uniform(0.5, 2.0, size=4))]
    kw = {"start": {1: [1.0, 0.0]}}
    exact = waypoint_gradient(plan(w, times, **kw))
    fd = np.zeros_like(w)
    for i in range(w.shape[0]):
        for d in range(w.shape[1]):
            up, dn = w.copy(), w.copy()
            up[i, d] += 1e-6
            dn[i, d] -= 1e-6
            fd[i, d] = (plan(up, times, **kw).cost - plan(dn, times, **kw).cost) / 2e-6
    np.testing.assert_allclose(exact, fd, rtol=1e-6, atol=1e-6 * np.abs(exact).max())


def _check_kkt_by_finite_differences(res, w, lo, hi, weight, total=None, tol=1e-5):
    """KKT conditions from an independent finite-difference gradient."""
    t = res.durations
    g = _fd_gradient(w, t) + weight
    at_lo = np.isclose(t, lo, rtol=1e-9, atol=0)
    at_hi = np.isclose(t, hi, rtol=1e-9, atol=0)
    free = ~(at_lo | at_hi)
    scale = np.abs(g - weight).max() + weight
    nu = -np.median(g[free]) if (total is not None and free.any()) else 0.0
    assert np.all(np.abs(g[free] + nu) <= tol * scale)
    assert np.all(g[at_lo] + nu >= -tol * scale)  # pushing against the lower bound
    assert np.all(g[at_hi] + nu <= tol * scale)


def test_free_total_optimum_is_a_kkt_point_with_the_scaling_identity():
    rng = np.random.default_rng(11)
    w = np.cumsum(rng.normal(size=(8, 3)), axis=0)
    res = allocate_times(w, "snap", time_weight=2.0)
    assert res.status == "converged" and res.kkt_residual <= KKT_TOLERANCE
    _check_kkt_by_finite_differences(res, w, 1e-4, 1e4, 2.0)
    # rest to rest the energy scales as a**(1 - 2r) with the durations; stationarity in
    # the common scale gives E = w * sum(T) / (2r - 1) exactly at the optimum
    assert res.energy == pytest.approx(2.0 * res.durations.sum() / 7.0, rel=1e-7)
    assert res.objective == pytest.approx(res.energy + 2.0 * res.durations.sum(), rel=1e-14)
    assert res.energy == pytest.approx(res.trajectory.cost(4), rel=1e-10)
    np.testing.assert_allclose(res.times, np.r_[0.0, np.cumsum(res.durations)], rtol=1e-14)


def test_bounds_and_fixed_total_hold_on_the_papers_course():
    res = allocate_times(PAPER_NODES, "snap", 1.0, 1.0, 3.0, total_duration=6.0)
    assert res.status == "converged" and res.kkt_residual <= KKT_TOLERANCE
    assert np.all(res.durations >= 1.0) and np.all(res.durations <= 3.0)
    assert res.times[-1] == pytest.approx(6.0, abs=1e-12)
    _check_kkt_by_finite_differences(res, PAPER_NODES, 1.0, 3.0, 1.0, total=6.0)
    assert res.durations[1] == pytest.approx(1.0, abs=1e-12)  # the lower bound is active


def test_grid_search_finds_no_better_point_with_a_fixed_total():
    w = PAPER_NODES
    res = allocate_times(w, "snap", 1.0, 1.0, 3.0, total_duration=6.0)
    best = np.inf
    for t1 in np.linspace(1.0, 3.0, 41):
        for t2 in np.linspace(1.0, 3.0, 41):
            t3 = 6.0 - t1 - t2
            if 1.0 <= t3 <= 3.0:
                best = min(best, _energy(w, np.array([t1, t2, t3])))
    assert res.energy <= best + 1e-9


def test_grid_search_finds_no_better_point_with_a_free_total():
    w = np.array([[0.0, 0.0], [1.0, 0.5], [1.5, 2.0]])
    res = allocate_times(w, "jerk", 0.5, 0.3, 4.0)
    grid = np.linspace(0.3, 4.0, 75)
    best = min(_energy(w, np.array([a, b]), "jerk") + 0.5 * (a + b) for a in grid for b in grid)
    assert res.objective <= best + 1e-9


def test_multi_start_finds_no_better_point():
    rng = np.random.default_rng(5)
    w = np.cumsum(rng.normal(size=(5, 3)), axis=0)
    res = allocate_times(w, "snap", 1.0, 0.5, 4.0, total_duration=8.0)
    for _ in range(6):
        x0 = rng.dirichlet(np.ones(4)) * 8.0
        x0 = np.clip(x0, 0.5, 4.0)
        other = minimize(
            lambda t: _energy(w, t),
            x0,
            method="SLSQP",
            bounds=[(0.5, 4.0)] * 4,
            constraints=[{"type": "eq", "fun": lambda t: t.sum() - 8.0}],
            options={"ftol": 1e-12, "maxiter": 300},
        )
        assert res.energy <= other.fun + 1e-7 * other.fun


def test_upper_bound_on_the_total():
    rng = np.random.default_rng(2)
    w = np.cumsum(rng.normal(size=(5, 3)), axis=0)
    free = allocate_times(w, "snap", 1.0)
    loose = allocate_times(w, "snap", 1.0, max_total_duration=2.0 * free.durations.sum())
    np.testing.assert_allclose(loose.durations, free.durations, rtol=1e-5)
    cap = 0.8 * free.durations.sum()
    tight = allocate_times(w, "snap", 1.0, max_total_duration=cap)
    fixed = allocate_times(w, "snap", 1.0, total_duration=cap)
    assert tight.durations.sum() == pytest.approx(cap, rel=1e-12)
    np.testing.assert_allclose(tight.durations, fixed.durations, rtol=1e-5)
    assert tight.status == "converged"


@pytest.mark.parametrize("initial", ["nfabian", "trapezoid", "constant_speed", None])
def test_initial_guesses_reach_the_same_optimum(initial):
    w = PAPER_NODES
    res = allocate_times(w, "snap", 1.0, 0.5, 5.0, initial=initial)
    ref = allocate_times(w, "snap", 1.0, 0.5, 5.0, initial=[1.0, 1.0, 1.0])
    np.testing.assert_allclose(res.durations, ref.durations, rtol=1e-5)


def test_long_course_converges():
    rng = np.random.default_rng(0)
    w = np.cumsum(rng.normal(size=(201, 3)), axis=0)
    res = allocate_times(w, "snap", 1.0, 0.2, 5.0, total_duration=300.0)
    assert res.status == "converged"
    assert res.durations.sum() == pytest.approx(300.0, rel=1e-13)
    assert np.all((res.durations >= 0.2) & (res.durations <= 5.0))


def test_kkt_residual_detects_a_non_stationary_point():
    res = plan(PAPER_NODES, [0.0, 2.0, 4.0, 6.0])
    value, _ = kkt_residual(duration_gradient(res), 1.0, np.full(3, 2.0), 1.0, 3.0, 6.0, "equal")
    assert value > 0.1


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"min_duration": 2.5, "total_duration": 6.0}, InfeasibleError, "sum of the minimum"),
        ({"max_duration": 1.5, "total_duration": 6.0}, InfeasibleError, "sum of the maximum"),
        ({"min_duration": 2.5, "max_total_duration": 6.0}, InfeasibleError, "sum of the minimum"),
        ({"min_duration": 2.0, "max_duration": 1.0}, InvalidInputError, "exceeds `max_duration`"),
        ({"min_duration": 0.0}, InvalidInputError, r"`min_duration` must be positive"),
        ({"max_duration": [1.0, -1.0, 2.0]}, InvalidInputError, r"max_duration\[1\]=-1.0"),
        ({"min_duration": [1.0, 1.0]}, InvalidInputError, r"shape \(3,\)"),
        ({"min_duration": MIN_DURATION / 10}, InvalidInputError, "supported range"),
        ({"total_duration": -1.0}, InvalidInputError, "`total_duration` must be positive"),
        ({"total_duration": 6.0, "max_total_duration": 7.0}, InvalidInputError, "at most one"),
        ({"time_weight": -1.0}, InvalidInputError, "`time_weight` must be >= 0"),
        ({"time_weight": 0.0}, InvalidInputError, "no minimiser"),
        ({"initial": [1.0, 0.0, 1.0]}, InvalidInputError, r"initial\[1\]"),
        ({"initial": "magic"}, InvalidInputError, "`initial` must be"),
        ({"max_iterations": 0}, InvalidInputError, "`max_iterations` must be a positive integer"),
        ({"max_iterations": 2.5}, InvalidInputError, "`max_iterations` must be a positive integer"),
        ({"tol": "tight"}, InvalidInputError, "`tol` must be an array of numbers"),
        (
            {"initial": [1e-4, 2.0, 1.0]},
            InvalidInputError,
            r"`initial`: adjacent .* limit factor 10000",
        ),
    ],
)
def test_bad_input_raises(kwargs, error, match):
    with pytest.raises(error, match=match):
        allocate_times(PAPER_NODES, "snap", **kwargs)


def test_single_waypoint_raises():
    with pytest.raises(InvalidInputError, match="at least 2 points"):
        allocate_times([[0.0, 0.0]])


def test_optimum_beyond_the_planners_ratio_limit_is_reported_not_raised(caplog):
    # a 1 mm hop next to a 100 m leg: minimum snap wants durations 42x apart, which it
    # now reaches; order 8 wants more than its limit, so the optimiser stops there and says so
    w = np.array([[0.0], [1e-3], [100.0]])
    snap = allocate_times(w, "snap", 1.0)
    assert snap.status == "converged" and snap.kkt_residual < 1e-6
    assert snap.durations.max() / snap.durations.min() > 30  # the old limit of snap
    limit = duration_ratio_limit(8)
    with caplog.at_level("WARNING"):
        res = allocate_times(w, 8, 1.0, max_iterations=50)
    assert res.status == "not_converged" and "KKT residual" in caplog.text
    assert res.durations.max() / res.durations.min() <= limit


@pytest.mark.parametrize("kind", ["equal", "upper", "none"])
def test_kkt_residual_minimises_over_the_multiplier(kind):
    rng = np.random.default_rng(4)
    for _ in range(20):
        g = rng.normal(size=6)
        t = rng.choice([1.0, 2.0, 3.0], size=6)  # lower bound 1, upper 3, else free
        value, nu = kkt_residual(g, 0.5, t, 1.0, 3.0, t.sum(), kind)
        s = g + 0.5

        def worst(n, s=s, t=t):
            x = s + np.asarray(n, dtype=float)[..., None]
            v = np.where(t == 1.0, np.maximum(-x, 0), np.abs(x))
            return np.where(t == 3.0, np.maximum(x, 0), v).max(axis=-1)

        grid = np.linspace(-5, 5, 20001)
        grid = {"equal": grid, "upper": grid[grid >= 0], "none": np.array([0.0])}[kind]
        brute = worst(grid).min()
        scale = np.abs(g).max() + 0.5
        assert value == pytest.approx(worst(nu) / scale, abs=1e-14)
        assert value <= brute / scale + 1e-12


def test_zero_time_weight_with_an_upper_total_fills_it():
    res = allocate_times(PAPER_NODES, "snap", 0.0, max_total_duration=7.0)
    assert res.durations.sum() == pytest.approx(7.0, rel=1e-12)
    assert res.status == "converged"
    assert res.objective == pytest.approx(res.energy)
    assert not res.durations.flags.writeable


def test_fit_total_meets_the_sum_with_one_common_factor():
    from scipy.optimize import brentq

    from quadtraj.planning.allocation_solver import fit_total

    rng = np.random.default_rng(9)
    for _ in range(50):
        m = int(rng.integers(1, 40))
        shape = rng.uniform(0.1, 3.0, m)
        lo = rng.uniform(0.05, 0.5, m)
        hi = lo + rng.uniform(0.1, 4.0, m)
        total = float(rng.uniform(lo.sum(), hi.sum()))
        out = fit_total(shape, lo, hi, total)
        assert out.sum() == pytest.approx(total, rel=1e-14)

        # the reference: the factor by a root finder on the clipped sum
        def excess(a, shape=shape, lo=lo, hi=hi, total=total):
            return np.clip(a * shape, lo, hi).sum() - total

        a = brentq(excess, 1e-6, 1e6, xtol=1e-14)
        np.testing.assert_allclose(out, np.clip(a * shape, lo, hi), rtol=1e-10)
    np.testing.assert_array_equal(fit_total(np.ones(3), np.ones(3), np.full(3, 2.0), 9.0), 2.0)
    np.testing.assert_array_equal(fit_total(np.ones(3), np.ones(3), np.full(3, 2.0), 1.0), 1.0)


def _slsqp_reference(w, weight, lo, hi, total=None, kind="none", order="snap"):
    """scipy's SLSQP on the exact objective and gradient from several starts: the best."""
    m = w.shape[0] - 1
    rng = np.random.default_rng(1)

    def fun(t):
        res = plan(w, np.r_[0.0, np.cumsum(t)], order)
        return res.cost + weight * t.sum(), duration_gradient(res) + weight

    cons = []
    if kind != "none":
        cons = [
            {
                "type": "eq" if kind == "equal" else "ineq",
                "fun": lambda t: total - t.sum(),
                "jac": lambda t: -np.ones_like(t),
            }
        ]
    best = np.inf
    for _ in range(3):
        x0 = np.clip(rng.uniform(0.5, 2.0, m), lo, hi)
        if kind != "none":
            x0 = x0 * min(1.0, total / x0.sum()) if kind == "upper" else x0 * total / x0.sum()
        res = minimize(
            fun,
            x0,
            jac=True,
            method="SLSQP",
            bounds=[(lo, hi)] * m,
            constraints=cons,
            options={"ftol": 1e-14, "maxiter": 500},
        )
        if (
            kind == "none"
            or abs(res.x.sum() - total) < 1e-9
            or (kind == "upper" and res.x.sum() <= total)
        ):
            best = min(best, res.fun)
    return best


@pytest.mark.parametrize(
    ("m", "total", "kind"),
    [(4, None, "none"), (12, None, "none"), (12, 14.0, "equal"), (15, 12.0, "upper")],
)
def test_newton_reaches_the_slsqp_optimum(m, total, kind):
    # 12 and 15 segments take the banded Hessian (more than 2 b + 1 = 9 segments)
    rng = np.random.default_rng(m)
    w = np.cumsum(rng.normal(size=(m + 1, 3)), axis=0)
    kw = {"total_duration": total} if kind == "equal" else {"max_total_duration": total}
    res = allocate_times(w, "snap", 1.0, 0.3, 4.0, **(kw if total else {}))
    assert res.status == "converged" and res.kkt_residual <= KKT_TOLERANCE
    ref = _slsqp_reference(w, 1.0, 0.3, 4.0, total, kind)
    assert res.objective <= ref * (1 + 1e-9)  # SLSQP finds no better point
    if kind != "upper":
        _check_kkt_by_finite_differences(res, w, 0.3, 4.0, 1.0, total=total)


def _course_with_many_active_constraints():
    rng = np.random.default_rng(3)
    for m in (2, 5, 20, 60):  # the draws of a scan over course lengths; the last course
        w = np.cumsum(rng.normal(size=(m + 1, 3)), axis=0)
        rng.normal(size=m + 1)
    return w


@pytest.mark.parametrize(
    ("axes", "kwargs"),
    [
        (slice(None), {"order": 5, "max_total_duration": 90.0}),
        (slice(0, 1), {"total_duration": 72.0, "min_duration": 0.5, "max_duration": 2.0}),
    ],
)
def test_long_course_held_by_its_total_and_bounds_converges(axes, kwargs):
    # 60 segments whose optimum sits on the total (and, in 1-D, on 21 bounds): steps with a
    # tridiagonal Hessian crawl there, and the optimiser must leave them in time
    w = _course_with_many_active_constraints()[:, axes]
    res = allocate_times(w, time_weight=1.0, **kwargs)
    assert res.status == "converged" and res.kkt_residual <= KKT_TOLERANCE
    total = kwargs.get("total_duration", kwargs.get("max_total_duration"))
    assert res.durations.sum() == pytest.approx(total, rel=1e-12)


def _random_walk_pressed_on_its_total(seed):
    """A 1-D random walk of 20-69 segments whose optimum lies on its total (a scan's case)."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(20, 70))
    w = np.cumsum(rng.normal(size=(m + 1, 1)), axis=0)
    if seed % 2 == 0:
        kwargs = {"total_duration": 1.2 * m, "min_duration": 0.5, "max_duration": 2.0}
    else:
        kwargs = {"max_total_duration": 1.0 * m, "min_duration": 0.3, "max_duration": 3.0}
    return w, kwargs


@pytest.mark.parametrize("seed", [0, 1, 35])
def test_random_walk_pressed_on_its_total_converges(seed):
    # Outliers of dE/dT on bounds next to free segments: the projected step used to leave
    # them clipped (seeds 0, 1: "no step lowered the objective") or crawl with a
    # tridiagonal Hessian (seed 35, 300 iterations at residual 1)
    w, kwargs = _random_walk_pressed_on_its_total(seed)
    lo, hi = kwargs["min_duration"], kwargs["max_duration"]
    total = kwargs.get("total_duration", kwargs.get("max_total_duration"))
    res = allocate_times(w, time_weight=1.0, **kwargs)
    assert res.status == "converged" and res.kkt_residual <= KKT_TOLERANCE
    t = res.durations
    assert np.all(t >= lo) and np.all(t <= hi)
    assert t.sum() == pytest.approx(total, rel=1e-12)  # on the total in all three
    _check_kkt_by_finite_differences(res, w, lo, hi, 1.0, total=total)
    if seed == 1:  # SLSQP on the exact gradient finds no better point
        ref = _slsqp_reference(w, 1.0, lo, hi, total, "upper")
        assert res.objective <= ref * (1 + 1e-9)


def test_nearly_flat_energy_along_the_last_free_segment_converges():
    # 37 of 38 segments end on their upper bound; along the free one the energy is nearly
    # flat, its Newton step huge, and the search used to halve it 40 times without leaving
    # the lower bound ("no step lowered the objective" after 2 iterations)
    rng = np.random.default_rng(6)
    m = int(rng.integers(5, 80))
    w = np.cumsum(rng.normal(size=(m + 1, 3)), axis=0)
    res = allocate_times(w, time_weight=1.0, min_duration=0.5, max_duration=1.5)
    assert m == 38 and res.status == "converged" and res.kkt_residual <= KKT_TOLERANCE
    assert np.count_nonzero(res.durations >= 1.5 * (1 - 1e-9)) >= 30
    _check_kkt_by_finite_differences(res, w, 0.5, 1.5, 1.0)


def test_extreme_time_weights_start_without_overflow():
    # the start's time scale used to be formed as a product that overflows float64
    w = np.array([[0.0], [1.0], [2.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tiny = allocate_times(w, time_weight=2.2250738585072014e-308)
    # energy ~ T**-7 (snap) against time ~ 1e-308 T: the optimum is at the largest durations
    assert tiny.status == "converged"
    np.testing.assert_array_equal(tiny.durations, MAX_DURATION)
