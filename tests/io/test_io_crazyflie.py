"""Crazyflie CSV and poly4d: golden files, round trips, cflib's packer, the limits."""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.io.crazyflie import (
    CSV_HEADER,
    MAX_PIECES,
    POLY4D_PIECE_BYTES,
    TRAJECTORY_MEMORY_BYTES,
    crazyflie_rows,
    decode_poly4d,
    encode_poly4d,
    format_crazyflie_csv,
    parse_crazyflie_csv,
    read_crazyflie_csv,
    read_poly4d,
    split_uploads,
    write_crazyflie_csv,
    write_poly4d,
)
from quadtraj.planning import plan
from quadtraj.polynomial import PiecewisePolynomial

DATA = Path(__file__).parent / "data"
HOOP_NODES = np.array(
    [[0.0426, -0.0743, -0.5], [1.3905, 1.2813, 0.25], [1.7822, 2.3309, 0.75], [3.4758, 3.4679, 0.0]]
)


def tiny() -> PiecewisePolynomial:
    """The two-piece, degree-3 trajectory the golden files were computed by hand from."""
    c = np.zeros((2, 4, 4))
    c[0, 0, 0], c[0, 1, 0] = 1.0, 0.5  # x = 1 + 0.5 t
    c[0, 2, 1] = -1.25  # y = -1.25 t^2
    c[0, 0, 2] = 2.0  # z = 2
    c[0, 3, 3] = 0.25  # yaw = 0.25 t^3
    c[1, 0, 0] = 1.75
    c[1, 0, 1], c[1, 1, 1] = -2.8125, 3.0
    c[1, 0, 2], c[1, 3, 2] = 2.0, -0.125
    c[1, 0, 3] = 0.84375
    return PiecewisePolynomial([0.0, 1.5, 3.5], c)


def hoop_course(yaw: bool = True) -> PiecewisePolynomial:
    nodes = HOOP_NODES
    if yaw:
        nodes = np.column_stack([nodes, [0.0, 0.3, -0.7, 1.2]])
    return plan(nodes, [0.0, 1.9557, 3.0, 6.0], order="snap").trajectory


def read_hex(path: Path) -> bytes:
    words = [ln.split("#")[0].strip() for ln in path.read_text().splitlines()]
    return bytes.fromhex("".join(w for w in words if w))


# ---------------------------------------------------------------------- CSV golden
def test_csv_matches_the_hand_written_golden_file():
    assert format_crazyflie_csv(tiny()) == (DATA / "crazyflie_tiny.csv").read_text()


def test_header_is_the_uav_trajectories_one():
    names = CSV_HEADER.split(",")
    assert len(names) == 33
    assert names[0] == "Duration" and names[1] == "x^0" and names[-1] == "yaw^7"
    assert names[9] == "y^0" and names[17] == "z^0" and names[25] == "yaw^0"


def test_golden_csv_reads_back_to_the_padded_trajectory():
    traj = read_crazyflie_csv(DATA / "crazyflie_tiny.csv")
    assert traj.degree == 7 and traj.dimension == 4
    np.testing.assert_array_equal(traj.breaks, [0.0, 1.5, 3.5])
    expected = np.zeros((2, 8, 4))
    expected[:, :4, :] = tiny().coefficients
    np.testing.assert_array_equal(traj.coefficients, expected)
    # evaluation agrees with the hand formulas
    assert traj(1.0)[1] == -1.25 and traj(3.5)[2] == 2.0 - 0.125 * 8.0


def test_csv_round_trip_is_bit_exact_on_a_planned_course(tmp_path):
    traj = hoop_course()
    path = tmp_path / "course.csv"
    write_crazyflie_csv(traj, path)
    back = read_crazyflie_csv(path)
    np.testing.assert_array_equal(back.coefficients, traj.coefficients)
    np.testing.assert_allclose(back.breaks, traj.breaks, rtol=0, atol=1e-15)
    back2 = read_crazyflie_csv(path, start_time=10.0, outside="hold")
    assert back2.start_time == 10.0 and back2.outside == "hold"


def test_percent_6f_loses_decimetres_and_repr_does_not(tmp_path):
    # two 7 s minimum-snap pieces over 10 m each: x^7 is about 1e-4
    traj = plan(
        np.array([[0.0, 0.0, 1.0], [10.0, 5.0, 1.0], [0.0, 10.0, 1.0]]), [0.0, 7.0, 14.0]
    ).trajectory
    rows = crazyflie_rows(traj)
    lossy = tmp_path / "lossy.csv"
    np.savetxt(lossy, rows, fmt="%.6f", delimiter=",", header=CSV_HEADER.lower())
    t = np.linspace(0.0, 14.0, 281)
    err_lossy = np.abs(read_crazyflie_csv(lossy)(t)[:, :3] - traj(t)).max()
    exact = tmp_path / "exact.csv"
    write_crazyflie_csv(traj, exact)
    err_exact = np.abs(read_crazyflie_csv(exact)(t)[:, :3] - traj(t)).max()
    # the rounding bound 0.5e-6 * 7**7 = 0.41 m per high coefficient
    assert err_lossy > 0.05
    assert err_exact < 1e-12


def test_lower_degree_is_zero_padded_and_three_axes_get_yaw_zero():
    traj = plan(HOOP_NODES, [0, 2, 3, 6], order="jerk").trajectory  # quintic, 3 axes
    rows = crazyflie_rows(traj)
    assert rows.shape == (3, 33)
    for a in range(3):
        np.testing.assert_array_equal(rows[:, 1 + 8 * a : 7 + 8 * a], traj.coefficients[:, :, a])
        np.testing.assert_array_equal(rows[:, 7 + 8 * a : 9 + 8 * a], 0.0)
    np.testing.assert_array_equal(rows[:, 25:], 0.0)
    rows_yaw = crazyflie_rows(traj, yaw_if_missing=1.25)
    np.testing.assert_array_equal(rows_yaw[:, 25], 1.25)
    np.testing.assert_array_equal(rows_yaw[:, 26:], 0.0)


def test_three_axes_without_a_yaw_default_is_an_error():
    with pytest.raises(InvalidInputError, match=r"3 axes.*yaw_if_missing"):
        crazyflie_rows(hoop_course(yaw=False), yaw_if_missing=None)
    with pytest.raises(InvalidInputError, match="`yaw_if_missing` must be an array of numbers"):
        crazyflie_rows(hoop_course(yaw=False), yaw_if_missing="north")


def test_other_dimensions_are_errors():
    traj = PiecewisePolynomial([0.0, 1.0], np.ones((1, 2, 2)))
    with pytest.raises(InvalidInputError, match="3 or 4 axes; got 2"):
        format_crazyflie_csv(traj)


def test_degree_above_seven_is_an_error_but_zero_leading_terms_are_dropped():
    c = np.zeros((1, 10, 4))
    c[0, 9, 0] = 1e-9
    with pytest.raises(InvalidInputError, match="degree at most 7; `trajectory` has degree 9"):
        format_crazyflie_csv(PiecewisePolynomial([0.0, 1.0], c))
    c[0, 9, 0] = 0.0
    c[0, 7, 1] = 2.0
    rows = crazyflie_rows(PiecewisePolynomial([0.0, 1.0], c))
    assert rows[0, 16] == 2.0  # y^7


def test_csv_holds_any_number_of_pieces_and_only_uploads_are_bounded(tmp_path):
    n = MAX_PIECES + 1  # as crazyswarm2's own traj0.csv
    nodes = np.column_stack([np.arange(n + 1.0), np.zeros(n + 1), np.ones(n + 1)])
    traj = plan(nodes, np.arange(n + 1.0)).trajectory
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        text = format_crazyflie_csv(traj)
    assert len(text.splitlines()) == n + 1
    with pytest.raises(InvalidInputError, match="32 segments; a stock Crazyflie holds 31"):
        encode_poly4d(traj)
    with pytest.raises(InvalidInputError, match="capacity"):
        encode_poly4d(traj, capacity="maybe")
    parts = split_uploads(traj)
    assert [p.num_segments for p in parts] == [31, 1]
    assert parts[0].start_time == 0.0 and parts[1].start_time == parts[0].end_time == 31.0
    for p in parts:
        t = np.linspace(p.start_time, p.end_time, 301)
        np.testing.assert_allclose(p(t), traj(t), rtol=0, atol=1e-12)  # same pieces
        assert len(encode_poly4d(p)) == p.num_segments * POLY4D_PIECE_BYTES <= 4096
    assert [p.num_segments for p in split_uploads(traj, 10)] == [10, 10, 10, 2]
    with pytest.raises(InvalidInputError, match="`max_pieces` must be a positive integer"):
        split_uploads(traj, 0)


def test_one_piece_csv_is_two_value_identical_pieces_that_crazyswarm_loads(tmp_path):
    traj = plan(np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 2.0, 1.5, 1.0]]), [0.0, 3.0]).trajectory
    assert traj.num_segments == 1
    path = tmp_path / "one.csv"
    write_crazyflie_csv(traj, path)
    # the crazyswarm / crazyswarm2 loader: np.loadtxt without ndmin=2, then one row per piece
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(33))
    assert data.shape == (2, 33)
    durations = [float(row[0]) for row in data]
    assert durations == [1.5, 1.5]
    t = np.linspace(0.0, 3.0, 601)
    back = read_crazyflie_csv(path)
    np.testing.assert_allclose(back(t), traj(t), rtol=0, atol=1e-13)
    np.testing.assert_array_equal(data[0, 1:9], traj.coefficients[0, :, 0])  # first half as is
    # the second half evaluated by hand from its row, as the loaders do
    local = t[t >= 1.5] - 1.5
    x = np.polynomial.polynomial.polyval(local, data[1, 1:9])
    np.testing.assert_allclose(x, traj(t[t >= 1.5])[:, 0], rtol=0, atol=1e-13)


def test_reader_accepts_savetxt_headers_and_trailing_commas():
    body = "2.0," + ",".join(["0.5"] + ["0"] * 31) + ",\n"
    for header in ("# " + CSV_HEADER.lower(), CSV_HEADER + ",", ""):
        traj = parse_crazyflie_csv((header + "\n" if header else "") + body)
        assert traj.end_time == 2.0 and traj(1.0)[0] == 0.5


def test_reader_errors_name_the_line():
    good = ",".join(["1.0"] * 33)
    with pytest.raises(InvalidInputError, match=r"f\.csv: line 3: expected 33 numbers, got 32"):
        parse_crazyflie_csv(CSV_HEADER + "\n" + good + "\n" + good[4:] + "\n", source="f.csv")
    with pytest.raises(InvalidInputError, match="line 2: Duration must be positive"):
        parse_crazyflie_csv(CSV_HEADER + "\n" + "-" + good + "\n")
    with pytest.raises(InvalidInputError, match="line 1: expected the header"):
        parse_crazyflie_csv("Duration,x0\n" + good)
    with pytest.raises(InvalidInputError, match="no segments"):
        parse_crazyflie_csv(CSV_HEADER + "\n")
    with pytest.raises(InvalidInputError, match="not found"):
        read_crazyflie_csv("/nonexistent/file.csv")
    with pytest.raises(InvalidInputError, match="poly4d file not found"):
        read_poly4d("/nonexistent/file.bin")


# ---------------------------------------------------------------------- poly4d
def test_poly4d_matches_the_hand_computed_golden_bytes():
    golden = read_hex(DATA / "poly4d_tiny.hex")
    assert len(golden) == 2 * POLY4D_PIECE_BYTES == 264
    assert encode_poly4d(tiny()) == golden
    back = decode_poly4d(golden)
    np.testing.assert_array_equal(back.breaks, [0.0, 1.5, 3.5])
    np.testing.assert_array_equal(back.coefficients[:, :4], tiny().coefficients)


def test_poly4d_layout_by_struct():
    data = encode_poly4d(tiny())
    piece = struct.unpack("<33f", data[POLY4D_PIECE_BYTES : 2 * POLY4D_PIECE_BYTES])
    assert piece[0] == 1.75 and piece[8] == -2.8125 and piece[9] == 3.0
    assert piece[16 + 3] == -0.125 and piece[24] == 0.84375 and piece[32] == 2.0


def test_poly4d_equals_cflib_packer():
    mem = pytest.importorskip("cflib.crazyflie.mem", reason="cflib is not installed")
    traj = hoop_course()
    rows = crazyflie_rows(traj)

    class Recorder:
        def write(self, element, addr, data, flush_queue=False):
            self.data = bytes(data)

    recorder = Recorder()
    memory = mem.TrajectoryMemory(
        id=0, type=0x12, size=TRAJECTORY_MEMORY_BYTES, mem_handler=recorder
    )
    poly = mem.Poly4D.Poly
    memory.trajectory = [
        mem.Poly4D(
            float(r[0]),
            poly(list(r[1:9])),
            poly(list(r[9:17])),
            poly(list(r[17:25])),
            poly(list(r[25:33])),
        )
        for r in rows
    ]
    n_bytes = memory.write_data(lambda *a: None)
    assert n_bytes == 3 * POLY4D_PIECE_BYTES
    assert encode_poly4d(traj) == recorder.data


def test_poly4d_round_trip_to_float32_rounding(tmp_path):
    traj = hoop_course()
    path = tmp_path / "course.bin"
    write_poly4d(traj, path)
    assert path.stat().st_size == 3 * POLY4D_PIECE_BYTES
    back = read_poly4d(path)
    np.testing.assert_array_equal(
        back.coefficients, traj.coefficients.astype(np.float32).astype(float)
    )
    np.testing.assert_allclose(back.coefficients, traj.coefficients, rtol=2**-24, atol=0)
    np.testing.assert_allclose(back.breaks, traj.breaks, rtol=2**-23)
    # what float32 coefficients cost in position on this course
    t = np.linspace(0.0, back.end_time, 601)
    assert np.abs(back(t)[:, :3] - traj(np.minimum(t, traj.end_time))[:, :3]).max() < 1e-5


def test_poly4d_limits_and_bad_bytes():
    n = MAX_PIECES + 1
    nodes = np.column_stack([np.arange(n + 1.0), np.zeros(n + 1), np.ones(n + 1)])
    traj = plan(nodes, np.arange(n + 1.0)).trajectory
    with pytest.raises(InvalidInputError, match="a stock Crazyflie holds 31"):
        encode_poly4d(traj)
    with pytest.warns(UserWarning):
        assert len(encode_poly4d(traj, capacity="warn")) == n * POLY4D_PIECE_BYTES > 4096
    with pytest.raises(InvalidInputError, match="multiple of 132 bytes; got 131"):
        decode_poly4d(bytes(131))
    with pytest.raises(InvalidInputError, match=r"non-positive duration 0\.0$"):
        decode_poly4d(bytes(132))
    with pytest.raises(InvalidInputError, match="poly4d `data` must be bytes; got str"):
        decode_poly4d("0" * 132)
    one = encode_poly4d(PiecewisePolynomial([0.0, 1.0], np.ones((1, 2, 4))))
    with pytest.raises(InvalidInputError, match="`start_time` must be an array of numbers"):
        decode_poly4d(one, start_time="now")
    huge = PiecewisePolynomial([0.0, 1.0], np.full((1, 2, 4), 1e39))
    with pytest.raises(InvalidInputError, match="float32"):
        encode_poly4d(huge)


def test_one_segment_whose_halves_overflow_is_refused_by_name():
    # one segment is written as its two halves: re-expanding the second about a midpoint
    # near 1e300 s overflows float64
    traj = PiecewisePolynomial([-1e300, 0.0], np.ones((1, 3, 3)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InvalidInputError, match=r"second half cannot be: .*overflow float64"):
            crazyflie_rows(traj)
