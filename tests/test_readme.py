"""Every Python snippet of the README runs as written, each in a fresh namespace."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_the_readme_has_its_snippets():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_snippet_runs_as_written(index):
    namespace: dict = {}
    exec(compile(BLOCKS[index], f"README.md python block {index + 1}", "exec"), namespace)


def test_time_allocation_snippet_results():
    namespace: dict = {}
    block = next(b for b in BLOCKS if "allocate_times" in b)
    exec(block, namespace)
    assert namespace["result"].times[-1] == pytest.approx(6.0)
    assert namespace["gate"].waypoints.shape == (4, 3)
    np.testing.assert_allclose(namespace["result"].times, [0, 2.3898, 3.3898, 6.0], atol=1e-3)


def test_batch_snippet_flies_ten_vehicles():
    namespace: dict = {}
    block = next(b for b in BLOCKS if "simulate_batch" in b)
    exec(block, namespace)
    assert list(namespace["batch"].status) == ["completed"] * 10
