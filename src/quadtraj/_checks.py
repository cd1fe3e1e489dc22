"""Input validation shared by the public functions.

Every check raises :class:`~quadtraj.errors.InvalidInputError` with a message that
names the argument and the offending value, in the style of scipy.
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidInputError

__all__ = [
    "as_float_array",
    "readonly",
    "require_increasing",
    "require_nonnegative",
    "require_positive",
    "require_positive_int",
]


def _index_text(name: str, index: tuple[int, ...]) -> str:
    if not index:
        return name
    return f"{name}[{', '.join(str(int(i)) for i in index)}]"


def as_float_array(
    name: str,
    value: object,
    *,
    ndim: int | tuple[int, ...] | None = None,
    shape: tuple[int | None, ...] | None = None,
) -> np.ndarray:
    """Return ``value`` as a finite float64 array, or raise naming ``name``.

    ``shape`` entries set to ``None`` match any length.
    """
    try:
        if value is None:  # np.asarray(None, dtype=float) is nan, not an error
            raise TypeError("None")
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"`{name}` must be an array of numbers; got {value!r}") from exc
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if arr.ndim not in allowed:
            raise InvalidInputError(
                f"`{name}` must have {' or '.join(map(str, allowed))} dimension(s); "
                f"got shape {arr.shape}"
            )
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            want is None or want == got for want, got in zip(shape, arr.shape, strict=True)
        )
        if not ok:
            parts = ["*" if s is None else str(s) for s in shape]
            want_text = f"({parts[0]},)" if len(parts) == 1 else "(" + ", ".join(parts) + ")"
            raise InvalidInputError(f"`{name}` must have shape {want_text}; got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = tuple(np.argwhere(~np.isfinite(arr))[0])
        raise InvalidInputError(
            f"`{name}` must be finite; {_index_text(name, bad)}={float(arr[bad])!r}"
        )
    return arr


def require_increasing(name: str, arr: np.ndarray) -> None:
    """Raise unless the 1-D array ``arr`` is strictly increasing."""
    steps = np.diff(arr)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise InvalidInputError(
            f"`{name}` must be strictly increasing; "
            f"{name}[{i + 1}]={float(arr[i + 1])!r} <= {name}[{i}]={float(arr[i])!r}"
        )


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"`{name}` must be a positive number; got {value!r}") from exc
    if not np.isfinite(v) or v <= 0:
        raise InvalidInputError(f"`{name}` must be a positive finite number; got {value!r}")
    return v


def require_nonnegative(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and >= 0, else raise."""
    v = float(as_float_array(name, value, ndim=0))
    if v < 0:
        raise InvalidInputError(f"`{name}` must be >= 0; got {value!r}")
    return v


def require_positive_int(name: str, value: object) -> int:
    """Return ``value`` as an int if it is an integer (not a bool) >= 1, else raise."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise InvalidInputError(f"`{name}` must be a positive integer; got {value!r}")
    return int(value)


def readonly(arr: np.ndarray) -> np.ndarray:
    """Mark ``arr`` read-only (for arrays held by frozen records) and return it."""
    arr.flags.writeable = False
    return arr
