"""The vehicle: parameters with their sources, rigid-body dynamics, the flatness map."""

from .dynamics import (
    STATE_SIZE,
    Actuation,
    actuate,
    hover_state,
    integrate_open_loop,
    make_state,
    state_derivative,
)
from .flatness import FlatOutputs, FlatState, flat_to_state
from .params import CRAZYFLIE_2, PAPER_VEHICLE, VehicleParams
from .rotations import (
    euler_zxy_from_rotation,
    quat_to_rotation,
    rotation_from_euler_zxy,
    rotation_to_quat,
)

__all__ = [
    "CRAZYFLIE_2",
    "PAPER_VEHICLE",
    "STATE_SIZE",
    "Actuation",
    "FlatOutputs",
    "FlatState",
    "VehicleParams",
    "actuate",
    "euler_zxy_from_rotation",
    "flat_to_state",
    "hover_state",
    "integrate_open_loop",
    "make_state",
    "quat_to_rotation",
    "rotation_from_euler_zxy",
    "rotation_to_quat",
    "state_derivative",
]
