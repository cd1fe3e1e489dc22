"""Vehicle parameters: a typed, validated record and two presets with their sources.

Frames: world ENU (z up), body FLU (x forward, y left, z up). A rotor at body
position ``(x_i, y_i)`` pushes along body ``+z`` with force ``f_i >= 0`` (N), so the
body wrench is::

    thrust = sum f_i,   M_x = sum y_i f_i,   M_y = -sum x_i f_i,   M_z = sum s_i kappa f_i

with ``kappa`` the rotor's drag-torque to thrust ratio (m) and ``s_i = +1`` when the
reaction torque of rotor ``i`` on the body points along ``+z``. When ``kappa`` is
``None`` the yaw moment is not produced by the rotors in the model: it is applied as
commanded, as the UPenn course simulator does (see :data:`PAPER_VEHICLE`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .._checks import as_float_array, describe, require_positive
from ..errors import InvalidInputError

__all__ = ["CRAZYFLIE_2", "PAPER_VEHICLE", "VehicleParams"]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class VehicleParams:
    """Rigid-body and actuator parameters of a quadrotor.

    Parameters
    ----------
    name : str
        A label.
    mass : float
        Mass, kg (> 0).
    inertia : array_like, shape (3, 3)
        Inertia tensor about the centre of mass in the body frame, kg m^2; must be
        symmetric positive definite.
    rotor_positions : array_like, shape (4, 2)
        Body ``(x, y)`` of each rotor hub, m.
    rotor_force_max : float
        Largest force one rotor produces, N.
    rotor_force_min : float, optional
        Smallest force one rotor produces, N (default 0).
    yaw_torque_coefficient : float or None, optional
        Drag torque per unit thrust ``kappa``, m. ``None``: the yaw moment bypasses
        the rotors (applied as commanded).
    rotor_yaw_signs : array_like, shape (4,), optional
        ``+1`` or ``-1`` per rotor: sign of its reaction torque about body ``+z``.
    gravity : float, optional
        Gravitational acceleration, m/s^2 (default 9.81).
    rotor_gains : array_like, shape (4,), optional
        Force each rotor produces per newton commanded (after clamping to
        ``[rotor_force_min, rotor_force_max]``); 1 is nominal (the default), e.g. 0.95 a
        rotor 5 % weaker than the controller believes. Finite and >= 0.
    source : str, optional
        Where the numbers come from.

    Attributes
    ----------
    inertia_inv : ndarray, shape (3, 3)
        Inverse inertia, 1/(kg m^2).
    allocation : ndarray, shape (4, 4) or (3, 4)
        Wrench from rotor forces: ``[thrust, M_x, M_y(, M_z)] = allocation @ f``.
    mixer : ndarray, shape (4, 4) or (4, 3)
        Rotor forces from the wrench (the inverse, or the least-norm pseudo-inverse
        when the yaw moment bypasses the rotors).
    """

    name: str
    mass: float
    inertia: np.ndarray
    rotor_positions: np.ndarray
    rotor_force_max: float
    rotor_force_min: float = 0.0
    yaw_torque_coefficient: float | None = None
    rotor_yaw_signs: np.ndarray = field(default_factory=lambda: np.array([-1.0, 1.0, -1.0, 1.0]))
    gravity: float = 9.81
    source: str = ""
    rotor_gains: np.ndarray = field(default_factory=lambda: np.ones(4))
    inertia_inv: np.ndarray = field(init=False, repr=False)
    allocation: np.ndarray = field(init=False, repr=False)
    mixer: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "mass", require_positive("mass", self.mass))
        put(self, "gravity", require_positive("gravity", self.gravity))
        put(self, "inertia", _readonly(_check_inertia(self.inertia)))
        pos = as_float_array("rotor_positions", self.rotor_positions, shape=(4, 2))
        put(self, "rotor_positions", _readonly(pos))
        fmax = require_positive("rotor_force_max", self.rotor_force_max)
        fmin = float(as_float_array("rotor_force_min", self.rotor_force_min, ndim=0))
        if not np.isfinite(fmin) or fmin < 0 or fmin >= fmax:
            raise InvalidInputError(
                f"`rotor_force_min` must be finite, >= 0 and < rotor_force_max={describe(fmax)}; "
                f"got {describe(self.rotor_force_min)}"
            )
        put(self, "rotor_force_max", fmax)
        put(self, "rotor_force_min", fmin)
        signs = as_float_array("rotor_yaw_signs", self.rotor_yaw_signs, shape=(4,))
        if not np.all(np.abs(signs) == 1.0):
            raise InvalidInputError(f"`rotor_yaw_signs` must hold +1 or -1; got {signs.tolist()}")
        put(self, "rotor_yaw_signs", _readonly(signs))
        gains = as_float_array("rotor_gains", self.rotor_gains, shape=(4,))
        if not np.all(np.isfinite(gains)) or np.any(gains < 0):
            raise InvalidInputError(f"`rotor_gains` must be finite and >= 0; got {gains.tolist()}")
        put(self, "rotor_gains", _readonly(gains))
        kappa = self.yaw_torque_coefficient
        if kappa is not None:
            kappa = require_positive("yaw_torque_coefficient", kappa)
            put(self, "yaw_torque_coefficient", kappa)
        put(self, "inertia_inv", _readonly(np.linalg.inv(self.inertia)))
        alloc = np.vstack([np.ones(4), pos[:, 1], -pos[:, 0]])
        if kappa is not None:
            alloc = np.vstack([alloc, kappa * signs])
        if np.linalg.matrix_rank(alloc) < alloc.shape[0]:
            raise InvalidInputError(
                f"`rotor_positions`={pos.tolist()} cannot produce independent moments"
            )
        put(self, "allocation", _readonly(alloc))
        mixer = np.linalg.pinv(alloc)
        mixer[np.abs(mixer) < 1e-12 * np.abs(mixer).max()] = 0.0
        put(self, "mixer", _readonly(mixer))

    @property
    def weight(self) -> float:
        """``mass * gravity``, N."""
        return self.mass * self.gravity

    @property
    def yaw_from_rotors(self) -> bool:
        """Whether the yaw moment is produced (and limited) by the rotors."""
        return self.yaw_torque_coefficient is not None

    def replace(self, **changes) -> VehicleParams:
        """A copy with some fields changed (validated again)."""
        allowed = sorted(f.name for f in dataclasses.fields(self) if f.init)
        unknown = sorted(set(changes) - set(allowed))
        if unknown:
            raise InvalidInputError(
                f"VehicleParams has no parameters {unknown}; expected some of {allowed}"
            )
        return dataclasses.replace(self, **changes)


#: Largest magnitude of an inertia entry, kg m^2 (a Crazyflie's is about 1.4e-5, a
#: 1.5 kg frame's about 0.03): beyond it the symmetry and definiteness checks overflow.
MAX_INERTIA = 1e6


def _check_inertia(value) -> np.ndarray:
    J = as_float_array("inertia", value, shape=(3, 3))
    if not np.all(np.abs(J) <= MAX_INERTIA):
        raise InvalidInputError(
            f"`inertia` entries must be finite and at most {MAX_INERTIA:g} kg m^2 in "
            f"magnitude; got {J.tolist()}"
        )
    if not np.allclose(J, J.T, rtol=1e-9, atol=1e-15):
        raise InvalidInputError(f"`inertia` must be symmetric; got {J.tolist()}")
    eig = np.linalg.eigvalsh(0.5 * (J + J.T))
    if eig[0] <= 0:
        raise InvalidInputError(
            f"`inertia` must be positive definite; its smallest eigenvalue is {describe(float(eig[0]))}"
        )
    return J


def _plus_layout(arm: float) -> np.ndarray:
    """Rotors 1..4 at +x, +y, -x, -y (the course simulator's '+' layout)."""
    return np.array([[arm, 0.0], [0.0, arm], [-arm, 0.0], [0.0, -arm]])


def _x_layout(arm: float) -> np.ndarray:
    """Rotors M1..M4 front-right, back-right, back-left, front-left (Crazyflie 2.x)."""
    c = arm / np.sqrt(2.0)
    return np.array([[c, -c], [-c, -c], [-c, c], [c, c]])


_G = 9.81
_PAPER_MASS = 0.18

PAPER_VEHICLE = VehicleParams(
    name="course quadrotor (paper)",
    mass=_PAPER_MASS,
    inertia=np.array([[2.5e-4, 0.0, 2.55e-6], [0.0, 2.32e-4, 0.0], [2.55e-6, 0.0, 3.738e-4]]),
    rotor_positions=_plus_layout(0.086),
    rotor_force_max=2.0 * _PAPER_MASS * _G / 4.0,
    rotor_force_min=0.0,
    yaw_torque_coefficient=None,
    gravity=_G,
    source=(
        "The vehicle of the UPenn 'Robotics: Aerial Robotics' course simulator, the "
        "paper's reference [2]: m = 0.18 kg, the inertia above, arm 0.086 m, g = 9.81, "
        "'+' rotor layout; each rotor force clamped to [0, 2 m g / 4]; thrust and roll/pitch "
        "moments pass through the clamped rotors, the yaw moment is applied directly."
    ),
)
"""The paper's vehicle (Section VI-C), from the UPenn course simulator."""

CRAZYFLIE_2 = VehicleParams(
    name="Crazyflie 2.x",
    mass=0.027,
    inertia=1e-6
    * np.array(
        [
            [16.571710, 0.830806, 0.718277],
            [0.830806, 16.655602, 1.800197],
            [0.718277, 1.800197, 29.261652],
        ]
    ),
    rotor_positions=_x_layout(0.046),
    rotor_force_max=0.091492681 + 0.067673604,
    rotor_force_min=0.0,
    yaw_torque_coefficient=0.005964552,
    rotor_yaw_signs=np.array([-1.0, 1.0, -1.0, 1.0]),
    gravity=_G,
    source=(
        "J. Förster, 'System Identification of the Crazyflie 2.0 Nano Quadrocopter', "
        "B.Sc. thesis, ETH Zurich, 2015: full inertia tensor, thrust-to-torque ratio "
        "0.005964552 m, static thrust f = 0.0915 u^2 + 0.0677 u (u the normalised PWM), "
        "so 0.159 N per motor at full command; arm 0.046 m (X layout); mass 0.027 kg "
        "(Bitcraze's take-off weight of the Crazyflie 2.0). Propellers M1/M3 and M2/M4 "
        "spin in opposite senses; the signs of their reaction torques are a modelling "
        "choice that only matters for yaw saturation."
    ),
)
"""A Crazyflie 2.x from published system identification (Förster 2015)."""
