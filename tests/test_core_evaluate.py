"""The compiled evaluation of PiecewisePolynomial against scipy's PPoly and numpy's polyval."""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj import InvalidInputError, NumericalError, PiecewisePolynomial


@pytest.mark.parametrize("order", ["sorted", "shuffled"])
def test_evaluation_matches_ppoly_for_every_derivative(order):
    rng = np.random.default_rng(3)
    M, K, D = 50, 8, 3
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 2.0, M))])
    traj = PiecewisePolynomial(breaks, rng.normal(size=(M, K, D)))
    pp = traj.to_ppoly()
    t = np.concatenate([np.linspace(breaks[0], breaks[-1], 5001), breaks])  # breaks included
    if order == "shuffled":
        t = rng.permutation(t)
    for k in range(K + 2):
        got, want = traj(t, k), pp(t, nu=k)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9 * (1 + np.abs(want).max()))


def test_right_segment_at_a_break_and_outside_policies():
    # two lines with a jump at t = 1: the right segment evaluates the break, the last segment
    # its closed end; hold gives the end value and zero rates, extrapolate the end segments
    coef = np.array([[[0.0], [1.0]], [[5.0], [-2.0]]])  # x = tau, then x = 5 - 2 tau
    traj = PiecewisePolynomial([0.0, 1.0, 3.0], coef)
    assert traj(1.0)[0] == 5.0 and traj(3.0)[0] == 1.0
    assert traj(4.0, outside="hold")[0] == 1.0 and traj(4.0, 1, outside="hold")[0] == 0.0
    assert traj(-1.0, outside="hold")[0] == 0.0
    assert traj(4.0, outside="extrapolate")[0] == pytest.approx(5.0 - 2 * 3.0)
    assert traj(-1.0, 1, outside="extrapolate")[0] == 1.0
    by_hand = np.polyval([-2.0, 5.0], 1.5 - 1.0)
    assert traj(np.array([[1.5]]))[0, 0, 0] == by_hand


@pytest.mark.parametrize("outside", ["raise", "hold", "extrapolate"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_times_in_float64_arrays_are_named_under_every_policy(outside, bad):
    # float64 arrays skip the up-front check: the compiled loop flags the time, and the
    # error is the same one a list gets, naming `t` and the entry
    traj = PiecewisePolynomial([0.0, 1.0, 2.0], np.ones((2, 3, 2)), outside=outside)
    for t in (np.array([0.5, bad, 1.5]), np.array([[0.5, 5.0], [1.0, bad]])):
        with pytest.raises(InvalidInputError, match=r"`t`.*finite"):
            traj(t)
        with pytest.raises(InvalidInputError, match=r"`t`.*finite"):
            traj(t, 2)


def test_outside_times_and_overflow_in_float64_arrays():
    traj = PiecewisePolynomial([0.0, 1.0], np.array([[[0.0], [1.0]]]))  # x = t
    t = np.array([0.25, 3.0, 0.5])
    with pytest.raises(InvalidInputError, match=r"`t`=3\.0 is outside"):
        traj(t)
    np.testing.assert_array_equal(traj(t, outside="hold")[:, 0], [0.25, 1.0, 0.5])
    np.testing.assert_array_equal(traj(t, outside="extrapolate")[:, 0], [0.25, 3.0, 0.5])
    np.testing.assert_array_equal(traj(t, 1, outside="hold")[:, 0], [1.0, 0.0, 1.0])
    huge = PiecewisePolynomial([0.0, 1.0], np.array([[[0.0], [0.0], [1e300]]]))
    with pytest.raises(NumericalError, match="overflows float64 at t=1e\\+160"):
        huge(np.array([0.5, 1e160]), outside="extrapolate")
    # a view that is not contiguous, and a 0-d array, evaluate like their copies
    grid = np.linspace(0.0, 1.0, 11)
    np.testing.assert_array_equal(traj(grid[::2]), traj(grid[::2].copy()))
    assert traj(np.array(0.5)).shape == (1,)
