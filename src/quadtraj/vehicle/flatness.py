"""The differential-flatness map of a quadrotor (Mellinger and Kumar, ICRA 2011).

Position ``r(t)`` with its derivatives up to snap, and yaw ``psi(t)`` with two
derivatives, determine the whole state and the inputs:

* thrust direction ``z_B = t / |t|`` with ``t = r'' + g e3`` and mass-normalised
  thrust ``c = |t|``;
* ``y_B`` perpendicular to ``z_B`` and to ``x_C = [cos psi, sin psi, 0]``, ``x_B =
  y_B x z_B`` (so ``psi`` is the yaw of the ZXY Euler convention);
* body rates from the jerk: ``h = (r''' - (z_B . r''') z_B) / c``, ``p = -h . y_B``,
  ``q = h . x_B``, and ``r`` from differentiating ``y_B . x_C = 0``;
* angular acceleration from the snap, by differentiating once more;
* moments ``M = J w' + w x J w`` and rotor forces from the vehicle's mixer.

Every formula is written on components so that the same code maps many time samples
at once (arrays) and serves the geometric controller's feed-forward (floats).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, describe
from ..errors import InvalidInputError
from . import algebra as al
from .params import VehicleParams
from .rotations import rotation_to_quat

__all__ = ["FlatOutputs", "FlatState", "flat_to_state"]


@dataclass(frozen=True)
class FlatOutputs:
    """Samples of the flat outputs at ``n`` times.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Sample times, s.
    position, velocity, acceleration, jerk, snap : ndarray, shape (n, 3)
        World ENU, m, m/s, m/s^2, m/s^3, m/s^4.
    yaw, yaw_rate, yaw_acceleration : ndarray, shape (n,)
        rad, rad/s, rad/s^2.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    yaw_acceleration: np.ndarray

    def __post_init__(self) -> None:
        t = as_float_array("time", self.time, ndim=1)
        n = t.size
        object.__setattr__(self, "time", t)
        for name in ("position", "velocity", "acceleration", "jerk", "snap"):
            object.__setattr__(self, name, as_float_array(name, getattr(self, name), shape=(n, 3)))
        for name in ("yaw", "yaw_rate", "yaw_acceleration"):
            object.__setattr__(self, name, as_float_array(name, getattr(self, name), shape=(n,)))

    def stacked(self) -> np.ndarray:
        """All outputs side by side, shape (n, 18): p, v, a, j, s (3 each), yaw, rate, acc."""
        return np.column_stack(
            [
                self.position,
                self.velocity,
                self.acceleration,
                self.jerk,
                self.snap,
                self.yaw,
                self.yaw_rate,
                self.yaw_acceleration,
            ]
        )


@dataclass(frozen=True)
class FlatState:
    """State and inputs implied by flat outputs, at ``n`` times.

    Attributes
    ----------
    rotation : ndarray, shape (n, 3, 3)
        Body-to-world attitude.
    quat_xyzw : ndarray, shape (n, 4)
    body_rates : ndarray, shape (n, 3)
        ``[p, q, r]``, rad/s, body frame.
    angular_acceleration : ndarray, shape (n, 3)
        Body-frame components of the angular acceleration, rad/s^2.
    thrust : ndarray, shape (n,)
        Collective thrust, N.
    moments : ndarray, shape (n, 3)
        Body moments, N m.
    rotor_forces : ndarray, shape (n, 4)
        Rotor forces that produce them (before clamping), N.
    feasible : ndarray of bool, shape (n,)
        Whether every rotor force lies within the vehicle's limits.
    state : ndarray, shape (n, 13)
        The full simulator state (position, velocity, quaternion, body rates).
    """

    rotation: np.ndarray
    quat_xyzw: np.ndarray
    body_rates: np.ndarray
    angular_acceleration: np.ndarray
    thrust: np.ndarray
    moments: np.ndarray
    rotor_forces: np.ndarray
    feasible: np.ndarray
    state: np.ndarray


def flat_core(t_vec, jerk, snap, yaw, yaw_rate, yaw_acc, xp):
    """Attitude, mass-normalised thrust, body rates and angular acceleration.

    ``t_vec`` is the mass-normalised thrust vector ``r'' + g e3`` (3 components);
    the others are components of the jerk, snap and yaw derivatives. Returns
    ``((x_B, y_B, z_B), c, omega_body, alpha_body)``.
    """
    zb, c = al.normalize(t_vec, xp)
    cy, sy = xp.cos(yaw), xp.sin(yaw)
    xc, yc = (cy, sy, 0.0 * cy), (-sy, cy, 0.0 * cy)
    yb, _ = al.normalize(al.cross(zb, xc), xp)
    xb = al.cross(yb, zb)
    cdot = al.dot(zb, jerk)
    h = al.scale(1.0 / c, al.sub(jerk, al.scale(cdot, zb)))
    p, q = -al.dot(h, yb), al.dot(h, xb)
    xcdot = al.scale(yaw_rate, yc)
    xbxc, zbxc = al.dot(xb, xc), al.dot(zb, xc)
    r = (p * zbxc + al.dot(yb, xcdot)) / xbxc
    w = al.add(al.add(al.scale(p, xb), al.scale(q, yb)), al.scale(r, zb))
    zbdot = al.cross(w, zb)
    v = al.sub(al.scale(1.0 / c, al.sub(snap, al.scale(2.0 * cdot, zbdot))), al.cross(w, zbdot))
    ax, ay = -al.dot(yb, v), al.dot(xb, v)
    ybdot = al.cross(w, yb)
    xcddot = al.sub(al.scale(yaw_acc, yc), al.scale(yaw_rate * yaw_rate, xc))
    az = (
        ax * zbxc + al.dot(al.cross(w, ybdot), xc) + 2.0 * al.dot(ybdot, xcdot) + al.dot(yb, xcddot)
    ) / xbxc
    return (xb, yb, zb), c, (p, q, r), (ax, ay, az)


def flat_to_state(flat: FlatOutputs, params: VehicleParams) -> FlatState:
    """Map flat outputs to attitude, body rates, angular acceleration and inputs.

    Parameters
    ----------
    flat : FlatOutputs
        ``n`` samples of position derivatives up to snap and yaw up to its second
        derivative.
    params : VehicleParams
        Mass, gravity, inertia and rotor layout.

    Returns
    -------
    FlatState

    Raises
    ------
    InvalidInputError
        Where the thrust vanishes (free fall: ``r'' = -g e3``) or points along the yaw
        heading ``(cos yaw, sin yaw, 0)`` (pitched 90 degrees), which leaves the attitude
        undefined.
    """
    g = params.gravity
    a = flat.acceleration
    t_vec = (a[:, 0], a[:, 1], a[:, 2] + g)
    tn = np.sqrt(t_vec[0] ** 2 + t_vec[1] ** 2 + t_vec[2] ** 2)
    if np.any(tn < 1e-9 * g):
        i = int(np.argmax(tn < 1e-9 * g))
        raise InvalidInputError(
            f"the thrust vanishes at time[{i}]={describe(float(flat.time[i]))}: acceleration "
            f"{a[i].tolist()} equals -g e3, so the attitude is undefined"
        )
    # z_B x x_C vanishes when the thrust is horizontal along the heading: y_B undefined
    cy, sy = np.cos(flat.yaw), np.sin(flat.yaw)
    side = np.sqrt(
        (t_vec[2] * cy) ** 2 + (t_vec[2] * sy) ** 2 + (t_vec[0] * sy - t_vec[1] * cy) ** 2
    )
    if np.any(side < 1e-9 * tn):
        i = int(np.argmax(side < 1e-9 * tn))
        raise InvalidInputError(
            f"the thrust points along the heading at time[{i}]={describe(float(flat.time[i]))} (acceleration "
            f"{a[i].tolist()}, yaw {describe(float(flat.yaw[i]))} rad): pitched 90 degrees, the attitude is "
            "undefined"
        )
    (xb, yb, zb), c, w, alpha = flat_core(
        t_vec,
        tuple(flat.jerk.T),
        tuple(flat.snap.T),
        flat.yaw,
        flat.yaw_rate,
        flat.yaw_acceleration,
        al.ARRAY,
    )
    R = np.stack([np.stack(xb, -1), np.stack(yb, -1), np.stack(zb, -1)], axis=-1)
    omega = np.stack(w, axis=-1)
    alpha_arr = np.stack(alpha, axis=-1)
    J = params.inertia
    moments = alpha_arr @ J.T + np.cross(omega, omega @ J.T)
    thrust = params.mass * c
    wrench = np.column_stack([thrust, moments if params.yaw_from_rotors else moments[:, :2]])
    raw = wrench @ params.mixer.T
    tol = 1e-9 * params.rotor_force_max
    within = (raw >= params.rotor_force_min - tol) & (raw <= params.rotor_force_max + tol)
    feasible = np.all(within, axis=1)
    quat = rotation_to_quat(R)
    state = np.column_stack([flat.position, flat.velocity, quat, omega])
    return FlatState(R, quat, omega, alpha_arr, thrust, moments, raw, feasible, state)
