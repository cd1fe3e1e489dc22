"""References: the course helix and polynomial trajectories."""

from itertools import pairwise

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.planning import plan
from quadtraj.polynomial import PiecewisePolynomial
from quadtraj.references import HelixReference, PolynomialReference, Reference, as_reference

DERIVS = ("position", "velocity", "acceleration", "jerk", "snap")


def test_course_helix_geometry_and_rest_ends():
    h = HelixReference()
    assert isinstance(h, Reference) and (h.start_time, h.end_time) == (0.0, 12.0)
    f = h.sample(np.array([0.0, 12.0]))
    assert np.allclose(f.position, [[5, 0, 0], [5, 0, 2.5]], atol=1e-12)
    for name in ("velocity", "acceleration"):
        assert np.allclose(getattr(f, name), 0.0, atol=1e-12)
    t = np.linspace(0, 12, 97)
    g = h.sample(t)
    assert np.allclose(np.hypot(g.position[:, 0], g.position[:, 1]), 5.0)
    assert np.all(np.diff(g.position[:, 2]) >= 0) and np.all(g.yaw == 0)
    angle = np.unwrap(np.arctan2(g.position[:, 1], g.position[:, 0]))
    assert np.allclose(angle / (2 * np.pi), g.position[:, 2] / 2.5)  # same quintic
    mid = h.sample([6.0])
    assert mid.position[0] == pytest.approx([-5.0, 0.0, 1.25], abs=1e-12)


def test_helix_derivatives_match_finite_differences():
    h, eps = HelixReference(), 1e-4
    t = np.linspace(0.3, 11.7, 25)
    f, fp, fm = h.sample(t), h.sample(t + eps), h.sample(t - eps)
    for lower, upper in pairwise(DERIVS):
        fd = (getattr(fp, lower) - getattr(fm, lower)) / (2 * eps)
        exact = getattr(f, upper)
        assert np.allclose(fd, exact, atol=1e-6 * (1 + np.abs(exact).max())), upper


def test_polynomial_reference_matches_its_trajectory():
    wp = np.array([[0.0, 0, 1], [1, 2, 1.5], [2, 0, 1]])
    traj = plan(wp, [0.0, 2.0, 4.0], order="snap").trajectory
    ref = PolynomialReference(traj, yaw=0.3)
    t = np.linspace(0, 4, 17)
    f = ref.sample(t)
    for k, name in enumerate(DERIVS):
        assert np.allclose(getattr(f, name), traj(t, derivative=k))
    assert np.all(f.yaw == 0.3) and np.all(f.yaw_rate == 0)
    assert isinstance(as_reference(traj), PolynomialReference)


def test_yaw_from_a_fourth_axis_or_a_polynomial():
    coef = np.zeros((1, 3, 4))
    coef[0, 1] = [1.0, 0.0, 0.0, 0.2]
    coef[0, 2, 3] = 0.05
    four = PolynomialReference(PiecewisePolynomial([0.0, 2.0], coef))
    f = four.sample([1.0])
    assert f.yaw[0] == pytest.approx(0.25) and f.yaw_rate[0] == pytest.approx(0.3)
    assert f.yaw_acceleration[0] == pytest.approx(0.1)
    yaw = PiecewisePolynomial([0.0, 2.0], coef[:, :, 3:])
    three = PolynomialReference(PiecewisePolynomial([0.0, 2.0], coef[:, :, :3]), yaw=yaw)
    g = three.sample([1.0])
    assert (g.yaw, g.yaw_rate, g.yaw_acceleration) == (f.yaw, f.yaw_rate, f.yaw_acceleration)


def test_bad_references_raise():
    line = PiecewisePolynomial([0.0, 1.0], np.zeros((1, 2, 2)))
    with pytest.raises(InvalidInputError, match="3 axes"):
        PolynomialReference(line)
    four = PiecewisePolynomial([0.0, 1.0], np.zeros((1, 2, 4)))
    with pytest.raises(InvalidInputError, match="yaw axis"):
        PolynomialReference(four, yaw=0.1)
    three = PiecewisePolynomial([0.0, 1.0], np.zeros((1, 2, 3)))
    with pytest.raises(InvalidInputError, match="spans"):
        PolynomialReference(three, yaw=PiecewisePolynomial([0.0, 2.0], np.zeros((1, 2, 1))))
    with pytest.raises(InvalidInputError, match=r"`t`=12\.5 is outside the reference"):
        HelixReference().sample([12.5])
    with pytest.raises(InvalidInputError, match="radius"):
        HelixReference(radius=0.0)
    with pytest.raises(InvalidInputError, match="PiecewisePolynomial or"):
        as_reference("helix")
