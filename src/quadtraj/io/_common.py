"""Helpers shared by the trajectory file formats (private)."""

from __future__ import annotations

import logging
import re
import warnings
from pathlib import Path

import numpy as np
import yaml

from .._checks import as_float_array
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial

__all__ = [
    "CAPACITY_POLICIES",
    "as_number",
    "check_trajectory",
    "constant_yaw",
    "exact_number",
    "flight_axes",
    "load_yaml",
    "number_list",
    "over_capacity",
    "read_bytes",
    "read_text",
    "yaml_number",
]

logger = logging.getLogger(__name__)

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
        raise InvalidInputError(f"`capacity` must be one of {CAPACITY_POLICIES}; got {policy!r}")
    if policy == "raise":
        raise InvalidInputError(message + " (pass capacity='warn' to write it anyway)")
    if policy == "warn":
        warnings.warn(message, UserWarning, stacklevel=3)
    else:
        logger.warning("%s (capacity='ignore')", message)


def read_bytes(path, what: str) -> bytes:
    """Read a file's bytes, turning a missing file into InvalidInputError."""
    p = Path(path)
    try:
        return p.read_bytes()
    except FileNotFoundError as exc:
        raise InvalidInputError(f"{what} file not found: {str(p)!r}") from exc


def read_text(path, what: str) -> str:
    """Read a UTF-8 text file, turning a missing or undecodable file into InvalidInputError."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise InvalidInputError(f"{what} file not found: {str(p)!r}") from exc
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"{what} file {str(p)!r} is not UTF-8 text: {exc}") from exc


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
        raise InvalidInputError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, int | float | np.integer | np.floating):
        out = float(value)
    elif isinstance(value, str):
        try:
            out = float(value)
        except ValueError as exc:
            raise InvalidInputError(f"{where}: expected a number, got {value!r}") from exc
    else:
        raise InvalidInputError(f"{where}: expected a number, got {value!r}")
    if not np.isfinite(out):
        raise InvalidInputError(f"{where}: expected a finite number, got {value!r}")
    return out


def number_list(value: object, where: str, length: int | None = None) -> list[float]:
    """A list of finite floats from a parsed YAML/JSON sequence."""
    if not isinstance(value, list | tuple):
        raise InvalidInputError(f"{where}: expected a list of numbers, got {value!r}")
    if length is not None and len(value) != length:
        raise InvalidInputError(f"{where}: expected {length} numbers, got {len(value)}")
    return [as_number(v, f"{where}[{i}]") for i, v in enumerate(value)]


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads ``1e-5`` as a float, as YAML 1.2 does."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def load_yaml(text: str):
    """Parse YAML text safely; numbers like ``1e-5`` are floats (PyYAML alone reads text)."""
    return yaml.load(text, Loader=_Loader)
