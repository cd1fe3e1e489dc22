"""A pure-NumPy reference of the flight model, written independently of quadtraj.

The rigid body (world ENU, body FLU, quaternion xyzw), classical RK4 with the
quaternion renormalised, and the rotors: a least-norm mix of the commanded wrench,
forces clamped, each multiplied by its rotor gain.
"""

import numpy as np


def rotation(q):
    """Rotation of a quaternion xyzw as I + 2 w [v]x + 2 [v]x^2 (the model's form off the unit sphere)."""
    v, w = q[:3], q[3]
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + 2.0 * w * vx + 2.0 * vx @ vx


def hamilton(a, b):
    av, aw, bv, bw = a[:3], a[3], b[:3], b[3]
    return np.concatenate([aw * bv + bw * av + np.cross(av, bv), [aw * bw - av @ bv]])


def model(x, u, params):
    """Newton-Euler: p' = v, m v' = T R e3 - m g e3, q' = q (x) (w, 0) / 2, J w' = M - w x J w."""
    q, w = x[6:10], x[10:13]
    J = params.inertia
    acc = u[0] / params.mass * rotation(q)[:, 2] - np.array([0.0, 0.0, params.gravity])
    dq = 0.5 * hamilton(q, np.concatenate([w, [0.0]]))
    dw = np.linalg.solve(J, u[1:] - np.cross(w, J @ w))
    return np.concatenate([x[3:6], acc, dq, dw])


def rk4(x, u, h, params):
    k1 = model(x, u, params)
    k2 = model(x + h / 2 * k1, u, params)
    k3 = model(x + h / 2 * k2, u, params)
    k4 = model(x + h * k3, u, params)
    y = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    y[6:10] /= np.linalg.norm(y[6:10])
    return y


def rotor_allocation(params):
    """Wrench rows from rotor forces, built here from the rotor layout: thrust, roll, pitch
    (and yaw when the rotors make it)."""
    pos = params.rotor_positions
    rows = [np.ones(4), pos[:, 1], -pos[:, 0]]
    if params.yaw_torque_coefficient is not None:
        rows.append(params.yaw_torque_coefficient * params.rotor_yaw_signs)
    return np.array(rows)


def actuate(cmd, params, gains):
    """(rotor forces, applied wrench, saturated) for a commanded [T, M_x, M_y, M_z]."""
    A = rotor_allocation(params)
    n_in = A.shape[0]
    raw = np.linalg.lstsq(A, cmd[:n_in], rcond=None)[0]
    clamped = np.clip(raw, params.rotor_force_min, params.rotor_force_max)
    forces = np.asarray(gains) * clamped
    wrench = np.concatenate([A @ forces, cmd[n_in:]])
    return forces, wrench, bool(np.any(np.abs(raw - clamped) > 1e-12 * params.rotor_force_max))


def control_period(x, cmd, h, substeps, params, gains):
    """One zero-order-hold period: actuate, then ``substeps`` RK4 steps of length h."""
    forces, wrench, sat = actuate(np.asarray(cmd, dtype=float), params, gains)
    for _ in range(substeps):
        x = rk4(x, wrench, h, params)
    return x, forces, wrench, sat
