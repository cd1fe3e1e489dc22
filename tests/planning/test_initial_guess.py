"""Heuristic segment durations against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.planning.initial_guess import (
    NFABIAN_CONSTANT,
    constant_speed_durations,
    nfabian_durations,
    segment_lengths,
    trapezoidal_durations,
)

WAYPOINTS = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 0.5], [3.0, 4.0, 12.5]])


def test_segment_lengths_are_euclidean():
    np.testing.assert_allclose(segment_lengths(WAYPOINTS), [5.0, 0.5, 12.0])


def test_constant_speed_is_distance_over_speed():
    np.testing.assert_allclose(constant_speed_durations(WAYPOINTS, 2.0), [2.5, 0.25, 6.0])


def test_trapezoid_in_both_regimes_and_continuous_at_the_switch():
    v, a = 2.0, 1.0  # the profile reaches v_max when d >= v**2 / a = 4 m
    t = trapezoidal_durations(WAYPOINTS, v, a)
    # 5 m: accelerate 2 s (2 m), cruise 0.5 s (1 m), brake 2 s (2 m)
    # 0.5 m: triangle, half the distance in sqrt(0.5 / a) s each way
    # 12 m: 2 s + 4 s + 2 s
    np.testing.assert_allclose(t, [4.5, 2.0 * math.sqrt(0.5), 8.0])
    eps = 1e-9
    below = trapezoidal_durations([[0.0], [4.0 - eps]], v, a)[0]
    above = trapezoidal_durations([[0.0], [4.0 + eps]], v, a)[0]
    assert below == pytest.approx(4.0, abs=1e-8) and above == pytest.approx(4.0, abs=1e-8)


def test_nfabian_matches_its_formula():
    v, a = 2.0, 3.0
    d = segment_lengths(WAYPOINTS)
    expected = 2 * d / v * (1 + NFABIAN_CONSTANT * v / a * np.exp(-2 * d / v))
    np.testing.assert_allclose(nfabian_durations(WAYPOINTS, v, a), expected, rtol=1e-15)
    # without the correction it is twice the cruise time
    np.testing.assert_allclose(nfabian_durations(WAYPOINTS, v, a, constant=0.0), 2 * d / v)


def test_zero_length_segment_needs_a_floor():
    w = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]]
    with pytest.raises(InvalidInputError, match=r"segment 1 has length 0\.0 m"):
        constant_speed_durations(w, 1.0)
    np.testing.assert_allclose(constant_speed_durations(w, 1.0, min_duration=0.3), [1.0, 0.3])


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: constant_speed_durations(WAYPOINTS, 0.0), "`speed` must be a positive"),
        (lambda: trapezoidal_durations(WAYPOINTS, 1.0, -1.0), "`a_max` must be a positive"),
        (lambda: nfabian_durations(WAYPOINTS, float("nan"), 1.0), "`v_max` must be a positive"),
        (lambda: nfabian_durations(WAYPOINTS, 1.0, 1.0, constant=-1.0), "`constant` must be"),
        (lambda: constant_speed_durations([[0.0, 1.0]], 1.0), "at least 2 points"),
        (lambda: constant_speed_durations(WAYPOINTS, 1.0, min_duration=-1), "min_duration"),
        (
            lambda: trapezoidal_durations(WAYPOINTS, 1.0, 1.0, min_duration=None),
            "`min_duration` must be an array of numbers; got None",
        ),
        (
            lambda: nfabian_durations(WAYPOINTS, 1.0, 1.0, min_duration="short"),
            "`min_duration` must be an array of numbers",
        ),
    ],
)
def test_bad_input_raises(call, match):
    with pytest.raises(InvalidInputError, match=match):
        call()
