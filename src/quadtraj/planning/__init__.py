"""Planning: minimum-derivative trajectories through waypoints."""

from .plan import plan, plan_batch
from .problem import MinimumDerivativeProblem, parse_order
from .result import BatchPlanResult, PlanResult
from .solver import solve

__all__ = [
    "BatchPlanResult",
    "MinimumDerivativeProblem",
    "PlanResult",
    "parse_order",
    "plan",
    "plan_batch",
    "solve",
]
