"""Planning: minimum-derivative trajectories through waypoints, their timing and hoops."""

from .allocation import AllocationResult, allocate_times
from .corridors import Box, CorridorPlan, Polytope, plan_in_corridors
from .gates import GatePlan, plan_through_hoops
from .hoops import Hoop, HoopCheck, HoopCrossing, HoopPassage, check_hoops, plane_crossings
from .initial_guess import constant_speed_durations, nfabian_durations, trapezoidal_durations
from .limit_check import LimitCheck, LimitsReport, check_limits
from .limits import CRAZYFLIE_2_LIMITS, LIMIT_PRESETS, PAPER_VEHICLE_LIMITS, Limits
from .min_time import LimitedAllocationResult, allocate_times_under_limits
from .plan import plan, plan_batch
from .problem import MinimumDerivativeProblem, parse_order
from .result import BatchPlanResult, PlanResult
from .sensitivity import duration_gradient, waypoint_gradient
from .solver import solve
from .time_scaling import ScaledTrajectory, scale_to_limits
from .yaw import YAW_POLICIES, long_yaw_steps, unwrap_yaw

__all__ = [
    "CRAZYFLIE_2_LIMITS",
    "LIMIT_PRESETS",
    "PAPER_VEHICLE_LIMITS",
    "YAW_POLICIES",
    "AllocationResult",
    "BatchPlanResult",
    "Box",
    "CorridorPlan",
    "GatePlan",
    "Hoop",
    "HoopCheck",
    "HoopCrossing",
    "HoopPassage",
    "LimitCheck",
    "LimitedAllocationResult",
    "Limits",
    "LimitsReport",
    "MinimumDerivativeProblem",
    "PlanResult",
    "Polytope",
    "ScaledTrajectory",
    "allocate_times",
    "allocate_times_under_limits",
    "check_hoops",
    "check_limits",
    "constant_speed_durations",
    "duration_gradient",
    "long_yaw_steps",
    "nfabian_durations",
    "parse_order",
    "plan",
    "plan_batch",
    "plan_in_corridors",
    "plan_through_hoops",
    "plane_crossings",
    "scale_to_limits",
    "solve",
    "trapezoidal_durations",
    "unwrap_yaw",
    "waypoint_gradient",
]
