"""Newton-Euler rigid-body model of a quadrotor, its actuators and a fixed-step integrator.

State ``x``, shape ``(..., 13)`` (:data:`STATE_SIZE`)::

    x[0:3]   position, world ENU, m
    x[3:6]   velocity, world ENU, m/s
    x[6:10]  attitude quaternion ``xyzw`` (body FLU to world)
    x[10:13] body angular velocity ``[p, q, r]``, body FLU, rad/s

Input ``u``, shape ``(..., 4)``: the wrench the rotors apply, ``[thrust (N),
M_x, M_y, M_z (N m)]`` in the body frame. :func:`actuate` turns a *commanded* wrench
into rotor forces, clamps them to ``[rotor_force_min, rotor_force_max]`` and returns
the wrench actually applied, as the course simulator of the paper does.

Equations (no drag, no motor lag)::

    p' = v,   m v' = thrust R e3 - m g e3,
    q' = 1/2 q (x) [w, 0],   J w' = M - w x J w.

The integrator is the classical fourth-order Runge-Kutta method with the input held
constant over each step (zero-order hold); since the right-hand side is smooth
between control updates, its global error is O(h^4) (verified in the tests, which
also compare with ``scipy.integrate.solve_ivp`` at rtol 1e-12). The quaternion is
renormalised after every step (a projection that keeps the order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, describe, require_positive, scaled_norm
from ..errors import InvalidInputError
from . import algebra as al
from .params import VehicleParams

__all__ = [
    "STATE_SIZE",
    "Actuation",
    "actuate",
    "hover_state",
    "integrate_open_loop",
    "make_state",
    "state_derivative",
]

STATE_SIZE = 13


def make_state(
    position, velocity=(0.0, 0.0, 0.0), quat_xyzw=(0.0, 0.0, 0.0, 1.0), body_rates=(0.0, 0.0, 0.0)
) -> np.ndarray:
    """Assemble a state vector, shape (13,), normalising the quaternion.

    Parameters
    ----------
    position : array_like, shape (3,)
        Metres, world ENU.
    velocity : array_like, shape (3,), optional
        Metres per second, world ENU.
    quat_xyzw : array_like, shape (4,), optional
        Body-to-world attitude (default level, yaw 0).
    body_rates : array_like, shape (3,), optional
        Radians per second, body FLU.

    Returns
    -------
    ndarray, shape (13,)
    """
    p = as_float_array("position", position, shape=(3,))
    v = as_float_array("velocity", velocity, shape=(3,))
    q = as_float_array("quat_xyzw", quat_xyzw, shape=(4,))
    w = as_float_array("body_rates", body_rates, shape=(3,))
    n = float(scaled_norm(q))
    if n == 0:
        raise InvalidInputError("`quat_xyzw` must not be zero")
    return np.concatenate([p, v, q / n, w])


def hover_state(position=(0.0, 0.0, 0.0), yaw: float = 0.0) -> np.ndarray:
    """A state at rest at ``position`` (m) with level attitude and ``yaw`` (rad).

    Parameters
    ----------
    position : array_like, shape (3,), optional
        Metres, world ENU (default the origin).
    yaw : float, optional
        Radians, counter-clockwise.

    Returns
    -------
    ndarray, shape (13,)
    """
    return make_state(position, quat_xyzw=(0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)))


# The component-level kernels below (``dynamics_constants``, ``rk4_step``,
# ``actuate_components``, ``actuator_constants``) also run the loops of
# :mod:`quadtraj.sim` on floats or (N,) arrays; the array API above wraps them.


def dynamics_constants(params: VehicleParams):
    """The dynamics constants as plain floats: (mass, g, J (9), J^-1 (9)).

    :func:`quadtraj.sim.simulate_batch` builds the same tuple with (N,) arrays.
    """
    return (
        params.mass,
        params.gravity,
        tuple(params.inertia.ravel().tolist()),
        tuple(params.inertia_inv.ravel().tolist()),
    )


def _rhs(s, u, c, xp):
    """Right-hand side on components (floats or (N,) arrays); returns 13 components."""
    m, g, J, Jinv = c
    qx, qy, qz, qw = s[6], s[7], s[8], s[9]
    w = (s[10], s[11], s[12])
    f = u[0] / m
    ax = f * 2.0 * (qx * qz + qw * qy)
    ay = f * 2.0 * (qy * qz - qw * qx)
    az = f * (1.0 - 2.0 * (qx * qx + qy * qy)) - g
    qv = (qx, qy, qz)
    qc = al.cross(qv, w)
    dqx = 0.5 * (qw * w[0] + qc[0])
    dqy = 0.5 * (qw * w[1] + qc[1])
    dqz = 0.5 * (qw * w[2] + qc[2])
    dqw = -0.5 * al.dot(qv, w)
    gyro = al.cross(w, al.mat_vec(J, w))
    alpha = al.mat_vec(Jinv, (u[1] - gyro[0], u[2] - gyro[1], u[3] - gyro[2]))
    return (s[3], s[4], s[5], ax, ay, az, dqx, dqy, dqz, dqw, alpha[0], alpha[1], alpha[2])


def rk4_step(s, u, h, c, xp):
    """One RK4 step of length ``h`` with ``u`` held; renormalises the quaternion."""
    k1 = _rhs(s, u, c, xp)
    hh = 0.5 * h
    k2 = _rhs([a + hh * b for a, b in zip(s, k1, strict=True)], u, c, xp)
    k3 = _rhs([a + hh * b for a, b in zip(s, k2, strict=True)], u, c, xp)
    k4 = _rhs([a + h * b for a, b in zip(s, k3, strict=True)], u, c, xp)
    h6 = h / 6.0
    out = [
        a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
        for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4, strict=True)
    ]
    n = xp.sqrt(out[6] * out[6] + out[7] * out[7] + out[8] * out[8] + out[9] * out[9])
    out[6], out[7], out[8], out[9] = out[6] / n, out[7] / n, out[8] / n, out[9] / n
    return out


def state_derivative(t, x, u, params: VehicleParams) -> np.ndarray:
    """``xdot = f(t, x, u, params)``: the pure Newton-Euler model.

    Parameters
    ----------
    t : float
        Time, s (the model is time invariant; kept for the usual ODE signature).
    x : array_like, shape (..., 13)
        States (see the module notes); the quaternion need not be exactly unit.
    u : array_like, shape (..., 4)
        Applied wrench ``[thrust (N), M_x, M_y, M_z (N m)]``, body frame.
    params : VehicleParams

    Returns
    -------
    ndarray, shape (..., 13)
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    if x.shape[-1:] != (STATE_SIZE,):
        raise InvalidInputError(f"`x` must have shape (..., 13); got {x.shape}")
    if u.shape[-1:] != (4,):
        raise InvalidInputError(f"`u` must have shape (..., 4); got {u.shape}")
    comps = _rhs(np.moveaxis(x, -1, 0), np.moveaxis(u, -1, 0), dynamics_constants(params), al.ARRAY)
    return np.stack(np.broadcast_arrays(*comps), axis=-1)


@dataclass(frozen=True)
class Actuation:
    """Result of :func:`actuate` (arrays broadcast over leading axes).

    Attributes
    ----------
    rotor_forces : ndarray, shape (..., 4)
        Clamped rotor forces, N.
    wrench : ndarray, shape (..., 4)
        Applied ``[thrust, M_x, M_y, M_z]`` (N, N m).
    saturated : ndarray of bool, shape (...)
        Whether any rotor force was clamped.
    """

    rotor_forces: np.ndarray
    wrench: np.ndarray
    saturated: np.ndarray


def actuate_components(cmd, params_act, xp):
    """Mix, clamp, apply the rotor gains and re-allocate on components.

    Returns (forces (4), wrench (4), saturated); ``saturated`` compares the mixed
    command with its clamped value, and ``forces`` are the clamped commands times the
    rotor gains (what the rotors produce).
    """
    mixer, alloc, fmin, fmax, yaw_rotors, gains = params_act
    n_in = 4 if yaw_rotors else 3
    raw = [sum(mixer[i][j] * cmd[j] for j in range(n_in)) for i in range(4)]
    clamped = [xp.clip(f, fmin, fmax) for f in raw]
    sat = (
        (raw[0] != clamped[0])
        | (raw[1] != clamped[1])
        | (raw[2] != clamped[2])
        | (raw[3] != clamped[3])
    )
    forces = [g * f for g, f in zip(gains, clamped, strict=True)]
    wrench = [sum(alloc[i][j] * forces[j] for j in range(4)) for i in range(n_in)]
    if not yaw_rotors:
        wrench.append(cmd[3])
    return forces, wrench, sat


def actuator_constants(params: VehicleParams):
    """(mixer rows, allocation rows, f_min, f_max, yaw_from_rotors, rotor gains) for
    :func:`actuate_components`."""
    return (
        params.mixer.tolist(),
        params.allocation.tolist(),
        params.rotor_force_min,
        params.rotor_force_max,
        params.yaw_from_rotors,
        params.rotor_gains.tolist(),
    )


def actuate(thrust, moments, params: VehicleParams) -> Actuation:
    """Rotor forces for a commanded wrench, clamped, and the wrench they produce.

    Parameters
    ----------
    thrust : array_like, shape (...)
        Commanded collective thrust, N.
    moments : array_like, shape (..., 3)
        Commanded body moments, N m.
    params : VehicleParams

    Returns
    -------
    Actuation
        When ``params.yaw_from_rotors`` is false the yaw moment is passed through
        unchanged and the rotor forces solve the thrust and roll/pitch moments in
        the least-norm sense (the course simulator's mixer).
    """
    T = np.asarray(thrust, dtype=float)
    M = np.asarray(moments, dtype=float)
    if M.shape[-1:] != (3,):
        raise InvalidInputError(f"`moments` must have shape (..., 3); got {M.shape}")
    T, Mx, My, Mz = np.broadcast_arrays(T, M[..., 0], M[..., 1], M[..., 2])
    forces, wrench, sat = actuate_components((T, Mx, My, Mz), actuator_constants(params), al.ARRAY)
    return Actuation(np.stack(forces, axis=-1), np.stack(wrench, axis=-1), np.asarray(sat))


def integrate_open_loop(
    x0, inputs, period: float, params: VehicleParams, *, substeps: int = 1
) -> np.ndarray:
    """Integrate the model under piecewise-constant applied wrenches.

    Parameters
    ----------
    x0 : array_like, shape (13,)
        Initial state.
    inputs : array_like, shape (K, 4)
        Wrench ``[thrust, M_x, M_y, M_z]`` held over ``[k T, (k + 1) T)``.
    period : float
        Hold period ``T``, s.
    params : VehicleParams
    substeps : int, optional
        RK4 steps per period (step ``T / substeps``).

    Returns
    -------
    ndarray, shape (K + 1, 13)
        States at ``t = 0, T, ..., K T``.
    """
    x = as_float_array("x0", x0, shape=(STATE_SIZE,))
    U = as_float_array("inputs", inputs, shape=(None, 4))
    T = require_positive("period", period)
    if not isinstance(substeps, int | np.integer) or substeps < 1:
        raise InvalidInputError(f"`substeps` must be a positive integer; got {describe(substeps)}")
    h = T / substeps
    c = dynamics_constants(params)
    out = np.empty((U.shape[0] + 1, STATE_SIZE))
    s = x.tolist()
    out[0] = s
    for k, u in enumerate(U.tolist()):
        for _ in range(substeps):
            s = rk4_step(s, u, h, c, al.SCALAR)
        out[k + 1] = s
    return out
