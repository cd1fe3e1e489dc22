"""The RotorPy trajectory adapter; the flight test needs RotorPy and skips without it."""

import importlib.util

import numpy as np
import pytest

from quadtraj.errors import InvalidInputError
from quadtraj.interop import RotorPyTrajectory
from quadtraj.references import HelixReference

HAVE_ROTORPY = importlib.util.find_spec("rotorpy") is not None
KEYS = {"x", "x_dot", "x_ddot", "x_dddot", "x_ddddot", "yaw", "yaw_dot", "yaw_ddot"}


def test_update_returns_the_flat_outputs():
    ref = HelixReference()
    adapter = RotorPyTrajectory(ref)
    out = adapter.update(3.7)
    assert set(out) == KEYS
    f = ref.sample([3.7])
    for key, arr in zip(
        ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot"),
        (f.position, f.velocity, f.acceleration, f.jerk, f.snap),
        strict=True,
    ):
        assert out[key].shape == (3,) and np.allclose(out[key], arr[0])
    assert out["yaw"] == 0.0 and out["yaw_dot"] == 0.0 and out["yaw_ddot"] == 0.0


def test_after_the_end_holds_or_raises():
    adapter = RotorPyTrajectory(HelixReference())
    final = adapter.update(np.inf)
    assert np.allclose(final["x"], [5.0, 0.0, 2.5]) and np.all(final["x_dot"] == 0)
    final["x"][0] = 99.0  # the caller's copy only
    assert adapter.update(20.0)["x"][0] == pytest.approx(5.0)
    strict = RotorPyTrajectory(HelixReference(), outside="raise")
    assert strict.outside == "raise" and adapter.outside == "hold"
    with pytest.raises(InvalidInputError, match="after the trajectory ends"):
        strict.update(12.5)
    with pytest.raises(InvalidInputError, match="before the trajectory starts"):
        strict.update(-0.1)
    with pytest.raises(InvalidInputError, match="`t` must be a time in seconds; got nan"):
        adapter.update(np.nan)
    with pytest.raises(InvalidInputError, match="`t` must be a time in seconds; got 'now'"):
        adapter.update("now")
    with pytest.raises(InvalidInputError, match="`outside` must be 'hold' or 'raise'; got 'clip'"):
        RotorPyTrajectory(HelixReference(), outside="clip")


def test_before_the_start_holds_the_first_state():
    from quadtraj.planning import plan

    traj = plan(np.array([[0.0, 0.0, 1.0, 0.5], [2.0, 1.0, 1.5, 1.0]]), [3.0, 6.0]).trajectory
    adapter = RotorPyTrajectory(traj)
    for t in (0.0, 1.0, 2.999):
        out = adapter.update(t)
        assert set(out) == KEYS
        np.testing.assert_array_equal(out["x"], [0.0, 0.0, 1.0])
        assert out["yaw"] == 0.5 and out["yaw_dot"] == 0.0 and out["yaw_ddot"] == 0.0
        for key in ("x_dot", "x_ddot", "x_dddot", "x_ddddot"):
            np.testing.assert_array_equal(out[key], np.zeros(3))
    adapter.update(0.0)["x"][0] = 99.0  # the caller's copy only
    assert adapter.update(0.0)["x"][0] == 0.0
    np.testing.assert_allclose(adapter.update(4.5)["x"], traj(4.5)[:3])


@pytest.mark.skipif(not HAVE_ROTORPY, reason="RotorPy is not installed (pip install rotorpy)")
def test_rotorpy_flies_a_quadtraj_helix():
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.world import World

    ref = HelixReference(radius=1.0, height=0.5, duration=8.0)
    start = {
        "x": np.array([1.0, 0.0, 0.0]),
        "v": np.zeros(3),
        "q": np.array([0, 0, 0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, 1788.53),
    }
    env = Environment(
        vehicle=Multirotor(quad_params, initial_state=start),
        controller=SE3Control(quad_params),
        trajectory=RotorPyTrajectory(ref),
        sim_rate=100,
        world=World.empty((-5, 5, -5, 5, -5, 5)),
    )
    out = env.run(t_final=8.0, terminate=False, plot=False, animate_bool=False, verbose=False)
    t = out["time"]
    assert t[-1] == pytest.approx(8.0, abs=0.011)
    desired = ref.sample(np.minimum(t, 8.0)).position
    assert np.allclose(out["flat"]["x"], desired)
    err = np.max(np.abs(out["state"]["x"] - desired))
    assert err < 0.1, err


@pytest.mark.skipif(not HAVE_ROTORPY, reason="RotorPy is not installed (pip install rotorpy)")
def test_rotorpy_flies_a_trajectory_that_starts_late():
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.world import World

    from quadtraj.planning import plan

    traj = plan(np.array([[0.0, 0.0, 0.0], [0.5, 0.3, 0.2]]), [1.0, 4.0]).trajectory
    start = {
        "x": np.zeros(3),
        "v": np.zeros(3),
        "q": np.array([0, 0, 0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, 1788.53),
    }
    env = Environment(
        vehicle=Multirotor(quad_params, initial_state=start),
        controller=SE3Control(quad_params),
        trajectory=RotorPyTrajectory(traj),
        sim_rate=100,
        world=World.empty((-5, 5, -5, 5, -5, 5)),
    )
    out = env.run(t_final=4.0, terminate=False, plot=False, animate_bool=False, verbose=False)
    desired = traj(np.clip(out["time"], 1.0, 4.0))[:, :3]
    assert np.abs(out["state"]["x"] - desired).max() < 0.05
