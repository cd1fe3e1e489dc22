"""Checking per-axis controller gains: the one rule both built-in controllers share."""

from __future__ import annotations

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
    arr = as_float_array(name, value, ndim=(0, 1))
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise InvalidInputError(f"`{name}` must be a scalar or have shape (3,); got {arr.shape}")
    if np.any(arr < 0):
        raise InvalidInputError(f"`{name}` must be non-negative; got {arr.tolist()}")
    return tuple(arr.tolist())
