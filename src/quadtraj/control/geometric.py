"""Geometric tracking control on SE(3) with full differential-flatness feed-forward.

The controller of Lee, Leok and McClamroch, "Geometric tracking control of a
quadrotor UAV on SE(3)", CDC 2010, with the desired attitude built as in Mellinger
and Kumar, "Minimum snap trajectory generation and control for quadrotors", ICRA 2011:

* commanded acceleration ``a_c = a_T + K_p e_p + K_v e_v`` (errors reference minus
  actual), thrust vector ``t = a_c + g e3``, thrust ``m t . R e3``;
* desired attitude ``R_d`` from ``t`` and the reference yaw, and desired body rates
  ``w_d`` and angular acceleration ``w_d'`` from the reference jerk and snap through
  the flatness map (:func:`quadtraj.vehicle.flatness.flat_core`), evaluated on the
  commanded ``t``;
* moment ``M = J (-k_R e_R - k_w e_w) + w x J w - J (hat(w) R^T R_d w_d - R^T R_d w_d')``
  with ``e_R = vee(R_d^T R - R^T R_d) / 2`` and ``e_w = w - R^T R_d w_d``.

Gains are per unit mass and per unit inertia (accelerations), so the same gains suit
vehicles of different size. RotorPy's ``SE3Control`` feeds forward neither ``w_d``
nor ``w_d'``; here both are used (``feedforward=False`` drops them for comparison).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..vehicle import algebra as al
from ..vehicle.flatness import flat_core
from ._gains import axis_gains

__all__ = ["GeometricController"]


@dataclass(frozen=True)
class GeometricController:
    """SE(3) tracking controller (Lee et al. 2010) with flatness feed-forward.

    Parameters
    ----------
    kp_position : float or array_like (3,), optional
        Position gain per world axis, 1/s^2 (default 16).
    kd_position : float or array_like (3,), optional
        Velocity gain, 1/s (default 8: critically damped with ``kp = 16``).
    k_attitude : float or array_like (3,), optional
        Attitude gain per body axis, 1/s^2 (default 400).
    k_rate : float or array_like (3,), optional
        Body-rate gain, 1/s (default 40).
    feedforward : bool, optional
        Use the desired body rates and angular acceleration (default True).
    name : str, optional
        Label for tables and plots; default "geometric".
    """

    kp_position: tuple = (16.0, 16.0, 16.0)
    kd_position: tuple = (8.0, 8.0, 8.0)
    k_attitude: tuple = (400.0, 400.0, 400.0)
    k_rate: tuple = (40.0, 40.0, 40.0)
    feedforward: bool = True
    name: str = "geometric"

    def __post_init__(self) -> None:
        for name in ("kp_position", "kd_position", "k_attitude", "k_rate"):
            object.__setattr__(self, name, axis_gains(name, getattr(self, name)))

    def command(self, state, reference, vehicle, xp) -> tuple:
        """Commanded ``(thrust, M_x, M_y, M_z)`` (see :mod:`quadtraj.control.base`)."""
        r = reference
        p, v, q = state.position, state.velocity, state.quaternion_xyzw
        rp, rv, ra = r.position, r.velocity, r.acceleration
        kp, kd = self.kp_position, self.kd_position
        g = vehicle.gravity
        t_vec = [ra[i] + kd[i] * (rv[i] - v[i]) + kp[i] * (rp[i] - p[i]) for i in range(3)]
        t_vec[2] = t_vec[2] + g
        (xb, yb, zb), _, w_d, a_d = flat_core(
            t_vec, r.jerk, r.snap, r.yaw, r.yaw_rate, r.yaw_acceleration, xp
        )
        R = al.quat_to_matrix(q[0], q[1], q[2], q[3])
        thrust = vehicle.mass * (t_vec[0] * R[2] + t_vec[1] * R[5] + t_vec[2] * R[8])
        Rd = (xb[0], yb[0], zb[0], xb[1], yb[1], zb[1], xb[2], yb[2], zb[2])
        e_rot = _attitude_error(Rd, R)
        w = state.angular_velocity
        J = vehicle.inertia
        if self.feedforward:
            # R^T R_d w_d and R^T R_d w_d': the desired rates seen in the body frame
            wd_b = al.mat_t_vec(R, al.mat_vec(Rd, w_d))
            ad_b = al.mat_t_vec(R, al.mat_vec(Rd, a_d))
        else:
            wd_b = ad_b = (0.0, 0.0, 0.0)
        e_w = al.sub(w, wd_b)
        kr, kw = self.k_attitude, self.k_rate
        ff = al.sub(ad_b, al.cross(w, wd_b))
        acc = tuple(-kr[i] * e_rot[i] - kw[i] * e_w[i] + ff[i] for i in range(3))
        M = al.add(al.mat_vec(J, acc), al.cross(w, al.mat_vec(J, w)))
        return thrust, M[0], M[1], M[2]


def _attitude_error(Rd, R):
    """``vee(R_d^T R - R^T R_d) / 2`` for row-major 9-tuples."""

    # E = R_d^T R, entries E_ij = sum_k Rd[k, i] R[k, j]
    def e(i, j):
        return Rd[i] * R[j] + Rd[3 + i] * R[3 + j] + Rd[6 + i] * R[6 + j]

    return (0.5 * (e(2, 1) - e(1, 2)), 0.5 * (e(0, 2) - e(2, 0)), 0.5 * (e(1, 0) - e(0, 1)))
