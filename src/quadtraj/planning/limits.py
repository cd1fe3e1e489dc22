"""Limits: what a vehicle can fly, as a typed record with presets from the vehicle presets.

Every bound is optional (``None`` leaves it unchecked) and in SI units. The position
axes of a trajectory are its first three (x, y, z in metres, world ENU); a fourth axis is
the yaw (radians). The limits are:

``max_speed``, ``max_acceleration``, ``max_jerk``
    Bounds on the Euclidean norms ``|r'|``, ``|r''|``, ``|r'''|`` (m/s, m/s^2, m/s^3).
``velocity_box``, ``acceleration_box``, ``jerk_box``
    Per-axis bounds ``|r_d^(k)| <= box[d]`` on x, y, z (same units), as firmware
    controllers often cap each axis separately.
``max_tilt``
    Largest angle between the body ``z`` axis (the thrust direction ``r'' + g e3``) and
    the world vertical, radians, in ``(0, pi]``.
``thrust_range``
    ``(low, high)`` bounds on the mass-normalised collective thrust ``|r'' + g e3|``,
    m/s^2. From a :class:`~quadtraj.VehicleParams` it is ``4 f_min / m`` to
    ``4 f_max / m`` (:meth:`Limits.from_vehicle`).
``max_body_rate``
    Bound on the roll/pitch body rate ``sqrt(p^2 + q^2) = |z_B'|`` (rad/s), the rate at
    which the thrust direction turns; it bounds ``|p|`` and ``|q|`` alike and does not
    depend on the yaw (see :mod:`quadtraj.planning.limit_check`).
``max_yaw_rate``
    Bound on ``|psi'|``, the rate of the yaw axis (rad/s).
``rotor_thrust``
    ``True``: every rotor's force within the vehicle's ``[rotor_force_min,
    rotor_force_max]`` (N), the forces from the flatness map's thrust and body moments
    through the vehicle's mixer; the vehicle is given to the check (a certified bound,
    see :mod:`quadtraj.planning.limit_rotors`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, describe, require_positive
from ..errors import InvalidInputError
from ..vehicle.params import CRAZYFLIE_2, PAPER_VEHICLE, VehicleParams

__all__ = ["CRAZYFLIE_2_LIMITS", "LIMIT_PRESETS", "PAPER_VEHICLE_LIMITS", "Limits"]

#: The names of the checks, in report order (a box check is named after its quantity).
LIMIT_NAMES = (
    "speed",
    "acceleration",
    "jerk",
    "velocity_box",
    "acceleration_box",
    "jerk_box",
    "tilt",
    "thrust",
    "rotor_thrust",
    "body_rate",
    "yaw_rate",
)

_SCALARS = ("max_speed", "max_acceleration", "max_jerk", "max_body_rate", "max_yaw_rate")
_BOXES = ("velocity_box", "acceleration_box", "jerk_box")
#: The accepted range of a bound (SI units): far beyond any vehicle either way, and narrow
#: enough that the checks' squares, products and ratios of bounds stay inside float64.
MIN_BOUND, MAX_BOUND = 1e-12, 1e12


def _bound_in_range(key: str, value: float) -> float:
    if not MIN_BOUND <= value <= MAX_BOUND:
        raise InvalidInputError(
            f"`{key}` must lie in [{MIN_BOUND:g}, {MAX_BOUND:g}]; got {describe(value)}"
        )
    return value


@dataclass(frozen=True)
class Limits:
    """Bounds a trajectory must respect for all time (see the module notes for each).

    Parameters
    ----------
    max_speed, max_acceleration, max_jerk : float, optional
        Norm bounds, m/s, m/s^2, m/s^3, in [1e-12, 1e12] (``MIN_BOUND``, ``MAX_BOUND``)
        as every bound.
    velocity_box, acceleration_box, jerk_box : array_like of 3 floats, optional
        Per-axis bounds on x, y, z, same units (> 0).
    max_tilt : float, optional
        Largest tilt of the thrust direction from vertical, radians, in (0, pi].
    thrust_range : (float, float), optional
        ``(low, high)`` mass-normalised collective thrust, m/s^2, ``0 <= low < high``.
    max_body_rate : float, optional
        Roll/pitch body rate bound ``sqrt(p^2 + q^2)``, rad/s.
    max_yaw_rate : float, optional
        Yaw-axis rate bound ``|psi'|``, rad/s.
    rotor_thrust : bool, optional
        Check every rotor's force against the vehicle's range (default False).
    gravity : float, optional
        Gravitational acceleration used for tilt, thrust and body rate, m/s^2.
    name, source : str, optional
        A label and where the numbers come from.

    Raises
    ------
    InvalidInputError
        A bound that is not a positive finite number (or not 3 of them for a box), a tilt
        outside (0, pi], or a thrust range that is not ``0 <= low < high``.

    Examples
    --------
    >>> from quadtraj import Limits
    >>> Limits(max_speed=2.0, max_tilt=0.5).names
    ('speed', 'tilt')
    """

    max_speed: float | None = None
    max_acceleration: float | None = None
    max_jerk: float | None = None
    velocity_box: tuple[float, float, float] | None = None
    acceleration_box: tuple[float, float, float] | None = None
    jerk_box: tuple[float, float, float] | None = None
    max_tilt: float | None = None
    thrust_range: tuple[float, float] | None = None
    max_body_rate: float | None = None
    max_yaw_rate: float | None = None
    rotor_thrust: bool = False
    gravity: float = 9.81
    name: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        put = object.__setattr__
        for key in _SCALARS:
            if getattr(self, key) is not None:
                put(self, key, _bound_in_range(key, require_positive(key, getattr(self, key))))
        for key in _BOXES:
            value = getattr(self, key)
            if value is not None:
                box = as_float_array(key, value, shape=(3,))
                if np.any(box < MIN_BOUND) or np.any(box > MAX_BOUND):
                    raise InvalidInputError(
                        f"`{key}` must hold 3 numbers in [{MIN_BOUND:g}, {MAX_BOUND:g}]; "
                        f"got {box.tolist()}"
                    )
                put(self, key, tuple(float(b) for b in box))
        if self.max_tilt is not None:
            tilt = require_positive("max_tilt", self.max_tilt)
            if tilt > math.pi:
                raise InvalidInputError(
                    f"`max_tilt` must lie in (0, pi] rad; got {describe(self.max_tilt)}"
                )
            put(self, "max_tilt", tilt)
        if self.thrust_range is not None:
            lo, hi = (
                float(v) for v in as_float_array("thrust_range", self.thrust_range, shape=(2,))
            )
            if not 0.0 <= lo < hi <= MAX_BOUND:
                raise InvalidInputError(
                    f"`thrust_range` must be (low, high) with 0 <= low < high <= {MAX_BOUND:g} "
                    f"m/s^2; got {[lo, hi]}"
                )
            put(self, "thrust_range", (lo, hi))
        if not isinstance(self.rotor_thrust, bool | np.bool_):
            raise InvalidInputError(
                f"`rotor_thrust` must be True or False; got {describe(self.rotor_thrust)}"
            )
        put(self, "rotor_thrust", bool(self.rotor_thrust))
        put(self, "gravity", require_positive("gravity", self.gravity))

    @property
    def names(self) -> tuple[str, ...]:
        """The checks these limits ask for, in :data:`LIMIT_NAMES` order."""
        given = {
            "speed": self.max_speed,
            "acceleration": self.max_acceleration,
            "jerk": self.max_jerk,
            "velocity_box": self.velocity_box,
            "acceleration_box": self.acceleration_box,
            "jerk_box": self.jerk_box,
            "tilt": self.max_tilt,
            "thrust": self.thrust_range,
            "body_rate": self.max_body_rate,
            "yaw_rate": self.max_yaw_rate,
            "rotor_thrust": True if self.rotor_thrust else None,
        }
        return tuple(n for n in LIMIT_NAMES if given[n] is not None)

    def replace(self, **changes) -> Limits:
        """A copy with some fields changed (validated again); ``None`` removes a bound."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_vehicle(cls, params: VehicleParams, **overrides) -> Limits:
        """Limits derived from a vehicle's rotors: thrust range and tilt.

        ``thrust_range = (4 f_min / m, 4 f_max / m)`` (every rotor at its bound) and
        ``max_tilt = arccos(g / (4 f_max / m))``, the largest tilt at which full thrust
        still holds the altitude (omitted when full thrust is below the weight). The
        other bounds are ``None`` unless given in ``overrides``.
        """
        if not isinstance(params, VehicleParams):
            raise InvalidInputError(
                f"`params` must be a VehicleParams; got {type(params).__name__}"
            )
        lo = 4.0 * params.rotor_force_min / params.mass
        hi = 4.0 * params.rotor_force_max / params.mass
        g = params.gravity
        fields: dict[str, object] = {
            "thrust_range": (lo, hi),
            "max_tilt": math.acos(g / hi) if hi > g else None,
            "gravity": g,
            "name": f"{params.name} (rotor limits)",
            "source": f"thrust range 4 f_min/m .. 4 f_max/m and tilt arccos(g m / (4 f_max)) "
            f"of {params.name}",
        }
        fields.update(overrides)
        return cls(**fields)  # type: ignore[arg-type]  # checked by __post_init__


_GYRO_RANGE = math.radians(2000.0)

PAPER_VEHICLE_LIMITS = Limits.from_vehicle(
    PAPER_VEHICLE,
    name="course quadrotor (paper)",
    source=(
        "Derived from PAPER_VEHICLE: each rotor clamped to [0, 2 m g / 4], so the "
        "mass-normalised thrust lies in [0, 2 g] = [0, 19.62] m/s^2, and the largest tilt "
        "holding altitude at full thrust is arccos(1/2) = 60 deg. The course simulator has no "
        "speed, acceleration or rate limit, so none is set."
    ),
)
"""Limits of the paper's vehicle: thrust [0, 2 g] and tilt 60 deg, both derived."""

CRAZYFLIE_2_LIMITS = Limits.from_vehicle(
    CRAZYFLIE_2,
    max_body_rate=_GYRO_RANGE,
    max_yaw_rate=_GYRO_RANGE,
    name="Crazyflie 2.x",
    source=(
        "Derived from CRAZYFLIE_2 (Foerster 2015): 4 x 0.159 N over 0.027 kg gives a "
        "mass-normalised thrust in [0, 23.6] m/s^2 (thrust-to-weight 2.4) and a largest "
        "altitude-holding tilt arccos(9.81 / 23.6) = 65.4 deg. Body and yaw rates are bounded "
        "by the gyroscope's largest full-scale range, 2000 deg/s = 34.9 rad/s (InvenSense "
        "MPU-9250 on the Crazyflie 2.0, Bosch BMI088 on the 2.1). The stock firmware's PID "
        "position controller further caps each velocity axis at 1 m/s and roll/pitch at "
        "20 deg (PID_POS_VEL_*_MAX, PID_VEL_ROLL_MAX in platform_defaults_cf2.h); add them "
        "with replace(velocity_box=(1, 1, 1), max_tilt=math.radians(20)) when flying that "
        "controller."
    ),
)
"""Limits of a Crazyflie 2.x: thrust, tilt (derived) and the gyroscope's rate range."""

#: Preset names (as a mission's ``limits: preset`` and the CLI know them).
LIMIT_PRESETS = {
    "paper": PAPER_VEHICLE_LIMITS,
    "crazyflie": CRAZYFLIE_2_LIMITS,
    "crazyflie2": CRAZYFLIE_2_LIMITS,
}
