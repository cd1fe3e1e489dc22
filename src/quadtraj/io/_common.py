"""Helpers shared by the trajectory file formats (private to :mod:`quadtraj.io`).

Checks of the trajectory a writer is given, number formatting, device capacity
policies. The safe reading and writing of files is :mod:`quadtraj.io.files`.
"""

from __future__ import annotations

import logging
import warnings

import numpy as np

from .._checks import as_float_array, describe
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial

__all__: list[str] = []

logger = logging.getLogger(__name__)

#: What a writer does when a trajectory exceeds a device limit (``capacity=``): refuse it,
#: write it with a UserWarning, or write it with only a log record.
CAPACITY_POLICIES = ("raise", "warn", "ignore")


def check_trajectory(trajectory: object, name: str = "trajectory") -> PiecewisePolynomial:
    """Return ``trajectory`` if it is a PiecewisePolynomial, else raise naming ``name``."""
    if not isinstance(trajectory, PiecewisePolynomial):
        raise InvalidInputError(
            f"`{name}` must be a PiecewisePolynomial; got {type(trajectory).__name__}"
        )
    return trajectory


def exact_number(value: float) -> str:
    """Shortest decimal text that reads back to the same float64 (``repr``)."""
    return repr(float(value))


def flight_axes(
    trajectory: PiecewisePolynomial, yaw_if_missing: float | None, fmt: str
) -> np.ndarray:
    """Coefficients ``(M, degree + 1, 4)`` for x, y, z, yaw of a 3- or 4-axis trajectory.

    A trajectory with 3 axes (x, y, z) gets the constant yaw ``yaw_if_missing``
    (radians), logged at INFO level; ``yaw_if_missing=None`` makes it an error.
    Any other dimension is an error: these formats hold exactly x, y, z and yaw.
    """
    coef = trajectory.coefficients
    dim = trajectory.dimension
    if dim == 4:
        return np.array(coef, dtype=float)
    if dim != 3:
        raise InvalidInputError(
            f"{fmt} holds x, y, z and yaw: `trajectory` must have 3 or 4 axes; got {dim}"
        )
    yaw = constant_yaw(yaw_if_missing, fmt)
    logger.info("%s: trajectory has 3 axes; writing a constant yaw of %r rad", fmt, yaw)
    yaw_coef = np.zeros((trajectory.num_segments, trajectory.degree + 1, 1))
    yaw_coef[:, 0, 0] = yaw
    return np.concatenate([np.asarray(coef, dtype=float), yaw_coef], axis=2)


def constant_yaw(yaw_if_missing: float | None, fmt: str) -> float:
    """The yaw (rad) to write for a 3-axis trajectory; ``None`` is an error naming ``fmt``."""
    if yaw_if_missing is None:
        raise InvalidInputError(
            f"{fmt}: `trajectory` has 3 axes (no yaw) and `yaw_if_missing` is None; "
            "pass a constant yaw in radians, e.g. yaw_if_missing=0.0"
        )
    return float(as_float_array("yaw_if_missing", yaw_if_missing, ndim=0))


def over_capacity(message: str, policy: str) -> None:
    """Act on a trajectory that exceeds a device limit: raise, warn or ignore."""
    if policy not in CAPACITY_POLICIES:
        raise InvalidInputError(
            f"`capacity` must be one of {CAPACITY_POLICIES}; got {describe(policy)}"
        )
    if policy == "raise":
        raise InvalidInputError(message + " (pass capacity='warn' to write it anyway)")
    if policy == "warn":
        warnings.warn(message, UserWarning, stacklevel=3)
    else:
        logger.warning("%s (capacity='ignore')", message)


def yaml_number(value: float) -> str:
    """Repr-exact text of a float that YAML 1.1 readers (PyYAML) also read as a float.

    PyYAML reads ``1e-05`` as a string; ``1.0e-05`` is a float everywhere.
    """
    text = repr(float(value))
    if "e" in text and "." not in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def as_number(value: object, where: str) -> float:
    """A finite float from a parsed YAML/JSON value (numbers or numeric strings)."""
    if isinstance(value, bool):
        raise InvalidInputError(f"{where}: expected a number, got {describe(value)}")
    if isinstance(value, int | float | np.integer | np.floating):
        try:
            out = float(value)
        except OverflowError as exc:  # an int beyond float64
            raise InvalidInputError(
                f"{where}: expected a finite number, got {describe(value)}"
            ) from exc
    elif isinstance(value, str):
        try:
            out = float(value)
        except ValueError as exc:
            raise InvalidInputError(f"{where}: expected a number, got {describe(value)}") from exc
    else:
        raise InvalidInputError(f"{where}: expected a number, got {describe(value)}")
    if not np.isfinite(out):
        raise InvalidInputError(f"{where}: expected a finite number, got {describe(value)}")
    return out


def number_list(value: object, where: str, length: int | None = None) -> list[float]:
    """A list of finite floats from a parsed YAML/JSON sequence."""
    if not isinstance(value, list | tuple):
        raise InvalidInputError(f"{where}: expected a list of numbers, got {describe(value)}")
    if length is not None and len(value) != length:
        raise InvalidInputError(f"{where}: expected {length} numbers, got {len(value)}")
    return [as_number(v, f"{where}[{i}]") for i, v in enumerate(value)]
