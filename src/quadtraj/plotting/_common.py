"""Helpers shared by the figure modules: lazy pyplot and equal 3-D scales."""

from __future__ import annotations

import numpy as np


def pyplot():
    """``matplotlib.pyplot``, imported on first use, with an install hint if missing."""
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("plotting needs matplotlib: pip install 'quadtraj[plot]'") from exc
    return plt


def set_equal_3d(ax, points: np.ndarray) -> None:
    """Give a 3-D axes equal scales on x, y and z around ``points`` (N, 3)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = 0.5 * (lo + hi), max(0.5 * float((hi - lo).max()), 1e-3)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
