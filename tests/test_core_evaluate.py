"""The compiled evaluation of PiecewisePolynomial against scipy's PPoly and numpy's polyval."""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj import PiecewisePolynomial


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


def test_right_piece_at_a_break_and_outside_policies():
    # two lines with a jump at t = 1: the right piece evaluates the break, the last piece
    # its closed end; hold gives the end value and zero rates, extrapolate the end pieces
    coef = np.array([[[0.0], [1.0]], [[5.0], [-2.0]]])  # x = tau, then x = 5 - 2 tau
    traj = PiecewisePolynomial([0.0, 1.0, 3.0], coef)
    assert traj(1.0)[0] == 5.0 and traj(3.0)[0] == 1.0
    assert traj(4.0, outside="hold")[0] == 1.0 and traj(4.0, 1, outside="hold")[0] == 0.0
    assert traj(-1.0, outside="hold")[0] == 0.0
    assert traj(4.0, outside="extrapolate")[0] == pytest.approx(5.0 - 2 * 3.0)
    assert traj(-1.0, 1, outside="extrapolate")[0] == 1.0
    by_hand = np.polyval([-2.0, 5.0], 1.5 - 1.0)
    assert traj(np.array([[1.5]]))[0, 0, 0] == by_hand
