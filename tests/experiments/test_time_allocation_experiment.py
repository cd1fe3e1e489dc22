"""The paper's time-allocation course: our optimum, the paper's times, the hoops."""

from __future__ import annotations

import json

import numpy as np
import pytest

from quadtraj.experiments.hoop_course import (
    GATE_MARGIN,
    HOOP_NORMALS,
    PAPER_NODE_TIMES,
    PAPER_WAYPOINTS,
    derive_hoop_normals,
)
from quadtraj.experiments.time_allocation import time_allocation
from quadtraj.experiments.time_hypotheses import global_time_energy
from quadtraj.planning.hoops import check_hoops
from quadtraj.planning.plan import plan


@pytest.fixture(scope="module")
def result():
    return time_allocation()


def test_our_optimum_is_feasible_and_better_than_the_papers(result):
    t = result.node_times
    assert t[0] == 0.0 and t[-1] == pytest.approx(6.0, abs=1e-12)
    assert np.all((np.diff(t) >= 1.0) & (np.diff(t) <= 3.0))
    assert result.kkt_residual < 1e-6
    assert result.energy == pytest.approx(plan(PAPER_WAYPOINTS, t).cost, rel=1e-12)
    assert result.energy < result.paper_energy
    assert result.objective == pytest.approx(result.energy + 6.0, rel=1e-14)
    assert result.paper_kkt_residual > 0.1  # the paper's times are not stationary


def test_energies_agree_with_an_independent_absolute_time_solve(result):
    assert result.paper_energy == pytest.approx(
        global_time_energy(PAPER_NODE_TIMES, PAPER_WAYPOINTS), rel=1e-9
    )
    assert result.energy == pytest.approx(
        global_time_energy(result.node_times, PAPER_WAYPOINTS), rel=1e-9
    )


def test_fmincon_like_runs_reach_our_optimum(result):
    runs = [h for h in result.hypotheses if h.name.startswith("fmincon-like")]
    assert len(runs) == 3
    runs += [h for h in result.hypotheses if h.name.startswith("interior-point")]
    assert len(runs) == 4
    for h in runs:
        np.testing.assert_allclose(h.node_times, result.node_times, atol=1e-3)
        assert h.energy >= result.energy - 1e-6  # the baseline is never better
    assert all(h.max_time_error > 0.1 for h in result.hypotheses)


def test_hoop_geometry_and_margins(result):
    np.testing.assert_allclose(derive_hoop_normals(), HOOP_NORMALS, atol=1e-3)
    for hoop, n in zip(result.hoops, HOOP_NORMALS, strict=True):
        np.testing.assert_allclose(hoop.normal, np.asarray(n) / np.linalg.norm(n))
    paper = plan(PAPER_WAYPOINTS, PAPER_NODE_TIMES).trajectory
    check = check_hoops(paper, result.hoops, vehicle_radius=result.vehicle_radius)
    assert check.passed
    np.testing.assert_allclose(result.paper_margins, check.margins)
    assert np.all(result.optimum_margins > 0)
    assert np.all(result.gate.margins >= GATE_MARGIN - 1e-9)
    assert result.gate.energy < result.energy


def test_summary_is_json_and_the_explanation_quotes_the_numbers(result):
    summary = json.loads(json.dumps(result.summary(), allow_nan=True))
    assert summary["node_times"] == pytest.approx(result.node_times.tolist())
    text = result.explanation()
    assert f"{result.paper_energy:.2f}" in text and f"{result.energy:.2f}" in text
