"""The two formulations of the compiled solve, each against a 50-digit reference.

The node system (block Cholesky in the node derivatives) is used for r = 2 .. 4 up to a
measured adjacent-duration ratio; the continuity system (banded LU in the coefficients)
for everything else. Both are called here directly through ``formulation`` (1: nodes,
2: continuity), then the automatic choice is checked to be the one documented, and the
shared-times batch (one factorisation for many problems) against one-by-one solves.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_qp import solve_conditions_mpmath

from quadtraj import _core, plan, plan_batch

NODE_RATIO = {2: 1e6, 3: 20.0, 4: 3.0}  # min_derivative.hpp, node_ratio_limit


def solve(r, durations, waypoints, formulation, *, fixed=None, values=None):
    times = np.concatenate([[0.0], np.cumsum(durations)])
    n = len(times)
    if fixed is None:
        fixed = np.ones((n, r - 1), np.uint8)
        fixed[1:-1] = 0
    if values is None:
        values = np.zeros((n, r - 1))
    coef, _, _, residual, nodes = _core.solve_min_derivative(
        r, times[None], waypoints[None, :, None], fixed, values[None, :, :, None], 1, formulation
    )
    return coef[0, :, :, 0], residual[0], np.diff(times), nodes[0, :, :, 0]


def reference(r, durations, waypoints, fixed_mask, values):
    n = len(durations) + 1
    fixed, free = {}, set()
    for node in range(n):
        for k in range(1, r):
            if fixed_mask[node, k - 1]:
                fixed[(node, k)] = float(values[node, k - 1])
            elif node in (0, n - 1):
                free.add((node, k))
    return solve_conditions_mpmath(waypoints, durations, r, fixed, free, dps=50)


def relative_error(got, want, durations, r):
    scale = durations[:, None] ** np.arange(2 * r)
    return float(np.abs(got * scale - want * scale).max() / np.abs(want * scale).max())


def durations_with_ratio(rng, q, count=9):
    """Random durations whose adjacent ratios reach (just under) q."""
    d = np.ones(count)
    d[1::2] = 1.0 / (q * (1 - 1e-9))
    return d * rng.uniform(0.5, 2.0)


@pytest.mark.parametrize("r", [2, 3, 4])
@pytest.mark.parametrize("formulation", [1, 2])
def test_both_formulations_agree_with_the_reference_where_the_node_system_is_used(r, formulation):
    rng = np.random.default_rng(r)
    for q in (1.0, 2.0, NODE_RATIO[r] if r > 2 else 1e4):
        durations = durations_with_ratio(rng, q)
        waypoints = rng.normal(size=len(durations) + 1) * 3
        got, residual, dur, _ = solve(r, durations, waypoints, formulation)
        mask = np.ones((len(dur) + 1, r - 1), bool)
        mask[1:-1] = False
        want = reference(r, dur, waypoints, mask, np.zeros(mask.shape))
        assert relative_error(got, want, dur, r) <= 5e-13, (q, formulation)
        assert residual <= 1e-10


@pytest.mark.parametrize("formulation", [1, 2])
def test_free_ends_and_fixed_interior_derivatives_in_both_formulations(formulation):
    rng = np.random.default_rng(5)
    r, durations = 4, np.array([1.0, 0.6, 1.5, 0.8, 1.2])
    waypoints = rng.normal(size=6)
    n = 6
    fixed = np.zeros((n, r - 1), np.uint8)
    fixed[0] = 1  # rest start, free end
    fixed[2, 0] = fixed[3, 1] = 1  # a velocity at node 2, an acceleration at node 3
    values = np.zeros((n, r - 1))
    values[2, 0], values[3, 1] = 0.7, -0.4
    got, _, dur, nodes = solve(r, durations, waypoints, formulation, fixed=fixed, values=values)
    want = reference(r, dur, waypoints, fixed.astype(bool), values)
    assert relative_error(got, want, dur, r) <= 1e-12
    if formulation == 1:  # the node system returns fixed values as given
        assert nodes[2, 1] == 0.7 and nodes[3, 2] == -0.4
    np.testing.assert_allclose([nodes[2, 1], nodes[3, 2]], [0.7, -0.4], rtol=1e-14)


@pytest.mark.parametrize(("r", "q"), [(3, 1e3), (4, 100.0)])
def test_beyond_its_ratio_the_node_system_loses_digits_and_is_not_used(r, q):
    # the measured reason for the limit: the node system's error grows with the ratio,
    # the continuity system's does not; plan() takes the continuity system there
    rng = np.random.default_rng(7)
    durations = durations_with_ratio(rng, q)
    waypoints = rng.normal(size=len(durations) + 1)
    nodes, _, dur, _ = solve(r, durations, waypoints, 1)
    cont, _, _, _ = solve(r, durations, waypoints, 2)
    mask = np.ones((len(dur) + 1, r - 1), bool)
    mask[1:-1] = False
    want = reference(r, dur, waypoints, mask, np.zeros(mask.shape))
    assert relative_error(nodes, want, dur, r) > 1e-11
    assert relative_error(cont, want, dur, r) <= 1e-13
    times = np.concatenate([[0.0], np.cumsum(durations)])
    auto = plan(waypoints, times, r).trajectory.coefficients[:, :, 0]
    np.testing.assert_array_equal(auto, cont)


@pytest.mark.parametrize("r", [2, 3, 4, 5])
def test_automatic_choice_is_the_documented_one(r):
    rng = np.random.default_rng(11)
    durations = rng.uniform(0.8, 1.2, 12)  # ratios below 1.5: the node system for r <= 4
    waypoints = rng.normal(size=13)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    auto = plan(waypoints, times, r).trajectory.coefficients[:, :, 0]
    want = solve(r, durations, waypoints, 1 if r <= 4 else 2)[0]
    np.testing.assert_array_equal(auto, want)


def test_residual_of_the_node_system_catches_a_wrong_solution():
    # the node system's residual is the optimality condition evaluated from the returned
    # coefficients: perturb one free node derivative of a correct solve and the jump it
    # leaves is measured independently here, from the coefficients alone
    rng = np.random.default_rng(3)
    r, durations = 4, rng.uniform(0.8, 1.2, 6)
    waypoints = rng.normal(size=7)
    coef, residual, dur, _ = solve(r, durations, waypoints, 1)
    assert residual <= 1e-12

    def jumps(c):
        worst = 0.0
        for i in range(1, len(dur)):
            for k in range(r, 2 * r - 1):
                j = np.arange(k, 2 * r)
                left = np.sum(
                    c[i - 1, k:]
                    * np.array([np.prod(np.arange(x - k + 1, x + 1)) for x in j])
                    * dur[i - 1] ** (j - k)
                )
                right = c[i, k] * np.prod(np.arange(1, k + 1))
                s = min(dur[i - 1], dur[i]) ** k
                worst = max(worst, abs(left - right) * s)
        return worst

    assert jumps(coef) <= 1e-9
    bad = coef.copy()
    bad[2, 5] *= 1 + 1e-6  # a wrong high coefficient in one piece
    assert jumps(bad) > 1e3 * jumps(coef)


def test_shared_times_batch_matches_one_by_one():
    # many problems on the same node times: the node system's matrix factored once for
    # all, each problem solved with that factor by the arithmetic of its own solve, so
    # every output equals its own solve's bit for bit
    rng = np.random.default_rng(1)
    times = np.array([0.0, 1.0, 3.0, 5.0, 6.5])
    waypoints = rng.normal(size=(300, 5, 3))
    batch = plan_batch(waypoints, times)
    for b in (0, 17, 299):
        one = plan(waypoints[b], times)
        np.testing.assert_array_equal(batch.coefficients[b], one.trajectory.coefficients)
        np.testing.assert_array_equal(batch.cost_per_axis[b], one.cost_per_axis)
        np.testing.assert_array_equal(batch.node_derivatives[b], one.node_derivatives)
        assert batch.residual[b] == one.residual <= 1e-10
    # and with fixed interior derivatives, per problem values
    values = rng.normal(size=(300, 3))
    batch = plan_batch(waypoints, times, derivatives={2: {1: values}})
    for b in (0, 150):
        one = plan(waypoints[b], times, derivatives={2: {1: values[b]}})
        np.testing.assert_array_equal(batch.coefficients[b], one.trajectory.coefficients)
        np.testing.assert_array_equal(batch.node_derivatives[b, 2, 1], values[b])
    # a problem whose own solve leaves the node system (duration ratio 5 > 3 for snap)
    # is solved on its own in a batch too
    uneven = np.array([0.0, 1.0, 6.0, 7.0, 8.0])
    batch = plan_batch(waypoints[:5], uneven)
    one = plan(waypoints[3], uneven)
    np.testing.assert_array_equal(batch.coefficients[3], one.trajectory.coefficients)


def test_the_output_finiteness_check_is_exact():
    # one summing pass decides, the entry-wise test confirms a non-finite sum: finite
    # entries whose sum overflows are finite, a NaN or an infinity anywhere is not
    from quadtraj.planning.solver import _all_finite

    big = np.full((4, 3), 1e308)
    assert _all_finite(big)
    for bad in (np.nan, np.inf, -np.inf):
        x = np.ones((5, 2, 3))
        x[3, 1, 2] = bad
        assert not _all_finite(x)
    x = np.array([np.inf, -np.inf])  # sums to NaN
    assert not _all_finite(x)
