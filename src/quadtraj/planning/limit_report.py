"""The records of a limits check: one :class:`LimitCheck` per limit, in a :class:`LimitsReport`.

:func:`quadtraj.check_limits` (:mod:`quadtraj.planning.limit_check`) fills them for the
exact checks and :mod:`quadtraj.planning.limit_rotors` for the certified per-rotor one.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError

__all__ = ["LimitCheck", "LimitsReport"]


@dataclass(frozen=True)
class LimitCheck:
    """One limit checked over the whole trajectory.

    Attributes
    ----------
    name : str
        One of :data:`quadtraj.planning.limits.LIMIT_NAMES`.
    unit : str
        Unit of ``peak``, ``limit`` and ``margin`` ("" for the boxes, whose value is the
        largest ratio ``|r_d^(k)| / box_d``, limit 1).
    limit : float
        The upper bound.
    peak, peak_time : float
        Largest value over the trajectory and when (s).
    margin : float
        ``limit - peak``; for the thrust the smaller of that and ``trough - lower_limit``.
        Negative when violated.
    violations : ndarray, shape (K, 2)
        Start and end times (s) of the maximal intervals where the bound is violated.
    lower_limit, trough, trough_time : float
        Thrust and rotor thrust only: the lower bound, the smallest value and when; NaN
        otherwise.
    peak_bound : float
        Rotor thrust only (a certified, not exact, check: see
        :mod:`quadtraj.planning.limit_rotors`): an upper bound on the true largest value;
        NaN for the exact checks, whose ``peak`` is the true largest value.
    """

    name: str
    unit: str
    limit: float
    peak: float
    peak_time: float
    margin: float
    violations: np.ndarray
    lower_limit: float = float("nan")
    trough: float = float("nan")
    trough_time: float = float("nan")
    peak_bound: float = float("nan")

    @property
    def ok(self) -> bool:
        """Whether the bound holds for all time."""
        return self.violations.shape[0] == 0


@dataclass(frozen=True)
class LimitsReport:
    """The result of :func:`check_limits`.

    Attributes
    ----------
    checks : mapping of str to LimitCheck
        One per limit given, by name, in :data:`~quadtraj.planning.limits.LIMIT_NAMES`
        order.
    ok : bool
        Every limit holds for all time.
    """

    checks: MappingProxyType
    ok: bool

    def __getitem__(self, name: str) -> LimitCheck:
        try:
            return self.checks[name]
        except KeyError:
            raise InvalidInputError(
                f"no limit named {describe(name)} was checked; checked: {list(self.checks)}"
            ) from None

    @property
    def violated(self) -> tuple[str, ...]:
        """Names of the violated limits."""
        return tuple(n for n, c in self.checks.items() if not c.ok)
