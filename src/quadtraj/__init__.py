"""quadtraj: quadrotor trajectories, from waypoints to flight.

The public API is re-exported here; submodules hold the rest.
"""

from .control import Controller, GeometricController, PDController, PDGains
from .errors import InfeasibleError, InvalidInputError, NumericalError, QuadtrajError
from .io import MissionError, export_trajectory, load_mission, read_trajectory, write_trajectory
from .planning import (
    CRAZYFLIE_2_LIMITS,
    PAPER_VEHICLE_LIMITS,
    AllocationResult,
    BatchPlanResult,
    GatePlan,
    Hoop,
    LimitCheck,
    LimitedAllocationResult,
    Limits,
    LimitsReport,
    MinimumDerivativeProblem,
    PlanResult,
    ScaledTrajectory,
    allocate_times,
    allocate_times_under_limits,
    check_hoops,
    check_limits,
    plan,
    plan_batch,
    plan_through_hoops,
    scale_to_limits,
)
from .polynomial import Extrema, NormMaximum, PiecewisePolynomial
from .references import HelixReference, PolynomialReference, Reference
from .sim import BatchSimulationResult, SimulationResult, TrackingMetrics, simulate, simulate_batch
from .vehicle import (
    CRAZYFLIE_2,
    PAPER_VEHICLE,
    FlatOutputs,
    FlatState,
    VehicleParams,
    flat_to_state,
)

__all__ = [
    "CRAZYFLIE_2",
    "CRAZYFLIE_2_LIMITS",
    "PAPER_VEHICLE",
    "PAPER_VEHICLE_LIMITS",
    "AllocationResult",
    "BatchPlanResult",
    "BatchSimulationResult",
    "Controller",
    "Extrema",
    "FlatOutputs",
    "FlatState",
    "GatePlan",
    "GeometricController",
    "HelixReference",
    "Hoop",
    "InfeasibleError",
    "InvalidInputError",
    "LimitCheck",
    "LimitedAllocationResult",
    "Limits",
    "LimitsReport",
    "MinimumDerivativeProblem",
    "MissionError",
    "NormMaximum",
    "NumericalError",
    "PDController",
    "PDGains",
    "PiecewisePolynomial",
    "PlanResult",
    "PolynomialReference",
    "QuadtrajError",
    "Reference",
    "ScaledTrajectory",
    "SimulationResult",
    "TrackingMetrics",
    "VehicleParams",
    "allocate_times",
    "allocate_times_under_limits",
    "check_hoops",
    "check_limits",
    "export_trajectory",
    "flat_to_state",
    "load_mission",
    "plan",
    "plan_batch",
    "plan_through_hoops",
    "read_trajectory",
    "scale_to_limits",
    "simulate",
    "simulate_batch",
    "write_trajectory",
]

__version__ = "0.1.0"
