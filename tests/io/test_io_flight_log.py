"""Flight logs (CSV and NPZ with units) read back exactly."""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj.control.pd import PDController
from quadtraj.errors import InvalidInputError
from quadtraj.io.flight_log import flight_log_columns, read_flight_log, write_flight_log
from quadtraj.planning import plan
from quadtraj.sim import simulate
from quadtraj.sim.attitude import attitude_history
from quadtraj.vehicle.params import PAPER_VEHICLE


@pytest.fixture(scope="module")
def flight():
    traj = plan(
        np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 0.5, 1.2, 2.0], [2.0, 0.0, 1.0, 3.0]]),
        [0.0, 1.0, 2.0],
    ).trajectory
    return simulate(PDController(), traj, PAPER_VEHICLE, control_rate=100.0)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_log_round_trips_exactly_with_units(tmp_path, flight, suffix):
    path = write_flight_log(flight, tmp_path / f"log{suffix}")
    log = read_flight_log(path)
    names = [n for n, _ in flight_log_columns()]
    assert list(log["units"]) == names
    assert log["units"]["x"] == "m" and log["units"]["mx_cmd"] == "N m"
    n = flight.time.size
    np.testing.assert_array_equal(log["t"], flight.time)
    np.testing.assert_array_equal(
        np.column_stack([log[a] for a in ("x", "y", "z")]), flight.position
    )
    np.testing.assert_array_equal(
        np.column_stack([log[a] for a in ("ex", "ey", "ez")]), flight.position_error
    )
    np.testing.assert_array_equal(log["thrust_cmd"][:-1], flight.command[:, 0])
    assert log["thrust_cmd"][-1] == flight.command[-1, 0]  # the last row holds the command
    np.testing.assert_array_equal(log["saturated"][:-1], flight.saturated.astype(float))
    assert all(log[c].shape == (n,) for c in names)
    # the yaw error is the attitude module's (wrapped reference minus flown)
    np.testing.assert_allclose(
        log["eyaw"], attitude_history(flight, PAPER_VEHICLE).yaw_error, atol=1e-15
    )


def test_csv_header_names_every_unit(tmp_path, flight):
    path = write_flight_log(flight, tmp_path / "log.csv")
    header = path.read_text(encoding="utf-8").splitlines()[0]
    assert header.startswith("t[s],x[m],y[m],z[m],vx[m/s]")
    assert all("[" in c and c.endswith("]") for c in header.split(","))
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    assert table.shape == (flight.time.size, len(flight_log_columns()))


def test_bad_suffix_and_header(tmp_path, flight):
    with pytest.raises(InvalidInputError, match=r"suffix must be \.csv or \.npz; got '\.txt'"):
        write_flight_log(flight, tmp_path / "log.txt")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n", encoding="utf-8")
    with pytest.raises(InvalidInputError, match="expected the flight-log header"):
        read_flight_log(bad)


def test_attitude_history_against_the_flatness_map(flight):
    from quadtraj.vehicle.flatness import flat_to_state
    from quadtraj.vehicle.rotations import euler_zxy_from_rotation

    h = attitude_history(flight, PAPER_VEHICLE)
    ref = euler_zxy_from_rotation(flat_to_state(flight.desired, PAPER_VEHICLE).rotation)
    np.testing.assert_allclose(h.reference[:, :2], ref[:, :2], atol=1e-12)
    np.testing.assert_array_equal(h.reference[:, 2], flight.desired.yaw)
    m = h.metrics()
    flown_yaw = np.unwrap(h.flown[:, 2])
    assert m["max_yaw_error_rad"] == pytest.approx(np.abs(flight.desired.yaw - flown_yaw).max())
    assert 0 < m["rms_yaw_error_rad"] <= m["max_yaw_error_rad"]
    assert m["max_tilt_deg"] == pytest.approx(np.degrees(h.tilt.max()))
