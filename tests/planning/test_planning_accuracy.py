"""Accuracy of the planner at uneven durations, against a 120-digit reference.

The reference (``reference_qp.solve_conditions_mpmath``) solves the optimality conditions
as a dense system in mpmath, in local time, with no scaling and no code shared with the
compiled solver. Errors are measured on the normalised coefficients ``c_j T^j`` relative to
their largest value, as in ``test_planning``.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_qp import solve_conditions_mpmath

from quadtraj import NumericalError, plan
from quadtraj.planning.problem import MAX_DURATION, MAX_DURATION_RATIO, MIN_DURATION


def patterns(q: float) -> dict[str, list[float]]:
    """Short pieces between long ones, long between short, and a graded sequence."""
    return {
        "short": [1.0, 1.0 / q, 1.0, 1.0 / q, 1.0],
        "long": [1.0 / q, 1.0, 1.0 / q, 1.0, 1.0 / q],
        "graded": [1.0, 1.0 / q, q**-0.5, 1.0],
    }


def relative_error(r, durations, waypoints, *, start="rest", end="rest", derivatives=None):
    durations = np.asarray(durations, dtype=float)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    durations = np.diff(times)  # what the planner sees
    n = len(times)
    got = plan(waypoints[:, None], times, r, start=start, end=end, derivatives=derivatives)
    fixed, free = {}, set()
    for node, spec in ((0, start), (n - 1, end)):
        for k in range(1, r):
            if spec == "free":
                free.add((node, k))
            else:
                fixed[(node, k)] = 0.0
    for node, spec in (derivatives or {}).items():
        for k, value in spec.items():
            fixed[(node, k)] = float(value[0])
    want = solve_conditions_mpmath(waypoints, durations, r, fixed, free, dps=120)
    scale = durations[:, None] ** np.arange(2 * r)
    g, w = got.trajectory.coefficients[:, :, 0] * scale, want * scale
    return float(np.abs(g - w).max() / np.abs(w).max()), got.residual


# the targets: r = 3, 4 to 1e-10 up to 1e4; r = 5, 6 to 1e-9 up to 100; r = 7, 8
# to 1e-8 up to 10
TARGETS = [
    (3, 1e4, 1e-10),
    (4, 1e4, 1e-10),
    (5, 100.0, 1e-9),
    (6, 100.0, 1e-9),
    (7, 10.0, 1e-8),
    (8, 10.0, 1e-8),
]


@pytest.mark.parametrize(("r", "q", "tol"), TARGETS)
@pytest.mark.parametrize("kind", ["short", "long", "graded"])
def test_uneven_durations_against_high_precision(r, q, tol, kind):
    rng = np.random.default_rng(r)
    durations = patterns(q * (1 - 1e-9))[kind]  # just inside the limit after rounding
    waypoints = rng.normal(size=len(durations) + 1) * 3
    err, residual = relative_error(r, durations, waypoints)
    assert err <= tol
    assert residual <= 1e-9


@pytest.mark.parametrize("where", ["shortest at the minimum", "longest at the maximum"])
def test_common_time_scale_at_both_ends_of_the_range(where):
    # the shortest piece at 1e-6 s, or the longest at 1e6 s, with a ratio of 1e4 (snap)
    q = 1e4 * (1 - 1e-9)
    base = np.array(patterns(q)["short"])
    scale = (
        MIN_DURATION * q * (1 + 1e-9) if where.startswith("shortest") else MAX_DURATION * (1 - 1e-9)
    )
    durations = base * scale
    assert durations.min() >= MIN_DURATION and durations.max() <= MAX_DURATION
    waypoints = np.random.default_rng(1).normal(size=len(base) + 1)
    err, _ = relative_error(4, durations, waypoints)
    assert err <= 1e-10


def test_free_ends_and_fixed_interior_derivatives_at_uneven_durations():
    rng = np.random.default_rng(8)
    durations = [1.0, 1e-3, 2.0, 0.5]
    waypoints = rng.normal(size=5)
    derivatives = {2: {1: [0.7], 2: [-0.3]}}
    err, _ = relative_error(
        4, durations, waypoints, start="free", end="rest", derivatives=derivatives
    )
    assert err <= 1e-10
    err, _ = relative_error(5, [1.0, 0.02, 1.0], rng.normal(size=4), start="rest", end="free")
    assert err <= 1e-9


def test_residual_detects_an_inaccurate_solve_beyond_the_limits():
    # order 8 at a ratio of 1000, far beyond its limit of 10: the compiled solve (called
    # directly, without the ratio check) reports a large residual, and the solution is
    # indeed wrong against the reference; the planner raises on it
    from quadtraj import _core

    r, q = 8, 1e3
    durations = np.array([1.0, q])
    times = np.concatenate([[0.0], np.cumsum(durations)])
    waypoints = np.array([0.3, -1.2, 0.8])
    fixed = np.ones((3, r - 1), np.uint8)
    fixed[1] = 0
    coef, _, _, residual, _ = _core.solve_min_derivative(
        r, times[None], waypoints[None, :, None], fixed, np.zeros((1, 3, r - 1, 1))
    )
    rest = {(node, k): 0.0 for node in (0, 2) for k in range(1, r)}
    want = solve_conditions_mpmath(waypoints, durations, r, rest, dps=120)
    scale = durations[:, None] ** np.arange(2 * r)
    err = np.abs(coef[0, :, :, 0] * scale - want * scale).max() / np.abs(want * scale).max()
    assert residual[0] > 1e-9
    assert err > 1e-9  # the flag was right: the answer is off
    from quadtraj.planning.solver import _check

    with pytest.raises(NumericalError, match="lost accuracy"):
        problem = type("P", (), {"order": r, "num_segments": 2})()
        _check(problem, coef, np.zeros((1, 1)), residual, np.zeros((1, 1)), times[None])


def test_limits_table_matches_the_targets():
    # the published limits cover the targets above
    for r, q, _ in TARGETS:
        assert MAX_DURATION_RATIO[r] >= q
