"""quadtraj: quadrotor trajectories, from waypoints to flight.

The public API is re-exported here; submodules hold the rest.
"""

from .control import Controller, GeometricController, PDController, PDGains
from .errors import InfeasibleError, InvalidInputError, NumericalError, QuadtrajError
from .io import MissionError, export_trajectory, load_mission, read_trajectory, write_trajectory
from .planning import (
    AllocationResult,
    BatchPlanResult,
    GatePlan,
    Hoop,
    MinimumDerivativeProblem,
    PlanResult,
    allocate_times,
    check_hoops,
    plan,
    plan_batch,
    plan_through_hoops,
)
from .polynomial import Extrema, NormMaximum, PiecewisePolynomial
from .references import HelixReference, PolynomialReference, Reference
from .sim import (
    BatchSimulationResult,
    MonteCarloResult,
    SimulationResult,
    TrackingMetrics,
    monte_carlo,
    simulate,
    simulate_batch,
)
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
    "PAPER_VEHICLE",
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
    "MinimumDerivativeProblem",
    "MissionError",
    "MonteCarloResult",
    "NormMaximum",
    "NumericalError",
    "PDController",
    "PDGains",
    "PiecewisePolynomial",
    "PlanResult",
    "PolynomialReference",
    "QuadtrajError",
    "Reference",
    "SimulationResult",
    "TrackingMetrics",
    "VehicleParams",
    "allocate_times",
    "check_hoops",
    "export_trajectory",
    "flat_to_state",
    "load_mission",
    "monte_carlo",
    "plan",
    "plan_batch",
    "plan_through_hoops",
    "read_trajectory",
    "simulate",
    "simulate_batch",
    "write_trajectory",
]

__version__ = "0.1.0"
