"""quadtraj: quadrotor trajectories, from waypoints to flight.

The public API is re-exported here.
"""

from .errors import InfeasibleError, InvalidInputError, NumericalError, QuadtrajError
from .planning import BatchPlanResult, MinimumDerivativeProblem, PlanResult, plan, plan_batch
from .polynomial import Extrema, NormMaximum, PiecewisePolynomial

__all__ = [
    "BatchPlanResult",
    "Extrema",
    "InfeasibleError",
    "InvalidInputError",
    "MinimumDerivativeProblem",
    "NormMaximum",
    "NumericalError",
    "PiecewisePolynomial",
    "PlanResult",
    "QuadtrajError",
    "plan",
    "plan_batch",
]

__version__ = "0.1.0"
