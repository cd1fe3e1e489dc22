"""The paper's experiments (Section VI), one function each, returning typed results."""

from .comparison import ComparisonResult, OrderSummary, compare_orders, paper_comparison_cases
from .flight import (
    FlightResult,
    HelixPDResult,
    TrajectoryFlights,
    ZErrorEvidence,
    fly_trajectory,
    helix_geometric,
    helix_pd,
)
from .reproduce import FIGURES, PAPER, reproduce
from .time_allocation import TimeAllocationResult, time_allocation

__all__ = [
    "FIGURES",
    "PAPER",
    "ComparisonResult",
    "FlightResult",
    "HelixPDResult",
    "OrderSummary",
    "TimeAllocationResult",
    "TrajectoryFlights",
    "ZErrorEvidence",
    "compare_orders",
    "fly_trajectory",
    "helix_geometric",
    "helix_pd",
    "paper_comparison_cases",
    "reproduce",
    "time_allocation",
]
