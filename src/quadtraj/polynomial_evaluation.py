"""Evaluation of :class:`~quadtraj.polynomial.PiecewisePolynomial` at times.

Edge semantics
--------------
* Segment ``i`` covers the half-open interval ``[t_i, t_{i+1})``; the last segment also
  covers its right end ``t_M``. At a break the segment on the right is evaluated.
* Outside ``[t_0, t_M]`` the policy ``outside`` decides, set per object and overridable
  per call: ``"raise"`` (the default) raises :class:`~quadtraj.errors.InvalidInputError`;
  ``"hold"`` holds the end state (position at ``t_0`` before, at ``t_M`` after, every
  derivative zero), as the Crazyflie firmware does when a trajectory finishes;
  ``"extrapolate"`` continues the first and last polynomials. Nothing is clipped silently.

The loop over the times runs in the compiled core; this module checks the arguments
and turns the core's reports (a time outside the range, a non-finite time, an overflow)
into errors that name the offending value.
"""

from __future__ import annotations

from typing import Literal, cast

import numpy as np

from . import _core
from ._checks import MAX_ARRAY_SIZE, as_float_array, describe
from .errors import InvalidInputError, NumericalError

__all__: list[str] = []  # nothing here is user API (the names stay importable)

OUTSIDE_POLICIES = ("raise", "hold", "extrapolate")
"""The policies for evaluation outside the time range, as a tuple."""

Outside = Literal["raise", "hold", "extrapolate"]
"""The policies for evaluation outside the time range (see the module notes)."""


def check_outside(outside: str) -> Outside:
    """``outside`` if it is one of :data:`OUTSIDE_POLICIES`, else an InvalidInputError."""
    if not isinstance(outside, str) or outside not in OUTSIDE_POLICIES:
        raise InvalidInputError(
            f"`outside` must be one of {OUTSIDE_POLICIES}; got {describe(outside)}"
        )
    return cast(Outside, outside)


def check_derivative(k, name: str = "derivative") -> int:
    """``k`` as an int when a non-negative integer; else an error naming ``name``."""
    if isinstance(k, bool | np.bool_) or not isinstance(k, int | np.integer) or k < 0:
        raise InvalidInputError(f"`{name}` must be a non-negative integer; got {describe(k)}")
    return int(k)


def evaluate(breaks: np.ndarray, coefficients: np.ndarray, t, k: int, policy: str) -> np.ndarray:
    """The ``k``-th derivative at the times ``t`` under the checked ``policy``.

    Parameters
    ----------
    breaks : ndarray, shape (M + 1,)
        C-contiguous float64 break times, seconds.
    coefficients : ndarray, shape (M, degree + 1, D)
        C-contiguous float64 coefficients, ascending powers of local time.
    t : float or array_like
        Times, seconds.
    k : int
        The derivative, checked non-negative.
    policy : {"raise", "hold", "extrapolate"}
        The checked policy outside ``[breaks[0], breaks[-1]]``.

    Returns
    -------
    ndarray, shape ``np.shape(t) + (D,)``
    """
    if type(t) is np.ndarray and t.dtype == np.float64 and t.size <= MAX_ARRAY_SIZE:
        tt = t  # checked in the compiled loop: a NaN or inf shows as a time outside
    else:
        tt = as_float_array("t", t)
    flat = np.ascontiguousarray(tt).reshape(-1)
    # a derivative above the degree is zero, as is the one just above it (the compiled
    # loop takes a C int: 2**31 and beyond would not reach it)
    out, first_outside, first_bad_time, first_nonfinite = _core.evaluate(
        breaks, coefficients, flat, min(k, coefficients.shape[1]), policy == "hold"
    )
    if first_bad_time >= 0:
        as_float_array("t", tt)  # raises, naming the entry
    if first_outside >= 0 and policy == "raise":
        bad = float(flat[first_outside])
        raise InvalidInputError(
            f"`t`={describe(bad)} is outside the trajectory's time range [{describe(float(breaks[0]))}, "
            f"{describe(float(breaks[-1]))}]; pass outside='hold' or 'extrapolate' to evaluate there"
        )
    if first_nonfinite >= 0:
        raise NumericalError(
            f"derivative {k} of the trajectory overflows float64 at t={describe(float(flat[first_nonfinite]))}"
        )
    return out.reshape(*tt.shape, coefficients.shape[2])
