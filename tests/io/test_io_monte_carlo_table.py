"""The per-flight Monte-Carlo table: written atomically, read back exactly."""

import csv

import numpy as np
import pytest

from quadtraj.control.pd import PDController
from quadtraj.errors import InvalidInputError
from quadtraj.io.monte_carlo_table import (
    monte_carlo_columns,
    read_monte_carlo_table,
    write_monte_carlo_table,
)
from quadtraj.references import HelixReference
from quadtraj.sim import monte_carlo
from quadtraj.vehicle.params import PAPER_VEHICLE


def _study():
    return monte_carlo(
        HelixReference(),
        PDController(),
        PAPER_VEHICLE,
        25,
        seed=6,
        perturb={"position_std": 0.3, "mass_scale_std": 0.2},
        max_position_error=0.5,
        control_rate=100.0,
        duration=2.0,
    )


def test_the_table_reads_back_exactly_with_the_csv_module(tmp_path):
    res = _study()
    assert set(res.status.tolist()) == {"completed", "diverged"}
    path = write_monte_carlo_table(res, tmp_path / "mc.csv")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0][:3] == ["flight[1]", "status", "max_ex[m]"] and len(rows) == 26
    assert [r[1] for r in rows[1:]] == res.status.tolist()
    assert np.array_equal([[float(v) for v in r[2:5]] for r in rows[1:]], res.max_error_m)
    back = read_monte_carlo_table(path)
    assert np.array_equal(back["flight"], np.arange(25))
    assert np.array_equal(back["saturation_count"], res.saturation_count)
    assert np.array_equal(
        np.column_stack([back[k] for k in ("rms_ex", "rms_ey", "rms_ez")]), res.rms_error_m
    )
    assert np.array_equal(back["mass_scale"], res.mass_scale)
    assert np.array_equal(
        np.column_stack([back[k] for k in ("qx0", "qy0", "qz0", "qw0")]),
        res.initial_states[:, 6:10],
    )
    assert np.array_equal(back["zf"], res.final_state[:, 2])
    assert len(monte_carlo_columns()) == len(rows[0]) == 24


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    res = _study()
    path = tmp_path / "mc.csv"
    path.write_text("old", encoding="utf-8")
    import quadtraj.io.files as files

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(files.os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        write_monte_carlo_table(res, path)
    assert path.read_text(encoding="utf-8") == "old" and sorted(tmp_path.iterdir()) == [path]


def test_bad_table_paths_and_files_raise(tmp_path):
    with pytest.raises(InvalidInputError, match=r"\.csv"):
        write_monte_carlo_table(_study(), tmp_path / "mc.txt")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(InvalidInputError, match="header"):
        read_monte_carlo_table(bad)
