"""Tracking controllers behind one interface: the paper's near-hover PD and SE(3)."""

from .base import (
    Controller,
    ControlReference,
    ControlState,
    VehicleConstants,
    evaluate_controller,
    vehicle_constants,
)
from .geometric import GeometricController
from .pd import PDController, PDGains

__all__ = [
    "ControlReference",
    "ControlState",
    "Controller",
    "GeometricController",
    "PDController",
    "PDGains",
    "VehicleConstants",
    "evaluate_controller",
    "vehicle_constants",
]
