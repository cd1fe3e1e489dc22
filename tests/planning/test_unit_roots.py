"""Roots on [0, 1] by Bernstein subdivision (the compiled kernel of the exact limit checks)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from quadtraj import NumericalError
from quadtraj.planning.limit_roots import unit_roots


@pytest.mark.parametrize("degree", [1, 2, 3, 5, 7, 11, 17, 27])
def test_every_sign_change_on_a_fine_grid_has_a_root_between(degree):
    rng = np.random.default_rng(degree)
    c = rng.normal(size=(300, degree + 1)) * rng.uniform(0.1, 100.0, (300, 1))
    roots = unit_roots(c)
    s = np.linspace(0.0, 1.0, 20_001)
    for i in range(c.shape[0]):
        v = P.polyval(s, c[i])
        noise = 1e-12 * np.abs(c[i]).sum()
        sure = np.abs(v) > noise
        ss, vv = s[sure], v[sure]
        change = np.nonzero(np.sign(vv[1:]) != np.sign(vv[:-1]))[0]
        r = roots[i][~np.isnan(roots[i])]
        for k in change:
            assert np.any((r >= ss[k]) & (r <= ss[k + 1])), (i, ss[k], r)
        # and every reported root is a zero of p, to its rounding
        assert np.all(np.abs(P.polyval(r, c[i])) <= 1e-9 * np.abs(c[i]).sum()), i


def test_known_roots_are_found_to_full_precision():
    rng = np.random.default_rng(3)
    for _ in range(200):
        k = rng.integers(1, 8)
        inside = np.sort(rng.uniform(0.0, 1.0, k))
        if np.min(np.diff(inside), initial=1.0) < 1e-3:
            continue
        outside = rng.uniform(1.5, 3.0, rng.integers(0, 4))
        c = P.polyfromroots(np.r_[inside, -outside]) * rng.uniform(0.5, 50.0)
        r = unit_roots(c[None])[0]
        # to full precision: within the roots' own conditioning (the coefficients are
        # rounded, so the float polynomial's roots are only known to eps |c| |s^j| / |p'|)
        spread = (
            np.finfo(float).eps
            * P.polyval(inside, np.abs(c))
            / np.abs(P.polyval(inside, P.polyder(c)))
        )
        np.testing.assert_allclose(r[~np.isnan(r)], inside, rtol=0, atol=1e-12 + 1e3 * spread.max())


def test_a_root_at_the_end_below_rounding_does_not_hide_an_inner_one():
    # d/ds |v|^2 of a segment ending at rest: a root at s = 1 that evaluates to -1.3e-13
    c = (
        "6.587716179613 -53.34672014178749 -123.94096566773969 292.9628086215724 "
        "485.8268386179292 -562.0717453918176 -1033.5326327042505 732.8299538992097 "
        "961.2591483149315 -419.5241322604727 -603.9746849948244 316.9244155276365"
    )
    c = [float(v) for v in c.split()]
    r = unit_roots(np.array([c]))[0]
    assert np.any(np.abs(r - 0.10514168) < 1e-7), r


def test_exact_zeros_multiple_roots_and_degenerate_rows():
    rows = [
        P.polyfromroots([0.0, 0.5, 1.0]),  # exact zeros at both ends and the first halving
        P.polyfromroots([0.3] * 5 + [0.8]),  # a five-fold root: one candidate near it
        np.zeros(6),
        np.r_[2.0, np.zeros(5)],
    ]
    width = max(len(r) for r in rows)
    c = np.array([np.r_[r, np.zeros(width - len(r))] for r in rows])
    out = unit_roots(c)
    found = [o[~np.isnan(o)] for o in out]
    np.testing.assert_allclose(found[0], [0.0, 0.5, 1.0], atol=1e-15)
    assert np.abs(found[1] - 0.3).min() < 2e-3 and np.abs(found[1] - 0.8).min() < 1e-9
    assert found[2].size == 0 and found[3].size == 0
    with pytest.raises(NumericalError, match="non-finite"):
        unit_roots(np.array([[1.0, np.nan]]))
