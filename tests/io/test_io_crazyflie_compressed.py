"""The compressed Crazyflie trajectory format, checked against cflib's own packer."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.io.crazyflie_compressed import (
    compressed_pieces,
    decode_compressed,
    encode_compressed,
    read_compressed,
    write_compressed,
)
from quadtraj.planning import plan
from quadtraj.polynomial import PiecewisePolynomial

NODES = np.array(
    [[0.0, 0.0, 0.5, 0.0], [1.0, 0.5, 1.0, 0.8], [0.5, 1.5, 1.2, -0.4], [-0.5, 1.0, 0.8, 0.3]]
)
TIMES = [0.0, 1.5, 3.25, 5.0]


def course() -> PiecewisePolynomial:
    return plan(NODES, TIMES, "snap").trajectory


def _cflib_value(k: int, axis: int) -> float:
    """A float that cflib's int(v * 1000) / int(degrees(v) * 10) truncates to k exactly."""
    half = k + math.copysign(0.5, k) if k else 0.5
    return half / 1000.0 if axis < 3 else math.radians(half / 10.0)


def test_bytes_equal_cflibs_packer():
    mem = pytest.importorskip("cflib.crazyflie.mem", reason="cflib is not installed")
    traj = course()
    start, pieces = compressed_pieces(traj)
    ours = encode_compressed(traj)
    data = bytearray(mem.CompressedStart(*(_cflib_value(k, a) for a, k in enumerate(start))).pack())
    for p in pieces:
        elements = [[_cflib_value(k, a) for k in pts] for a, pts in enumerate(p.points)]
        data += mem.CompressedSegment((p.duration_ms + 0.5) / 1000.0, *elements).pack()
    assert ours == bytes(data)
    assert [p.types for p in pieces] == [(3, 3, 3, 3)] * 3  # degree 7 on every axis


def test_round_trip_within_the_quantisation(tmp_path):
    traj = course()
    path = tmp_path / "c.cbin"
    write_compressed(traj, path)
    back = read_compressed(path)
    np.testing.assert_allclose(back.breaks, TIMES, atol=5e-4)
    t = np.linspace(0.0, 5.0, 1001)
    err = np.abs(back(t) - traj(t))
    assert err[:, :3].max() <= 0.5e-3 + 1e-12  # mm rounding of the control points
    assert err[:, 3].max() <= math.radians(0.05) + 1e-12
    start, _ = compressed_pieces(traj)
    assert start == (0, 0, 500, 0)
    # pieces join: the decoded trajectory is continuous
    for i in range(1, back.num_segments):
        left = back(np.nextafter(back.breaks[i], -np.inf))
        np.testing.assert_allclose(left, back(back.breaks[i]), atol=1e-12)


def test_low_degree_axes_use_short_elements():
    line = PiecewisePolynomial([0.0, 2.0], [[[0, 0, 1, 0], [0.5, 0, 0, 0]]])  # x linear
    start, pieces = compressed_pieces(line)
    assert start == (0, 0, 1000, 0)
    assert pieces[0].types == (1, 0, 0, 0) and pieces[0].points == ((1000,), (), (), ())
    data = encode_compressed(line)
    assert len(data) == 8 + 3 + 2
    back = decode_compressed(data)
    t = np.linspace(0, 2, 11)
    np.testing.assert_allclose(back(t), line(t), atol=1e-12)
    cubic = PiecewisePolynomial(
        [0.0, 1.0], [[[0, 0, 0, 0], [0, 0, 0, 0], [3, 0, 0, 0], [-2, 0, 0, 0]]]
    )
    assert compressed_pieces(cubic)[1][0].types == (2, 0, 0, 0)
    np.testing.assert_allclose(
        decode_compressed(encode_compressed(cubic))(t / 2), cubic(t / 2), atol=5e-4
    )


def test_a_quadratic_trajectory_uses_the_cubic_element():
    # degree 2 (three coefficients) on x: stored as a cubic element (four control points)
    quad = PiecewisePolynomial([0.0, 1.0], [[[0, 0, 0, 0], [0.5, 0, 0, 0], [1.0, 0, 0, 0]]])
    assert compressed_pieces(quad)[1][0].types == (2, 0, 0, 0)
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(decode_compressed(encode_compressed(quad))(t), quad(t), atol=5e-4)


def test_limits_and_bad_bytes():
    far = PiecewisePolynomial([0.0, 1.0], [[[40.0, 0, 0, 0]]])
    with pytest.raises(InvalidInputError, match="beyond the int16 range"):
        encode_compressed(far)
    short = PiecewisePolynomial([0.0, 1e-4, 1.0], np.zeros((2, 1, 4)))
    with pytest.raises(InvalidInputError, match=r"segment 0 lasts 0\.0001 s"):
        encode_compressed(short)
    jump = PiecewisePolynomial([0.0, 1.0, 2.0], [[[0, 0, 0, 0]], [[1, 0, 0, 0]]])
    with pytest.raises(InvalidInputError, match=r"jumps by 1\.0 at break 1"):
        encode_compressed(jump)
    with pytest.raises(InvalidInputError, match="capacity"):
        encode_compressed(course(), capacity="maybe")
    with pytest.raises(InvalidInputError, match="truncated"):
        decode_compressed(encode_compressed(course())[:-1])
    with pytest.raises(InvalidInputError, match="must be bytes"):
        decode_compressed("abc")


@pytest.mark.parametrize(
    ("breaks", "coefficients", "match"),
    [
        # durations beyond float64 milliseconds, and beyond int64 ones
        ([0.0, 1.7976931348623157e308], np.zeros((1, 1, 3)), "lasts .* whole milliseconds"),
        ([0.0, 9.223372036854776e15], np.zeros((1, 1, 3)), "lasts .* whole milliseconds"),
        # a polynomial whose value at its end overflows float64
        ([0.0, 30.0], np.array([[[0.0] * 3, [0.0] * 3, [1e306, 0.0, 0.0]]]), "not finite"),
    ],
)
def test_overflowing_segments_are_refused_by_name(breaks, coefficients, match):
    traj = PiecewisePolynomial(breaks, coefficients)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no numpy warning escapes
        with pytest.raises(InvalidInputError, match=match):
            compressed_pieces(traj)
