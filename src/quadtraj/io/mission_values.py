"""The checks of a mission's plain values (numbers, vectors, names), with key paths.

:class:`ValueParser` holds the primitives the section parsers of
:mod:`quadtraj.io.mission_parse` are built from: each raises the given error class with
``"<source>: <key path>: <what is wrong>"``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .._checks import describe

__all__: list[str] = []


def join_path(path: str, key) -> str:
    """The key path ``path[key]`` (an index) or ``path.key`` (a key; ``key`` alone at the top)."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


class ValueParser:
    """Checks plain values, naming ``source`` and the key path on failure.

    Parameters
    ----------
    source : str
        What the values come from (a file name, a command-line flag), first in every
        message.
    error : type
        The exception class raised, called with the one-line message.
    """

    def __init__(self, source: str, error: type[Exception]) -> None:
        self.source = source
        self.error = error

    def fail(self, path: str, message: str):
        raise self.error(
            f"{self.source}: {path}: {message}" if path else f"{self.source}: {message}"
        )

    # ------------------------------------------------------------ primitives
    def mapping(self, value, path, *, required=(), allowed=None) -> dict:
        if not isinstance(value, Mapping):
            self.fail(path, f"expected a mapping, got {type(value).__name__}: {describe(value)}")
        keys = [str(k) for k in value]
        if allowed is not None:
            unknown = [k for k in keys if k not in allowed]
            if unknown:
                self.fail(
                    join_path(path, unknown[0]),
                    f"unknown key; expected one of {', '.join(allowed)}",
                )
        for k in required:
            if k not in keys:
                self.fail(join_path(path, k), "missing")
        return {str(k): v for k, v in value.items()}

    def number(self, value, path, *, positive=False, nonnegative=False) -> float:
        if isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(path, f"expected a number, got {describe(value)}")
        v = float(value)
        if not np.isfinite(v):
            self.fail(path, f"expected a finite number, got {describe(value)}")
        if positive and v <= 0:
            self.fail(path, f"expected a positive number, got {describe(value)}")
        if nonnegative and v < 0:
            self.fail(path, f"expected a number >= 0, got {describe(value)}")
        return v

    def vector(self, value, path, length=None, *, what="numbers") -> tuple[float, ...]:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, list | tuple):
            self.fail(path, f"expected a list of {what}, got {describe(value)}")
        if length is not None and len(value) != length:
            self.fail(path, f"expected {length} {what}, got {len(value)}")
        return tuple(self.number(v, join_path(path, i)) for i, v in enumerate(value))

    def integer(self, value, path, *, low=None, high=None) -> int:
        if isinstance(value, str) and value.strip().lstrip("-").isdigit():
            value = int(value)  # JSON keys are strings
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, f"expected an integer, got {describe(value)}")
        if (low is not None and value < low) or (high is not None and value > high):
            self.fail(path, f"expected an integer in [{low}, {high}], got {value}")
        return value

    def text(self, value, path) -> str | None:
        if value is not None and not isinstance(value, str):
            self.fail(path, f"expected text, got {describe(value)}")
        return value

    def choice(self, value, path, options) -> str:
        if value not in options:
            self.fail(path, f"expected one of {', '.join(options)}, got {describe(value)}")
        return value

    def _nested_numbers(self, value, path):
        if isinstance(value, list | tuple):
            return tuple(self._nested_numbers(v, join_path(path, i)) for i, v in enumerate(value))
        return self.number(value, path)

    def named_values(self, value, path, *, allow_text=False) -> dict:
        """A mapping of identifier -> number or (nested) list of numbers."""
        out = {}
        for key, v in self.mapping(value, path).items():
            where = join_path(path, key)
            if not key.isidentifier():
                self.fail(where, "expected a name made of letters, digits and _")
            if allow_text and isinstance(v, bool | str):
                out[key] = v
            else:
                out[key] = self._nested_numbers(v, where)
        return out
