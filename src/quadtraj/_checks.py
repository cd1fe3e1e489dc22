"""Input validation shared by the public functions.

Every check raises :class:`~quadtraj.errors.InvalidInputError` with a message that
names the argument and the offending value, in the style of scipy, on one line.

Arrays are read strictly (:func:`as_float_array`): real numbers only. Complex values
(numpy would drop the imaginary part), booleans (numpy would read them as 0 and 1),
masked arrays (numpy would use the hidden data), text and ``None`` are refused.
Counts the user controls (samples, steps) are bounded by :func:`require_count`.
"""

from __future__ import annotations

import warnings

import numpy as np

from .errors import InvalidInputError, NumericalError

#: Most numbers one array argument may hold (a (1e7,) array is 80 MB of float64).
MAX_ARRAY_SIZE = 10_000_000

_REFUSED_KINDS = {
    "b": "booleans",
    "c": "complex numbers",
    "U": "text",
    "S": "bytes",
    "M": "dates",
    "m": "time deltas",
    "V": "records",
}


def describe(value: object, limit: int = 80) -> str:
    """A short one-line text of ``value`` for error messages.

    numpy scalars print as plain Python numbers (``0.002``, not ``np.float64(0.002)``),
    arrays on one line with their shape when long, and long texts are cut.
    """
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, list | tuple):  # numpy scalars inside, too
        value = _plain_items(value, depth=0)
    if isinstance(value, np.ndarray):
        if value.size > 8:
            return f"array of shape {value.shape}"
        text = repr(value.tolist())
    else:
        try:
            text = repr(value)
        except Exception:  # a broken __repr__ must not hide the real error
            text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _plain_items(value, depth: int):
    """Lists and tuples of up to 8 items, 3 levels deep, with numpy scalars as numbers."""
    if isinstance(value, np.generic):
        return value.item()
    if not isinstance(value, list | tuple) or depth >= 3 or len(value) > 8:
        return value
    return type(value)(_plain_items(v, depth + 1) for v in value)


def _element_problem(value: object, depth: int = 0) -> str | None:
    """What is wrong with an element of a nested list, or None.

    The list is flattened by numpy into an object array and the element types are
    collected in C (``set(map(type, ...))``), so a 10^5-row list costs milliseconds.
    """
    if isinstance(value, bool | np.bool_):
        return "booleans"
    try:
        flat = np.asarray(value, dtype=object).ravel()
    except (ValueError, TypeError):
        return None  # not an array at all: the float conversion reports it
    for kind in set(map(type, flat)):
        if issubclass(kind, bool | np.bool_):
            return "booleans"
        if issubclass(kind, complex | np.complexfloating):
            return "complex numbers"
        if issubclass(kind, str | bytes):
            return "text"
        if issubclass(kind, np.ma.MaskedArray | np.ma.core.MaskedConstant):
            return "masked arrays"
        if issubclass(kind, list | tuple | np.ndarray) and depth < 32:  # ragged rows
            for item in flat:
                if isinstance(item, list | tuple | np.ndarray):
                    problem = (
                        _REFUSED_KINDS.get(item.dtype.kind)
                        if isinstance(item, np.ndarray)
                        else _element_problem(item, depth + 1)
                    )
                    if problem is not None:
                        return problem
    return None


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

    ``shape`` entries set to ``None`` match any length. Complex, boolean, masked and
    text values are refused (see the module notes), as are more than
    :data:`MAX_ARRAY_SIZE` numbers.
    """
    if isinstance(value, np.ma.MaskedArray):
        raise InvalidInputError(
            f"`{name}` must be a plain array of real numbers; got a masked array "
            "(fill or drop the masked entries first)"
        )
    if value is None:  # np.asarray(None, dtype=float) is nan, not an error
        raise InvalidInputError(f"`{name}` must be an array of numbers; got None")
    if isinstance(value, np.ndarray | np.generic):
        problem = _REFUSED_KINDS.get(value.dtype.kind)
    else:
        problem = _element_problem(value) if isinstance(value, list | tuple | bool) else None
    if problem is None and isinstance(value, complex | str | bytes):
        problem = "complex numbers" if isinstance(value, complex) else "text"
    if problem == "text":
        raise InvalidInputError(f"`{name}` must be an array of numbers; got {describe(value)}")
    if problem is not None:
        raise InvalidInputError(
            f"`{name}` must hold real numbers; got {problem}: {describe(value)}"
        )
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidInputError(
            f"`{name}` must be an array of numbers; got {describe(value)}"
        ) from exc
    if arr.size > MAX_ARRAY_SIZE:
        raise InvalidInputError(
            f"`{name}` holds {arr.size} numbers; at most {MAX_ARRAY_SIZE} are supported"
        )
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
    """Raise unless the 1-D array ``arr`` is strictly increasing with finite steps."""
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(arr)
    if not np.isfinite(steps).all():
        i = int(np.argmax(~np.isfinite(steps)))
        raise InvalidInputError(
            f"`{name}`: the step from {name}[{i}]={float(arr[i])!r} to "
            f"{name}[{i + 1}]={float(arr[i + 1])!r} overflows float64"
        )
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise InvalidInputError(
            f"`{name}` must be strictly increasing; "
            f"{name}[{i + 1}]={float(arr[i + 1])!r} <= {name}[{i}]={float(arr[i])!r}"
        )


def as_float(name: str, value: object) -> float:
    """Return ``value`` as a finite Python float (strictly, as :func:`as_float_array`)."""
    if isinstance(value, np.ndarray | list | tuple):
        raise InvalidInputError(f"`{name}` must be a number; got {describe(value)}")
    return float(as_float_array(name, value, ndim=0))


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as a float if it is a finite number > 0, else raise."""
    if (
        isinstance(value, np.ndarray | list | tuple | str | bool | np.bool_ | complex)
        or value is None
    ):
        raise InvalidInputError(f"`{name}` must be a positive number; got {describe(value)}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInputError(
            f"`{name}` must be a positive number; got {describe(value)}"
        ) from None
    if not (np.isfinite(v) and v > 0):
        raise InvalidInputError(f"`{name}` must be a positive finite number; got {describe(value)}")
    return v


def require_nonnegative(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and >= 0, else raise."""
    v = as_float(name, value)
    if v < 0:
        raise InvalidInputError(f"`{name}` must be >= 0; got {describe(value)}")
    return v + 0.0  # -0.0 as 0.0 (numpy's samplers refuse a negative zero scale)


def require_positive_int(name: str, value: object, limit: int | None = None) -> int:
    """Return ``value`` as an int if it is an integer (not a bool) >= 1, else raise.

    With ``limit``, values above it are refused too (see :func:`require_count`).
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or value < 1:
        raise InvalidInputError(f"`{name}` must be a positive integer; got {describe(value)}")
    if limit is not None:
        require_count(name, int(value), limit)
    return int(value)


def require_count(name: str, count: float, limit: int, what: str = "samples") -> int:
    """Return ``count`` as an int if it is at most ``limit``, else raise saying both.

    ``count`` may be a float (a product of a rate and a duration, say); an infinite
    or NaN count is refused like a too large one.
    """
    if not count <= limit:  # also catches NaN
        asked = f"{count:.4g}" if isinstance(count, float) else str(count)
        raise InvalidInputError(f"`{name}` asks for {asked} {what}; at most {limit} are supported")
    return int(count)


def scaled_norm(v: np.ndarray, axis: int = -1, keepdims: bool = False) -> np.ndarray:
    """Euclidean norm along ``axis`` without overflow or underflow of the squares.

    Each vector is divided by its largest absolute entry first, so ``[1e300, 1e300]``
    has norm ``1.414e300`` (``np.linalg.norm`` gives inf) and ``[1e-300, 0]`` has
    ``1e-300`` (not 0). A zero vector has norm 0.
    """
    a = np.abs(np.asarray(v, dtype=float))
    m = a.max(axis=axis, keepdims=True)
    safe = np.where(m > 0, m, 1.0)
    with np.errstate(over="ignore"):  # a norm beyond 1.8e308 is inf, checked by callers
        out = safe * np.sqrt(np.sum((a / safe) ** 2, axis=axis, keepdims=True))
    out = np.where(m > 0, out, 0.0)
    return out if keepdims else np.squeeze(out, axis=axis)


def unit_vector(name: str, value: object, length: int | None = None) -> np.ndarray:
    """``value`` divided by its (scaled) norm, or raise naming ``name`` if it is zero."""
    v = as_float_array(name, value, shape=None if length is None else (length,), ndim=1)
    largest = float(np.abs(v).max()) if v.size else 0.0
    if not largest > 0:
        raise InvalidInputError(f"`{name}` must be a non-zero vector; got {describe(v)}")
    w = v / largest  # largest component 1: its norm neither overflows nor rounds away,
    return w / float(np.linalg.norm(w))  # even for subnormal inputs


def readonly(arr: np.ndarray) -> np.ndarray:
    """Mark ``arr`` read-only (for arrays held by frozen records) and return it."""
    arr.flags.writeable = False
    return arr


# ---------------------------------------------------------------------- value type
class NotRepresentableError(NumericalError):
    """A computed trajectory is not representable in float64 (raised by ``_trusted``)."""


def require_finite_values(arr: np.ndarray, what: str) -> np.ndarray:
    """Return ``arr`` if finite, else NumericalError saying ``what`` overflows."""
    if not np.isfinite(arr).all():
        raise NumericalError(f"{what} overflow float64 (the trajectory's values are too large)")
    return arr


def require_representable_breaks(breaks: np.ndarray, where: str) -> None:
    """Raise InvalidInputError unless computed breaks are finite and strictly increasing."""
    if not np.isfinite(breaks).all():
        raise InvalidInputError(f"{where}: the breaks overflow float64")
    steps = np.diff(breaks)
    if not steps.min() > 0:
        i = int(np.argmax(~(steps > 0)))
        raise InvalidInputError(
            f"{where}: segment {i} collapses to zero length in float64 "
            f"(breaks {float(breaks[i])!r} and {float(breaks[i + 1])!r})"
        )


def check_piecewise_invariants(breaks: np.ndarray, coefficients: np.ndarray) -> None:
    """The cheap invariant check of ``PiecewisePolynomial._trusted`` (one pass, no copy)."""
    ok = (
        isinstance(breaks, np.ndarray)
        and isinstance(coefficients, np.ndarray)
        and breaks.dtype == np.float64
        and coefficients.dtype == np.float64
        and breaks.ndim == 1
        and coefficients.ndim == 3
        and breaks.size >= 2
        and coefficients.shape[0] == breaks.size - 1
        and coefficients.shape[1] >= 1
        and coefficients.shape[2] >= 1
    )
    if not ok:
        raise NotRepresentableError(
            "internal: a trajectory was built from arrays of the wrong shape or type "
            f"(breaks {getattr(breaks, 'shape', None)}, coefficients "
            f"{getattr(coefficients, 'shape', None)})"
        )
    if not (np.isfinite(breaks).all() and (np.diff(breaks) > 0).all()):
        raise NotRepresentableError("a computed trajectory's breaks are not finite and increasing")
    if not np.isfinite(coefficients).all():
        i, j, d = (int(v) for v in np.argwhere(~np.isfinite(coefficients))[0])
        raise NotRepresentableError(
            f"a computed trajectory's coefficients overflow float64 "
            f"(segment {i}, power {j}, axis {d}: {float(coefficients[i, j, d])!r})"
        )


def renamed_keyword(where: str, old: str, new: str, old_value, new_value, new_default=None):
    """The value of a keyword argument renamed from ``old`` to ``new``.

    Parameters
    ----------
    where : str
        The function, for the messages (``"dump_mission"``).
    old, new : str
        The deprecated and the current keyword.
    old_value : object
        What was passed as ``old``; ``None`` when it was not passed.
    new_value : object
        What was passed as ``new``.
    new_default : object, optional
        ``new``'s default: passing both keywords is an error unless ``new`` kept it.

    Returns
    -------
    object
        ``new_value``, or ``old_value`` (with a :class:`DeprecationWarning`) when the
        old keyword was passed.
    """
    if old_value is None:
        return new_value
    if new_value is not new_default and new_value != new_default:
        raise InvalidInputError(
            f"{where}: got both `{new}` and `{old}` (its deprecated name); pass `{new}` only"
        )
    warnings.warn(
        f"{where}: the keyword `{old}` is deprecated; pass `{new}`",
        DeprecationWarning,
        stacklevel=3,
    )
    return old_value
