"""Attitude conversions: quaternions ``xyzw``, rotation matrices and ZXY Euler angles.

A rotation matrix ``R`` maps body (FLU) coordinates to world (ENU) coordinates. The
quaternion order is ``[x, y, z, w]`` (scalar last, as scipy's ``Rotation``).

The ZXY Euler convention is the one of Michael et al., "The GRASP multiple micro-UAV
testbed", IEEE RAM 2010, which the paper's near-hover controller assumes:
``R = Rz(psi) @ Rx(phi) @ Ry(theta)`` with roll ``phi``, pitch ``theta``, yaw ``psi``
(rad). Its third column is ``[cos(psi) sin(theta) + cos(theta) sin(phi) sin(psi),
sin(psi) sin(theta) - cos(psi) cos(theta) sin(phi), cos(phi) cos(theta)]``, which
linearised about hover gives the paper's equation (7).
"""

from __future__ import annotations

import numpy as np

from .._checks import as_float_array, scaled_norm
from ..errors import InvalidInputError

__all__ = [
    "euler_zxy_from_rotation",
    "quat_to_rotation",
    "rotation_from_euler_zxy",
    "rotation_to_quat",
]


def quat_to_rotation(quat_xyzw) -> np.ndarray:
    """Rotation matrices of quaternions.

    Parameters
    ----------
    quat_xyzw : array_like, shape (..., 4)
        Quaternions, scalar last; normalised here.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Body-to-world rotation matrices.
    """
    q = as_float_array("quat_xyzw", quat_xyzw)
    if q.shape[-1:] != (4,):
        raise InvalidInputError(f"`quat_xyzw` must have shape (..., 4); got {q.shape}")
    norm = scaled_norm(q, axis=-1, keepdims=True)
    if np.any(norm == 0):
        bad = tuple(int(i) for i in np.argwhere(norm[..., 0] == 0)[0])
        raise InvalidInputError(f"`quat_xyzw` has a zero quaternion at index {bad}")
    q = q / norm
    x, y, z, w = np.moveaxis(q, -1, 0)
    R = np.empty((*q.shape[:-1], 3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def rotation_to_quat(R) -> np.ndarray:
    """Unit quaternions ``xyzw`` (with ``w >= 0``) of rotation matrices ``(..., 3, 3)``.

    Uses the largest-diagonal branch for accuracy (Shepperd's method).

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices.

    Returns
    -------
    ndarray, shape (..., 4)
        ``quat_xyzw``.
    """
    R = as_float_array("R", R)
    if R.shape[-2:] != (3, 3):
        raise InvalidInputError(f"`R` must have shape (..., 3, 3); got {R.shape}")
    m = R.reshape(-1, 3, 3)
    tr = np.trace(m, axis1=1, axis2=2)
    cand = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    k = np.argmax(cand, axis=1)
    q = np.empty((m.shape[0], 4))
    for branch in range(4):
        sel = k == branch
        if not np.any(sel):
            continue
        r = m[sel]
        q[sel] = _shepperd_branch(r, branch)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    return q.reshape(*R.shape[:-2], 4)


def _shepperd_branch(r: np.ndarray, branch: int) -> np.ndarray:
    r00, r11, r22 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    d10, d01 = r[:, 1, 0], r[:, 0, 1]
    d20, d02 = r[:, 2, 0], r[:, 0, 2]
    d21, d12 = r[:, 2, 1], r[:, 1, 2]
    if branch == 0:
        s = 2.0 * np.sqrt(1.0 + r00 + r11 + r22)
        return np.stack([(d21 - d12) / s, (d02 - d20) / s, (d10 - d01) / s, 0.25 * s], axis=1)
    if branch == 1:
        s = 2.0 * np.sqrt(1.0 + r00 - r11 - r22)
        return np.stack([0.25 * s, (d01 + d10) / s, (d02 + d20) / s, (d21 - d12) / s], axis=1)
    if branch == 2:
        s = 2.0 * np.sqrt(1.0 - r00 + r11 - r22)
        return np.stack([(d01 + d10) / s, 0.25 * s, (d12 + d21) / s, (d02 - d20) / s], axis=1)
    s = 2.0 * np.sqrt(1.0 - r00 - r11 + r22)
    return np.stack([(d02 + d20) / s, (d12 + d21) / s, 0.25 * s, (d10 - d01) / s], axis=1)


def rotation_from_euler_zxy(phi, theta, psi) -> np.ndarray:
    """``Rz(psi) Rx(phi) Ry(theta)`` for broadcastable angle arrays (rad); shape (..., 3, 3).

    Parameters
    ----------
    phi, theta, psi : array_like
        Roll, pitch and yaw, radians, broadcastable together.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (phi, theta, psi)))
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    R = np.empty((*phi.shape, 3, 3))
    R[..., 0, 0] = cp * ct - sf * sp * st
    R[..., 0, 1] = -cf * sp
    R[..., 0, 2] = cp * st + ct * sf * sp
    R[..., 1, 0] = ct * sp + cp * sf * st
    R[..., 1, 1] = cf * cp
    R[..., 1, 2] = sp * st - cp * ct * sf
    R[..., 2, 0] = -cf * st
    R[..., 2, 1] = sf
    R[..., 2, 2] = cf * ct
    return R


def euler_zxy_from_rotation(R) -> np.ndarray:
    """ZXY Euler angles ``[phi, theta, psi]`` (rad) of rotations ``(..., 3, 3)``; shape (..., 3).

    ``phi`` lies in ``[-pi/2, pi/2]``; the representation is singular at ``|phi| = pi/2``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices, body to world.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    R = np.asarray(R, dtype=float)
    phi = np.arcsin(np.clip(R[..., 2, 1], -1.0, 1.0))
    theta = np.arctan2(-R[..., 2, 0], R[..., 2, 2])
    psi = np.arctan2(-R[..., 0, 1], R[..., 1, 1])
    return np.stack([phi, theta, psi], axis=-1)
