"""Figures. matplotlib is imported on first use; functions take ``ax=None`` and return
their figure and axes; nothing here shows a window or decides where files go."""

from .flight import animate_flight, plot_flight_3d, plot_position_error, plot_tracking
from .hoops import hoop_circle, plot_course
from .limits import plot_limits
from .monte_carlo import plot_monte_carlo
from .report import plot_comparison_grid, plot_z_error_comparison
from .trajectory import plot_axis_comparison, plot_derivatives, plot_paths_3d

__all__ = [
    "animate_flight",
    "hoop_circle",
    "plot_axis_comparison",
    "plot_comparison_grid",
    "plot_course",
    "plot_derivatives",
    "plot_flight_3d",
    "plot_limits",
    "plot_monte_carlo",
    "plot_paths_3d",
    "plot_position_error",
    "plot_tracking",
    "plot_z_error_comparison",
]
