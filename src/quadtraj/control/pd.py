"""The paper's near-hover PD controller (its Section V, equations 5-8).

Position loop, equation (6), for each world axis ``i``::

    a_des,i = a_T,i + k_d,i (v_T,i - v_i) + k_p,i (r_T,i - r_i)

Attitude set points, equation (7), the hover linearisation of the ZXY Euler
convention of Michael et al. 2010 ("The GRASP multiple micro-UAV testbed")::

    phi_d   = (a_des,1 sin psi_T - a_des,2 cos psi_T) / g
    theta_d = (a_des,1 cos psi_T + a_des,2 sin psi_T) / g,    psi_d = psi_T

Inputs, equation (8)::

    u1 = m g + m a_des,3
    u2 = [k_p,phi (phi_d - phi) + k_d,phi (p_d - p), ... theta ..., ... psi ...]

Two readings the paper leaves open are fixed as in its reference [2] (the UPenn
course) and in Michael et al. 2010: the desired rates are ``p_d = q_d = 0`` and
``r_d = psi_T'``; and ``u2`` is an angular acceleration, so the moment is
``M = J u2``. (Read as a moment in N m, the gains of equation (13) would ask
the 0.18 kg vehicle for 100 N m per radian of pitch error, while its rotors give at
most 0.086 m x 0.88 N = 0.076 N m.) The yaw error ``psi_d - psi`` is taken into ``[-pi, pi]``:
itself when it is inside (exact, and no trigonometry on the way), else modulo ``2 pi``
through ``atan2(sin, cos)``.

``tilt_compensation=True`` is *not* in the paper: it divides ``u1`` by
``cos(phi) cos(theta)``, the vertical component of the body z axis, so that the
vertical thrust equals ``m (g + a_des,3)`` when the vehicle is tilted. On the course
helix this removes the z error the paper reports (see
:func:`quadtraj.experiments.flight.helix_pd`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInputError
from ..vehicle import algebra as al
from ._gains import axis_gains

__all__ = ["PDController", "PDGains"]


def _wrap_angle(a, xp):
    """The angle ``a`` (rad, a float or an array) taken into ``[-pi, pi]``: ``a`` itself
    where it is inside (exact), else ``atan2(sin a, cos a)`` (as the compiled loop)."""
    if isinstance(a, float):
        return a if -math.pi <= a <= math.pi else xp.atan2(xp.sin(a), xp.cos(a))
    inside = (a >= -math.pi) & (a <= math.pi)
    if np.all(inside):
        return a
    return np.where(inside, a, xp.atan2(xp.sin(a), xp.cos(a)))


@dataclass(frozen=True)
class PDGains:
    """Gains of the near-hover PD controller; defaults are the paper's equation (13).

    Attributes
    ----------
    kp_position, kd_position : tuple of 3
        Per world axis x, y, z; 1/s^2 and 1/s.
    kp_attitude, kd_attitude : tuple of 3
        Roll, pitch, yaw; 1/s^2 and 1/s (angular acceleration per rad and per rad/s).
    """

    kp_position: tuple = (4.5, 4.5, 4.5)
    kd_position: tuple = (0.5, 0.5, 0.5)
    kp_attitude: tuple = (75.0, 100.0, 20.0)
    kd_attitude: tuple = (0.5, 0.5, 0.5)

    def __post_init__(self) -> None:
        for name in ("kp_position", "kd_position", "kp_attitude", "kd_attitude"):
            object.__setattr__(self, name, axis_gains(name, getattr(self, name)))


@dataclass(frozen=True)
class PDController:
    """The paper's near-hover PD controller.

    Parameters
    ----------
    gains : PDGains, optional
        Default: the paper's equation (13).
    tilt_compensation : bool, optional
        Divide the thrust by ``cos(phi) cos(theta)`` (not in the paper; default False,
        the paper's controller exactly). The divisor is kept >= 0.2 (tilt <= 78 deg).
    name : str, optional
        Label for tables and plots; default "pd" ("pd+tilt" with tilt compensation).
    """

    gains: PDGains = field(default_factory=PDGains)
    tilt_compensation: bool = False
    name: str = "pd"

    def __post_init__(self) -> None:
        if not isinstance(self.gains, PDGains):
            raise InvalidInputError(f"`gains` must be a PDGains; got {type(self.gains).__name__}")
        if self.name == "pd" and self.tilt_compensation:
            object.__setattr__(self, "name", "pd+tilt")

    def command(self, state, reference, vehicle, xp) -> tuple:
        """Commanded ``(thrust, M_x, M_y, M_z)`` (see :mod:`quadtraj.control.base`)."""
        r, gn = reference, self.gains
        p, v, q, w = state.position, state.velocity, state.quaternion_xyzw, state.angular_velocity
        rp, rv, ra = r.position, r.velocity, r.acceleration
        kp, kd = gn.kp_position, gn.kd_position
        a = [ra[i] + kd[i] * (rv[i] - v[i]) + kp[i] * (rp[i] - p[i]) for i in range(3)]
        g = vehicle.gravity
        psi_t = r.yaw
        cp, sp = xp.cos(psi_t), xp.sin(psi_t)
        phi_d = (a[0] * sp - a[1] * cp) / g
        theta_d = (a[0] * cp + a[1] * sp) / g
        R = al.quat_to_matrix(q[0], q[1], q[2], q[3])
        phi = xp.asin(xp.clip(R[7], -1.0, 1.0))
        theta = xp.atan2(-R[6], R[8])
        psi = xp.atan2(-R[1], R[4])
        d_psi = psi_t - psi
        e_psi = _wrap_angle(d_psi, xp)
        u1 = vehicle.mass * (g + a[2])
        if self.tilt_compensation:
            u1 = u1 / xp.clip(R[8], 0.2, 1.0)
        kpa, kda = gn.kp_attitude, gn.kd_attitude
        u2 = (
            kpa[0] * (phi_d - phi) + kda[0] * (0.0 - w[0]),
            kpa[1] * (theta_d - theta) + kda[1] * (0.0 - w[1]),
            kpa[2] * e_psi + kda[2] * (r.yaw_rate - w[2]),
        )
        M = al.mat_vec(vehicle.inertia, u2)
        return u1, M[0], M[1], M[2]
