"""Checking per-axis controller gains: the one rule both built-in controllers share."""

from __future__ import annotations

import math

import numpy as np

from .._checks import as_float_array
from ..errors import InvalidInputError


def axis_gains(name: str, value) -> tuple[float, float, float]:
    """A gain given as a scalar or per axis, as a tuple of three non-negative floats.

    Parameters
    ----------
    name : str
        The argument's name, for the error message.
    value : float or array_like, shape (3,)
        The gain: one value for all three axes, or one per axis.

    Returns
    -------
    tuple of 3 float
        The gain per axis.

    Raises
    ------
    InvalidInputError
        If ``value`` is not finite, not a scalar or shape (3,), or negative.
    """
    fast = _plain(value)
    if fast is not None:
        return fast
    arr = as_float_array(name, value, ndim=(0, 1))
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise InvalidInputError(f"`{name}` must be a scalar or have shape (3,); got {arr.shape}")
    if np.any(arr < 0):
        raise InvalidInputError(f"`{name}` must be non-negative; got {arr.tolist()}")
    return tuple(arr.tolist())


def _plain(value) -> tuple[float, float, float] | None:
    """``value`` per axis when it is a float or a tuple of three floats, finite and >= 0
    (the common case, e.g. the defaults, checked without NumPy); else None (the full check
    decides)."""
    if type(value) is float:
        value = (value, value, value)
    elif type(value) is not tuple or len(value) != 3:
        return None
    if all(type(v) is float and math.isfinite(v) and v >= 0.0 for v in value):
        return value
    return None
