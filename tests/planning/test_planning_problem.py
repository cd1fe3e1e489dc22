"""MinimumDerivativeProblem's re-timing and re-positioning: the same as building anew."""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj import InvalidInputError
from quadtraj.planning import MinimumDerivativeProblem, solve

W = np.array([[0.0, 0.0], [2.0, 1.0], [3.0, -1.0], [1.0, 0.5]])
T = np.array([0.5, 1.5, 3.5, 5.5])
KW = {"start": {1: [1.0, 0.0]}, "end": "free", "derivatives": {1: {2: [0.0, 0.3]}}}


def _same(a: MinimumDerivativeProblem, b: MinimumDerivativeProblem) -> None:
    for x, y in zip(a.solver_arrays(), b.solver_arrays(), strict=True):
        np.testing.assert_array_equal(x, y)
    ra, rb = solve(a), solve(b)
    coefficients = (
        (lambda r: r.coefficients) if a.batched else (lambda r: r.trajectory.coefficients)
    )
    np.testing.assert_array_equal(coefficients(ra), coefficients(rb))
    np.testing.assert_array_equal(ra.cost_per_axis, rb.cost_per_axis)


@pytest.mark.parametrize("order", ["jerk", "snap"])
def test_with_times_durations_waypoints_equal_a_fresh_problem(order):
    base = MinimumDerivativeProblem(W, T, order, **KW)
    t2 = np.array([0.5, 2.0, 3.0, 6.0])
    _same(base.with_times(t2), MinimumDerivativeProblem(W, t2, order, **KW))
    d = np.array([1.25, 0.75, 2.5])
    t3 = T[0] + np.concatenate([[0.0], np.cumsum(d)])
    _same(base.with_durations(d), MinimumDerivativeProblem(W, t3, order, **KW))
    w2 = W + np.array([0.5, -2.0])
    _same(base.with_waypoints(w2), MinimumDerivativeProblem(w2, T, order, **KW))
    # the original is untouched, and the copies do not share a solver cache
    np.testing.assert_array_equal(base.times, T)
    np.testing.assert_array_equal(base.waypoints, W)


def test_batch_with_durations_and_waypoints():
    Wb = np.stack([W, 2 * W])
    base = MinimumDerivativeProblem(Wb, T, "snap")
    d = np.array([[1.0, 2.0, 1.5], [0.5, 1.0, 1.0]])
    t = T[0] + np.concatenate([np.zeros((2, 1)), np.cumsum(d, axis=1)], axis=1)
    _same(base.with_durations(d), MinimumDerivativeProblem(Wb, t, "snap"))
    _same(base.with_waypoints(-Wb), MinimumDerivativeProblem(-Wb, T, "snap"))


def test_the_new_values_are_validated():
    base = MinimumDerivativeProblem(W, T, "snap")
    with pytest.raises(
        InvalidInputError, match=r"`durations` must be positive; durations\[1\]=-1.0"
    ):
        base.with_durations([1.0, -1.0, 1.0])
    with pytest.raises(InvalidInputError, match="one entry per segment: 3"):
        base.with_durations([1.0, 1.0])
    with pytest.raises(InvalidInputError, match="durations"):
        base.with_durations([1.0, np.nan, 1.0])
    with pytest.raises(InvalidInputError, match="supported range"):
        base.with_durations([1.0, 1e-9, 1.0])
    with pytest.raises(InvalidInputError, match=r"the problem's shape \(4, 2\); got \(4, 3\)"):
        base.with_waypoints(np.zeros((4, 3)))
    with pytest.raises(InvalidInputError, match="waypoints"):
        base.with_waypoints(np.full((4, 2), np.inf))
    with pytest.raises(InvalidInputError, match="strictly increasing"):
        base.with_times([0.0, 2.0, 1.0, 3.0])
