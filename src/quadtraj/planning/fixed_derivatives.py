"""The fixed derivatives of a minimum-derivative problem, read from its arguments.

``start`` and ``end`` ("rest", "free" or ``{order: value}``) and the interior
``derivatives`` (``{node: {order: value}}``) become the mask of fixed derivatives, shape
(n, r-1), and their values, shape (B, n, r-1, D) or (1, n, r-1, D) when every problem of
a batch has the same (zero, unless given), each named in its error when malformed.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .._checks import as_float_array, describe
from ..errors import InvalidInputError

__all__: list[str] = []  # used by MinimumDerivativeProblem only


def interior_constraints(derivatives, n: int) -> list[tuple[int, object, str]]:
    """``derivatives`` as (node index, spec, label) entries, interior nodes only."""
    if derivatives is None:
        return []
    if not isinstance(derivatives, Mapping):
        raise InvalidInputError(
            "`derivatives` must be a mapping {node: {order: value}}; got "
            f"{type(derivatives).__name__}"
        )
    out = []
    for node, spec in derivatives.items():
        if isinstance(node, bool) or not isinstance(node, int | np.integer):
            raise InvalidInputError(
                f"`derivatives` keys must be node indices; got {describe(node)}"
            )
        if not -n <= node < n:
            raise InvalidInputError(
                f"`derivatives[{node}]`: node index out of range for {n} waypoints"
            )
        idx = int(node) % n
        if idx in (0, n - 1):
            raise InvalidInputError(
                f"`derivatives[{node}]` is an end node; give its constraints in "
                f"`{'start' if idx == 0 else 'end'}`"
            )
        out.append((idx, spec, f"derivatives[{node}]"))
    return out


class FixedDerivatives:
    """The fixed-derivative mask (n, r-1) and values (B, n, r-1, D), filled node by node."""

    def __init__(self, r: int, B: int, n: int, D: int, batched: bool) -> None:
        self.r, self.B, self.D, self.batched = r, B, D, batched
        self.fixed = np.zeros((n, r - 1), dtype=bool)
        # one row of zeros for all problems until a value is given
        self.values = np.zeros((1, n, r - 1, D))
        self.given: dict[int, str] = {}

    def apply(self, node: int, spec, label: str, default_fixed: bool) -> None:
        """Constrain ``node`` by ``spec`` ("rest", "free" or ``{k: value}``)."""
        if node in self.given:
            raise InvalidInputError(
                f"`{label}` constrains node {node}, which `{self.given[node]}` already constrains"
            )
        self.given[node] = label
        self.fixed[node, :] = default_fixed
        if isinstance(spec, str):
            if spec not in ("rest", "free"):
                raise InvalidInputError(
                    f"`{label}` must be 'rest', 'free' or a mapping; got {describe(spec)}"
                )
            self.fixed[node, :] = spec == "rest"
            return
        if not isinstance(spec, Mapping):
            raise InvalidInputError(
                f"`{label}` must be 'rest', 'free' or a mapping {{order: value}}; got {describe(spec)}"
            )
        for k, val in spec.items():
            self._check_order(k, label)
            self._set(node, k, val, label)

    def _check_order(self, k, label: str) -> None:
        r, m = self.r, self.r - 1
        if isinstance(k, bool) or not isinstance(k, int | np.integer):
            raise InvalidInputError(f"`{label}` keys must be derivative orders; got {describe(k)}")
        if k == 0:
            raise InvalidInputError(
                f"`{label}[0]`: the position at a node is its waypoint; change `waypoints`"
            )
        if m == 0:
            raise InvalidInputError(
                f"`{label}[{k}]`: order 1 is piecewise linear and fixes no derivative at a node"
            )
        if not 1 <= k <= m:
            raise InvalidInputError(
                f"`{label}[{k}]`: with order r={r} only derivatives 1..{m} can be fixed at "
                f"a node (derivatives {r}..{2 * r - 2} are set by optimality); got order {k}"
            )

    def _set(self, node: int, k: int, val, label: str) -> None:
        if isinstance(val, str):
            if val != "free":
                raise InvalidInputError(
                    f"`{label}[{k}]` must be a value or 'free'; got {describe(val)}"
                )
            self.fixed[node, k - 1] = False
            return
        B, D = self.B, self.D
        v = as_float_array(f"{label}[{k}]", val, ndim=(1, 2))
        if v.shape[-1] != D or (v.ndim == 2 and v.shape[0] != B):
            want = f"({D},)" + (f" or ({B}, {D})" if self.batched else "")
            raise InvalidInputError(f"`{label}[{k}]` must have shape {want}; got {v.shape}")
        self.fixed[node, k - 1] = True
        if v.ndim == 2 and self.values.shape[0] != B:  # per-problem values
            self.values = np.repeat(self.values, B, axis=0)
        self.values[:, node, k - 1, :] = v
