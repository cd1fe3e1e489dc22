"""Gate-aware planning: margins, optimality against known answers, errors."""

from __future__ import annotations

import numpy as np
import pytest

from quadtraj.errors import InfeasibleError, InvalidInputError
from quadtraj.planning.allocation import allocate_times
from quadtraj.planning.gates import plan_through_hoops
from quadtraj.planning.hoops import Hoop, check_hoops
from quadtraj.planning.problem import MAX_DURATION_RATIO

START = np.array([0.0426, -0.0743, -0.5])
GOAL = np.array([3.4758, 3.4679, 0.0])
HOOPS = (
    Hoop([1.0, 1.0, 0.0], [0.604, 0.690, 0.399], 0.5),
    Hoop([3.0, 3.0, 0.5], [0.843, 0.390, -0.371], 0.5),
)


@pytest.fixture(scope="module")
def paper_course():
    return plan_through_hoops(
        START,
        GOAL,
        HOOPS,
        margin=0.1,
        vehicle_radius=0.1,
        min_duration=1.0,
        max_duration=3.0,
        total_duration=6.0,
    )


def test_every_hoop_passes_with_the_margin(paper_course):
    g = paper_course
    assert g.status == "converged" and g.kkt_residual < 1e-6
    assert np.all(g.margins >= 0.1 - 1e-9)
    check = check_hoops(g.trajectory, HOOPS, vehicle_radius=0.1)
    assert check.passed
    np.testing.assert_allclose(check.margins, g.margins)
    np.testing.assert_allclose(check.times, g.times[1:-1], atol=1e-9)
    for hoop, p in zip(HOOPS, g.waypoints[1:-1], strict=True):
        assert abs(hoop.signed_distance(p)) < 1e-12
        assert hoop.offset(p) <= hoop.radius - 0.2 + 1e-9
    np.testing.assert_allclose(g.waypoints[[0, -1]], [START, GOAL])


def test_bounds_and_total_hold_and_the_centres_are_no_better(paper_course):
    g = paper_course
    assert np.all((g.durations >= 1.0) & (g.durations <= 3.0))
    assert g.times[-1] == pytest.approx(6.0, abs=1e-12)
    centres = np.vstack([START, [h.center for h in HOOPS], GOAL])
    through_centres = allocate_times(centres, "snap", 1.0, 1.0, 3.0, total_duration=6.0)
    assert g.objective <= through_centres.objective + 1e-9
    assert g.energy == pytest.approx(g.trajectory.cost(4), rel=1e-10)


def test_offset_hoop_is_crossed_at_the_nearest_rim_point():
    # the straight line y = z = 0 would be best; the disc (centre 1 m off the line,
    # usable radius 0.4 m) is crossed where it comes closest: by the isotropy of the
    # energy in y and z, at (0, 0.6, 0), and by symmetry at half time
    hoop = Hoop([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], 0.5)
    g = plan_through_hoops([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [hoop], margin=0.1)
    np.testing.assert_allclose(g.waypoints[1], [0.0, 0.6, 0.0], atol=1e-6)
    assert g.margins[0] == pytest.approx(0.1, abs=1e-9)
    assert g.durations[0] == pytest.approx(g.durations[1], rel=1e-6)
    assert g.status == "converged"


def test_hoop_on_the_line_is_crossed_at_its_centre():
    hoop = Hoop([0.5, 0.0, 0.0], [1.0, 0.0, 0.0], 0.3)
    g = plan_through_hoops([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [hoop], vehicle_radius=0.1)
    np.testing.assert_allclose(g.waypoints[1, 1:], 0.0, atol=1e-7)
    assert g.margins[0] == pytest.approx(0.2, abs=1e-7)


def test_impassable_course_raises():
    small = Hoop([1.0, 1.0, 0.0], [1.0, 0.0, 0.0], 0.1)
    with pytest.raises(InfeasibleError, match=r"hoop 1 cannot be passed: its radius 0\.1 m"):
        plan_through_hoops(START, GOAL, [HOOPS[0], small], vehicle_radius=0.05, margin=0.05)


def test_joint_solve_does_not_cross_the_planners_ratio_limit():
    # two hoops 0.1 m apart on a 20 m line: uneven trial durations, which the planner
    # accepts up to its limit for the order
    hoops = [Hoop([x, 0.0, 0.0], [1.0, 0.0, 0.0], 0.3) for x in (0.05, 10.0, 10.1)]
    g = plan_through_hoops([0.0, 0.0, 0.0], [20.0, 0.0, 0.0], hoops)
    ratio = np.maximum(g.durations[1:] / g.durations[:-1], g.durations[:-1] / g.durations[1:])
    assert ratio.max() <= MAX_DURATION_RATIO[4]
    assert check_hoops(g.trajectory, hoops).passed


def test_bounds_that_cannot_meet_the_total_raise():
    with pytest.raises(InfeasibleError, match="sum of the minimum durations"):
        plan_through_hoops(START, GOAL, HOOPS, min_duration=3.0, total_duration=6.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"hoops": []}, "non-empty sequence of Hoop"),
        ({"hoops": [[1.0, 1.0, 0.0]]}, "non-empty sequence of Hoop"),
        ({"margin": -0.1}, "must be >= 0"),
        ({"first": [0.0, 0.0]}, r"`first` must have shape"),
        ({"hoops": iter(HOOPS)}, "non-empty sequence of Hoop"),
        ({"max_iterations": 0}, "`max_iterations` must be a positive integer"),
    ],
)
def test_bad_input_raises(kwargs, match):
    args = {"first": START, "last": GOAL, "hoops": HOOPS, **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        plan_through_hoops(args.pop("first"), args.pop("last"), args.pop("hoops"), **args)


@pytest.mark.parametrize("start", ["rest", {1: [0.5, 0.0, 0.0]}])
def test_the_joint_objective_equals_a_fresh_plan(start):
    """Re-timing and moving one validated problem gives plan()'s numbers, bit for bit."""
    from quadtraj import plan
    from quadtraj.planning.gates import _JointObjective

    hoops = HOOPS
    ends = np.stack([START, GOAL])
    conditions = {"start": start, "end": "rest"}
    objective = _JointObjective(ends, hoops, "snap", conditions, 1.0, 1.0)
    rng = np.random.default_rng(3)
    for _ in range(3):
        t = rng.uniform(1.0, 2.0, len(hoops) + 1)
        q = rng.uniform(-0.1, 0.1, 2 * len(hoops))
        times = np.concatenate([[0.0], np.cumsum(t)])
        ref = plan(objective.waypoints(q), times, "snap", **conditions)
        res = objective.solve_at(objective.waypoints(q), times)
        np.testing.assert_array_equal(res.trajectory.coefficients, ref.trajectory.coefficients)
        assert res.cost == ref.cost
    assert (objective.problem is None) == (start == "rest")
