"""What the paper says, and the figures :func:`~quadtraj.experiments.reproduce` writes.

The paper is "Trajectory Generation, Comparison and Control for Quadcopters"; its
claims of Section VI are quoted in :data:`PAPER`, for the report and ``results.json``.
"""

from __future__ import annotations

from typing import Any

from .hoop_course import PAPER_NODE_TIMES

__all__ = ["FIGURES", "PAPER"]

FIGURES = {
    "fig02_nodes_0231.png": "Fig. 2: x (= y = z = heading) through the nodes [0, 2, 3, 1]",
    "fig03_sine_cosine_x.png": "Fig. 3: x through the nodes [0, 2, 0, -2]",
    "fig04_sine_cosine_y.png": "Fig. 4: y through the nodes [0, 1, 0, -1]",
    "fig05_sine_cosine_z.png": "Fig. 5: z through the nodes [1, 0, -1, 0]",
    "fig06_paths_3d.png": "Fig. 6: minimum jerk and minimum snap in 3-D (Eq. 11 nodes)",
    "fig07_hoop_course.png": "Fig. 7: minimum snap through the two hoops, paper's times and ours",
    "fig07b_hoop_course_gates.png": "Fig. 7 (extension): the gate-aware plan chooses the crossings",
    "fig08_helix_3d.png": "Fig. 8: the PD controller's 3-D flight on the course helix",
    "fig09_position.png": "Fig. 9: position, flown and desired",
    "fig10_velocity.png": "Fig. 10: velocity, flown and desired",
    "fig11_z_error.png": "Fig. 11 (extension): PD z error, its tilt prediction, tilt compensation",
}
"""File name -> caption of every figure :func:`reproduce` writes."""

PAPER: dict[str, Any] = {
    "overshoot": "the minimum snap trajectory always overshoots more than the minimum jerk "
    "trajectory after a given node point",
    "node_times_s": list(PAPER_NODE_TIMES),
    "hoops": "Minimum snap trajectory passing through the two hoops without colliding",
    "xy_tracking": "The controller is able to follow the desired trajectory exactly along "
    "the x- and y-axis",
    "z_error": "there is a small difference seen in the z-axis between 5-9 seconds [...] "
    "(about 0.1m in position)",
    "z_error_m": 0.1,
    "z_error_window_s": [5.0, 9.0],
}
"""What the paper says (quoted from its Section VI), for the report and results.json."""
