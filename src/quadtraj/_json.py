"""Strict JSON: plain Python values with non-finite floats as ``null`` (private).

Python's :func:`json.dumps` writes ``NaN`` and ``Infinity`` by default, which strict
parsers (JavaScript's ``JSON.parse``, ``jq``, Go, Rust) reject. Every JSON document
quadtraj writes for its own results goes through :func:`plain` and is dumped with
``allow_nan=False``, so a missing or undefined number reads as ``null``.
"""

from __future__ import annotations

import json
import math

import numpy as np


def plain(value):
    """``value`` with numpy types as Python ones and non-finite floats as ``None``.

    Mappings become dicts with string keys; lists, tuples and arrays become lists.
    """
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps_strict(value, **kwargs) -> str:
    """JSON text of :func:`plain` ``(value)``; never ``NaN`` or ``Infinity``."""
    return json.dumps(plain(value), allow_nan=False, **kwargs)
