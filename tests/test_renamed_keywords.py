"""Keywords renamed to the glossary's words still work under their old names, and warn.

Each old keyword gives the same result as the new one, with a DeprecationWarning that
names both; passing both is an error.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj import InvalidInputError, PiecewisePolynomial, load_mission
from quadtraj.io.mission_file import dump_mission
from quadtraj.io.trajectory_json import dumps_trajectory, write_trajectory


@pytest.fixture
def traj():
    rng = np.random.default_rng(4)
    return PiecewisePolynomial([0.0, 1.0, 2.5], rng.normal(size=(2, 4, 3)))


def test_extrema_per_piece_is_per_segment(traj):
    new = traj.extrema(1, per_segment=True)
    with pytest.warns(DeprecationWarning, match="`per_piece` is deprecated; pass `per_segment`"):
        old = traj.extrema(1, per_piece=True)
    assert new.maximum.shape == (2, 3)
    np.testing.assert_array_equal(old.maximum, new.maximum)
    np.testing.assert_array_equal(old.argmin, new.argmin)
    with pytest.raises(InvalidInputError, match="got both `per_segment` and `per_piece`"):
        traj.extrema(1, per_segment=True, per_piece=False)


def test_dumps_trajectory_fmt_is_format(traj):
    new = dumps_trajectory(traj, format="yaml")
    with pytest.warns(DeprecationWarning, match="`fmt` is deprecated; pass `format`"):
        old = dumps_trajectory(traj, fmt="yaml")
    assert old == new and not new.lstrip().startswith("{")
    with pytest.raises(InvalidInputError, match="got both `format` and `fmt`"):
        dumps_trajectory(traj, format="yaml", fmt="json")


def test_write_trajectory_fmt_is_format(traj, tmp_path):
    write_trajectory(traj, tmp_path / "new.txt", format="yaml")
    with pytest.warns(DeprecationWarning, match="write_trajectory: the keyword `fmt`"):
        write_trajectory(traj, tmp_path / "old.txt", fmt="yaml")
    assert (tmp_path / "old.txt").read_text() == (tmp_path / "new.txt").read_text()


def test_dump_mission_fmt_is_format(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("waypoints: [[0, 0, 1], [1, 0, 1]]\ntimes: [0, 2]\n")
    mission = load_mission(path)
    new = dump_mission(mission, format="json")
    with pytest.warns(DeprecationWarning, match="dump_mission: the keyword `fmt`"):
        old = dump_mission(mission, fmt="json")
    assert old == new and new.startswith("{")


def test_concatenate_pieces_is_trajectories(traj):
    later = traj.shift(traj.duration)
    new = PiecewisePolynomial.concatenate([traj, later])
    with pytest.warns(DeprecationWarning, match="`pieces` is deprecated; pass `trajectories`"):
        old = PiecewisePolynomial.concatenate(pieces=[traj, later])
    assert old == new and new.num_segments == 4
    with pytest.raises(InvalidInputError, match="`trajectories` is missing"):
        PiecewisePolynomial.concatenate()


def test_rotorpy_after_end_and_before_start_set_one_end_each():
    from quadtraj.interop import RotorPyTrajectory
    from quadtraj.references import HelixReference

    with pytest.warns(DeprecationWarning, match="the keyword `after_end` is deprecated"):
        after = RotorPyTrajectory(HelixReference(), after_end="raise")
    with pytest.warns(DeprecationWarning, match="the keyword `before_start` is deprecated"):
        before = RotorPyTrajectory(HelixReference(), before_start="raise")
    assert after.outside == ("hold", "raise") and before.outside == ("raise", "hold")
    first = HelixReference().sample([HelixReference().start_time]).position[0]
    np.testing.assert_array_equal(after.update(-1.0)["x"], first)  # holds before the start
    np.testing.assert_allclose(
        before.update(20.0)["x"], [5.0, 0.0, 2.5], atol=1e-12
    )  # and after the end
    with pytest.raises(InvalidInputError, match="after the trajectory ends"):
        after.update(12.5)
    with pytest.raises(InvalidInputError, match="before the trajectory starts"):
        before.update(-0.1)
    with pytest.raises(InvalidInputError, match="got both `outside` and `after_end`"):
        RotorPyTrajectory(HelixReference(), outside="raise", after_end="hold")
    with pytest.warns(DeprecationWarning), pytest.raises(InvalidInputError, match="`after_end`"):
        RotorPyTrajectory(HelixReference(), after_end="clip")


def test_plan_through_hoops_start_and_goal_derivatives_are_start_and_end():
    from quadtraj import Hoop, plan_through_hoops

    hoops = [Hoop([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.5)]
    args = ([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], hoops)
    end = {1: [0.5, 0.0, 0.0]}
    new = plan_through_hoops(*args, start="free", end=end)
    with pytest.warns(DeprecationWarning, match="`goal_derivatives` is deprecated; pass `end`"):
        old = plan_through_hoops(*args, start="free", goal_derivatives=end)
    assert old.trajectory == new.trajectory
    np.testing.assert_allclose(new.trajectory(new.times[-1], derivative=1), [0.5, 0.0, 0.0])
    with pytest.warns(DeprecationWarning, match="`start_derivatives` is deprecated"):
        plan_through_hoops(*args, start_derivatives="free", end=end)
    with pytest.raises(InvalidInputError, match="got both `start` and `start_derivatives`"):
        plan_through_hoops(*args, start="free", start_derivatives="rest")


def test_limit_profiles_samples_per_piece_is_samples_per_segment(traj):
    from quadtraj import Limits
    from quadtraj.planning.limit_check import limit_profiles

    limits = Limits(max_speed=1.0)
    new = limit_profiles(traj, limits, samples_per_segment=7)
    with pytest.warns(DeprecationWarning, match="`samples_per_piece` is deprecated"):
        old = limit_profiles(traj, limits, samples_per_piece=7)
    assert new["speed"][0].shape == (2 * 7,)
    np.testing.assert_array_equal(old["speed"][1], new["speed"][1])
    with pytest.raises(InvalidInputError, match="got both `samples_per_segment`"):
        limit_profiles(traj, limits, samples_per_segment=5, samples_per_piece=7)


def _mission_text(simulation: str) -> str:
    return f"waypoints: [[0, 0, 1], [1, 0, 1]]\ntimes: [0, 2]\nsimulation: {simulation}\n"


@pytest.mark.parametrize(
    "old, new, value",
    [("integrator_step", "integration_step", 0.001), ("after_end", "outside", "hold")],
)
def test_old_simulation_keys_are_read_under_the_new_names(tmp_path, old, new, value):
    (tmp_path / "new.yaml").write_text(_mission_text(f"{{{new}: {value}}}"))
    (tmp_path / "old.yaml").write_text(_mission_text(f"{{{old}: {value}}}"))
    with pytest.warns(
        DeprecationWarning, match=f"simulation.{old} is deprecated; write simulation.{new}"
    ):
        old_mission = load_mission(tmp_path / "old.yaml")
    new_mission = load_mission(tmp_path / "new.yaml")
    assert old_mission.simulation == new_mission.simulation
    assert getattr(new_mission.simulation, new) == value
    with pytest.warns(DeprecationWarning, match=f"SimulationSpec.{old} is deprecated"):
        assert getattr(new_mission.simulation, old) == value
    # written back under the new name only
    assert f"{new}: {value}" in dump_mission(old_mission) and old not in dump_mission(old_mission)


def test_an_old_simulation_key_names_itself_in_errors_and_cannot_be_doubled(tmp_path):
    (tmp_path / "bad.yaml").write_text(_mission_text("{after_end: loop}"))
    with (
        pytest.warns(DeprecationWarning),
        pytest.raises(
            InvalidInputError, match=r"simulation\.after_end: expected one of hold, raise"
        ),
    ):
        load_mission(tmp_path / "bad.yaml")
    (tmp_path / "both.yaml").write_text(_mission_text("{after_end: hold, outside: hold}"))
    with pytest.raises(
        InvalidInputError, match=r"simulation\.after_end: given with simulation\.outside"
    ):
        load_mission(tmp_path / "both.yaml")


def test_the_simulators_after_end_is_outside():
    from quadtraj import monte_carlo, simulate, simulate_batch
    from quadtraj.control.pd import PDController
    from quadtraj.references import HelixReference
    from quadtraj.vehicle.params import PAPER_VEHICLE

    ref, params, ctl = HelixReference(duration=1.0), PAPER_VEHICLE, PDController()
    kw = {"duration": 1.2, "control_rate": 100.0}
    new = simulate(ctl, ref, params, outside="hold", **kw)
    with pytest.warns(DeprecationWarning, match="`after_end` is deprecated; pass `outside`"):
        old = simulate(ctl, ref, params, after_end="hold", **kw)
    np.testing.assert_array_equal(old.state, new.state)
    with pytest.raises(InvalidInputError, match="got both `outside` and `after_end`"):
        simulate(ctl, ref, params, outside="hold", after_end="raise", **kw)
    x0 = np.repeat(new.state[:1], 2, axis=0)
    new_b = simulate_batch(ctl, ref, params, x0, outside="hold", **kw)
    with pytest.warns(DeprecationWarning, match="`after_end` is deprecated; pass `outside`"):
        old_b = simulate_batch(ctl, ref, params, x0, after_end="hold", **kw)
    np.testing.assert_array_equal(old_b.state, new_b.state)
    new_m = monte_carlo(ref, ctl, params, 3, seed=1, outside="hold", **kw)
    with pytest.warns(DeprecationWarning, match="`after_end` is deprecated; pass `outside`"):
        old_m = monte_carlo(ref, ctl, params, 3, seed=1, after_end="hold", **kw)
    np.testing.assert_array_equal(old_m.final_state, new_m.final_state)
    np.testing.assert_array_equal(old_m.max_error_m, new_m.max_error_m)
