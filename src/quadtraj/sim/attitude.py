"""Attitude and yaw of a flight: the flown angles, the reference's, and their errors.

The flown attitude is read from the state's quaternion as ZXY Euler angles (roll
``phi``, pitch ``theta``, yaw ``psi``; :func:`quadtraj.vehicle.rotations.
euler_zxy_from_rotation`). The reference attitude is the flatness map's
(:func:`quadtraj.flat_to_state`) of the reference at the same instants. The yaw error
is wrapped to ``[-pi, pi)`` (a full turn is no error).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..vehicle.flatness import flat_to_state
from ..vehicle.params import VehicleParams
from ..vehicle.rotations import euler_zxy_from_rotation, quat_to_rotation

__all__ = ["AttitudeHistory", "attitude_history"]


@dataclass(frozen=True)
class AttitudeHistory:
    """Flown and reference attitude of one flight.

    Attributes
    ----------
    time : ndarray, shape (n,)
        s.
    flown, reference : ndarray, shape (n, 3)
        ZXY Euler angles roll, pitch, yaw, rad.
    yaw_error : ndarray, shape (n,)
        Reference minus flown yaw, wrapped to ``[-pi, pi)``, rad.
    tilt : ndarray, shape (n,)
        Angle between the body z axis and world z, rad.
    """

    time: np.ndarray
    flown: np.ndarray
    reference: np.ndarray
    yaw_error: np.ndarray
    tilt: np.ndarray

    def metrics(self) -> dict:
        """JSON-ready: largest and rms yaw error (rad), largest tilt (deg) and when (s)."""
        i = int(np.argmax(self.tilt))
        return {
            "max_yaw_error_rad": float(np.abs(self.yaw_error).max()),
            "rms_yaw_error_rad": float(np.sqrt(np.mean(self.yaw_error**2))),
            "max_tilt_deg": float(np.degrees(self.tilt[i])),
            "max_tilt_time_s": float(self.time[i]),
        }


def attitude_history(sim, params: VehicleParams) -> AttitudeHistory:
    """The attitude history of a :class:`~quadtraj.sim.SimulationResult`.

    Parameters
    ----------
    sim : SimulationResult
        A flight from :func:`~quadtraj.simulate`.
    params : VehicleParams
        The flown vehicle; it sets the gravity of the reference attitude.

    Returns
    -------
    AttitudeHistory
        The flown and reference ZXY Euler angles, the yaw error and the tilt (rad) at the
        flight's control instants.
    """
    R = quat_to_rotation(sim.quat_xyzw)
    flown = euler_zxy_from_rotation(R)
    ref = euler_zxy_from_rotation(flat_to_state(sim.desired, params).rotation)
    ref[:, 2] = sim.desired.yaw  # the reference yaw as planned (not wrapped)
    yaw_error = (ref[:, 2] - flown[:, 2] + np.pi) % (2 * np.pi) - np.pi
    tilt = np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0))
    return AttitudeHistory(sim.time, flown, ref, yaw_error, tilt)
