"""The exception hierarchy of quadtraj.

Every error raised on purpose by the library derives from :class:`QuadtrajError`
and also from the builtin exception a Python user would expect, so that
``except ValueError`` keeps working around quadtraj calls.
"""

from __future__ import annotations

__all__ = [
    "InfeasibleError",
    "InvalidInputError",
    "NumericalError",
    "QuadtrajError",
]


class QuadtrajError(Exception):
    """Base class of every error raised on purpose by quadtraj."""


class InvalidInputError(QuadtrajError, ValueError):
    """An argument has the wrong type, shape or value.

    The message names the argument and the offending value.
    """


class InfeasibleError(QuadtrajError, RuntimeError):
    """The problem is well formed but has no solution (bounds that cannot be met, ...)."""


class NumericalError(QuadtrajError, ArithmeticError):
    """A solve finished but its result failed the accuracy check (residuals too large)."""
