"""Planning: minimum-derivative trajectories through waypoints, their timing and hoops."""

from .allocation import AllocationResult, allocate_times
from .gates import GatePlan, plan_through_hoops
from .hoops import Hoop, HoopCheck, HoopCrossing, HoopPassage, check_hoops, plane_crossings
from .initial_guess import constant_speed_durations, nfabian_durations, trapezoidal_durations
from .plan import plan, plan_batch
from .problem import MinimumDerivativeProblem, parse_order
from .result import BatchPlanResult, PlanResult
from .sensitivity import duration_gradient
from .solver import solve
from .yaw import YAW_POLICIES, long_yaw_steps, unwrap_yaw

__all__ = [
    "YAW_POLICIES",
    "AllocationResult",
    "BatchPlanResult",
    "GatePlan",
    "Hoop",
    "HoopCheck",
    "HoopCrossing",
    "HoopPassage",
    "MinimumDerivativeProblem",
    "PlanResult",
    "allocate_times",
    "check_hoops",
    "constant_speed_durations",
    "duration_gradient",
    "long_yaw_steps",
    "nfabian_durations",
    "parse_order",
    "plan",
    "plan_batch",
    "plan_through_hoops",
    "plane_crossings",
    "solve",
    "trapezoidal_durations",
    "unwrap_yaw",
]
