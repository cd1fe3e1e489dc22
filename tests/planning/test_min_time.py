"""Time allocation under limits: feasibility, optimality against a brute-force search, KKT."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from quadtraj import (
    CRAZYFLIE_2_LIMITS,
    InvalidInputError,
    Limits,
    allocate_times,
    allocate_times_under_limits,
    check_limits,
    plan,
    scale_to_limits,
)
from quadtraj.experiments.hoop_course import PAPER_WAYPOINTS


@pytest.mark.parametrize(
    "limits",
    [
        Limits(max_speed=1.0, max_acceleration=2.0),
        CRAZYFLIE_2_LIMITS.replace(max_speed=2.0),
    ],
)
def test_paper_course_is_feasible_faster_than_uniform_scaling_and_kkt(limits):
    res = allocate_times_under_limits(PAPER_WAYPOINTS, limits)
    assert res.status == "converged" and res.kkt_residual <= 1e-6
    assert check_limits(res.trajectory, limits).ok and res.report.ok
    assert res.total_time < 0.95 * res.uniform_time  # re-timing segments beats one stretch
    assert res.active and res.multipliers.shape == (len(res.active),)
    assert np.all(res.multipliers >= 0)
    np.testing.assert_allclose(np.diff(res.times), res.durations)
    # every active limit is at its bound on its segment
    for label in res.active:
        name = label.split("[")[0]
        if name in res.report.checks:
            assert res.report[name].margin == pytest.approx(0.0, abs=1e-6 * res.report[name].limit)


def test_two_segments_match_a_brute_force_search_over_the_split():
    waypoints = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.2], [3.0, 0.0, 0.0]])
    limits = Limits(max_speed=1.5, max_tilt=0.3)

    def total(split: float) -> float:  # durations (split, 1 - split) stretched to the limits
        traj = plan(waypoints, [0.0, split, 1.0]).trajectory
        return scale_to_limits(traj, limits).factor

    grid = np.linspace(0.05, 0.95, 37)
    best = grid[np.argmin([total(s) for s in grid])]
    ref = minimize_scalar(
        total, bounds=(best - 0.025, best + 0.025), method="bounded", options={"xatol": 1e-9}
    )
    res = allocate_times_under_limits(waypoints, limits)
    assert res.total_time == pytest.approx(ref.fun, rel=1e-6)
    assert res.durations[0] / res.total_time == pytest.approx(ref.x, abs=1e-4)
    assert res.report.ok


def test_loose_limits_give_the_unconstrained_energy_time_optimum():
    limits = Limits(max_speed=100.0)
    res = allocate_times(PAPER_WAYPOINTS, time_weight=1.0, limits=limits)
    free = allocate_times(PAPER_WAYPOINTS, time_weight=1.0)
    assert res.active == () and res.status == "converged"
    np.testing.assert_allclose(res.durations, free.durations, rtol=1e-4)
    assert res.objective == pytest.approx(free.objective, rel=1e-8)


def test_limits_refuse_a_total_and_bad_input():
    with pytest.raises(InvalidInputError, match="`limits` cannot be combined"):
        allocate_times(PAPER_WAYPOINTS, total_duration=6.0, limits=Limits(max_speed=1.0))
    with pytest.raises(InvalidInputError, match="`limits` must be a Limits"):
        allocate_times_under_limits(PAPER_WAYPOINTS, Limits())
    with pytest.raises(InvalidInputError, match="`time_weight`"):
        allocate_times_under_limits(PAPER_WAYPOINTS, Limits(max_speed=1.0), time_weight=-1.0)


@pytest.mark.parametrize(
    "limits", [CRAZYFLIE_2_LIMITS, Limits(velocity_box=(1, 1, 1), acceleration_box=(5, 5, 5))]
)
def test_envelope_jacobian_equals_differences_of_re_solved_extremes(limits):
    from quadtraj.planning.min_time import _Problem

    prob = _Problem(
        np.asarray(PAPER_WAYPOINTS, float),
        "snap",
        {"start": "rest", "end": "rest", "derivatives": None},
        limits,
        None,
        0.0,
    )
    t = np.array([0.9, 0.7, 1.1])
    jac = prob.jacobian(t)
    _, c0 = prob.at(t)
    h = 1e-6  # central differences of the exact extremes, each re-solved (roots and all)
    ref = np.column_stack(
        [
            (prob.at(t * np.exp(h * e))[1] - prob.at(t * np.exp(-h * e))[1]) / (2 * h)
            for e in np.eye(3)
        ]
    )
    assert np.abs(ref).max() > 0.1
    np.testing.assert_allclose(jac, ref, atol=2e-6 * np.abs(ref).max())
    assert c0.shape[0] == jac.shape[0]
