"""``quadtraj reproduce``: the full Section VI run into a temporary folder, checked once."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from scipy.integrate import trapezoid

from quadtraj.cli import main
from quadtraj.experiments.reproduce import FIGURES, PAPER
from quadtraj.planning.plan import plan

CASES = {
    "nodes_0231": (
        np.tile(np.array([0.0, 2.0, 3.0, 1.0])[:, None], 4),
        [0.0, 1.0, 3.0, 5.0],
        ("x", "y", "z", "heading"),
    ),
    "sine_cosine": (
        np.array([[0, 0, 1], [2, 1, 0], [0, 0, -1], [-2, -1, 0]], dtype=float),
        [0.0, 1.5, 4.5, 6.0],
        ("x", "y", "z"),
    ),
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    capture = pytest.MonkeyPatch()
    import io
    import sys

    stdout, stderr = io.StringIO(), io.StringIO()
    capture.setattr(sys, "stdout", stdout)
    capture.setattr(sys, "stderr", stderr)
    try:
        code = main(["reproduce", "--out", str(out), "--json"])
    finally:
        capture.undo()
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return code, stdout.getvalue(), stderr.getvalue(), out, results


def test_exit_code_progress_and_json_summary(run):
    code, stdout, stderr, _, results = run
    assert code == 0
    summary = json.loads(stdout)
    assert summary["files"] == results["files"]
    steps = re.findall(r"^\[(\d+)/(\d+)\] ", stderr, flags=re.M)
    assert [int(k) for k, _ in steps] == list(range(1, int(steps[0][1]) + 1))


def test_every_promised_file_exists(run):
    _, _, _, out, results = run
    promised = [*FIGURES, "results.json", "report.md"]
    assert sorted(results["files"]) == sorted(promised)
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    for n in range(2, 11):
        assert any(name.startswith(f"fig{n:02d}_") for name in FIGURES), n


def test_results_keys_and_flight_numbers(run):
    r = run[4]
    t = np.array(r["time_allocation"]["node_times"])
    assert t.shape == (4,) and t[0] == 0.0 and t[-1] == pytest.approx(6.0)
    assert np.all((np.diff(t) >= 1.0 - 1e-9) & (np.diff(t) <= 3.0 + 1e-9))
    for key in ("helix_pd", "helix_pd_tilt", "helix_geometric"):
        mx, rms = np.array(r[key]["max_error_m"]), np.array(r[key]["rms_error_m"])
        assert mx.shape == rms.shape == (3,) and np.all(rms <= mx) and np.all(rms > 0), key
    pd = r["helix_pd"]
    assert pd["z_error_window_max_m"] > 10 * r["helix_pd_tilt"]["z_error_window_max_m"]
    assert max(r["helix_geometric"]["max_error_m"]) < 1e-3
    for trajectory in ("paper_times", "optimum", "gate"):
        assert set(r["hoop_course_flights"][trajectory]) == {"pd", "pd_tilt", "geometric"}
    assert r["paper"]["node_times_s"] == PAPER["node_times_s"] == [0.0, 1.9557, 3.0, 5.9999]
    assert r["run"]["wall_s"] > 0 and r["run"]["cpu_s"] > 0


@pytest.mark.parametrize("case", sorted(CASES))
def test_comparison_costs_and_overshoot_against_an_independent_plan(run, case):
    r = run[4]["comparison"][case]
    w, times, axes = CASES[case]
    assert tuple(r["axes"]) == axes
    for order, k in (("jerk", 3), ("snap", 4)):
        traj = plan(w, times, order).trajectory
        t = np.linspace(times[0], times[-1], 40001)
        p = traj(t)
        piece = np.minimum(np.searchsorted(traj.breaks, t, side="right") - 1, len(times) - 2)
        for d, axis in enumerate(axes):
            row = r["axes"][axis][order]
            dense_cost = trapezoid(traj(t, k)[:, d] ** 2, t)
            assert row["cost"] == pytest.approx(dense_cost, rel=1e-4)
            lo = np.minimum(w[piece, d], w[piece + 1, d])
            hi = np.maximum(w[piece, d], w[piece + 1, d])
            sampled = np.maximum(0.0, np.maximum(p[:, d] - hi, lo - p[:, d])).max()
            assert row["max_overshoot"] == pytest.approx(sampled, abs=1e-6)
            assert len(row["overshoot"]) == len(times) - 1
    assert all(row["snap_overshoots_more"] for row in r["axes"].values())


def test_report_links_every_figure_and_quotes_the_paper(run):
    _, _, _, out, results = run
    text = (out / "report.md").read_text(encoding="utf-8")
    for name in FIGURES:
        assert f"]({name})" in text, name  # relative image links
    for quote in (
        "1.9557",
        "5.9999",
        "about 0.1m",
        "exactly along the x- and y-axis",
        "always overshoots more",
    ):
        assert quote in text, quote
    ours = results["time_allocation"]["node_times"]
    assert f"{ours[1]:.4f}" in text  # our numbers beside the paper's
    assert "**Agree.**" in text and "**Differ.**" in text


def test_results_json_is_strict_json(run):
    """No bare NaN or Infinity: strict parsers (JSON.parse, jq) reject them."""
    _, _, _, out, results = run

    def refuse(token):
        raise AssertionError(f"non-standard JSON constant {token!r} in results.json")

    strict = json.loads((out / "results.json").read_text(encoding="utf-8"), parse_constant=refuse)
    # the paper's KKT residual is undefined under the changed formulation: null, not NaN
    hypotheses = strict["time_allocation"]["hypotheses"]
    assert any(h["paper_kkt_residual"] is None for h in hypotheses)
    assert strict == results
