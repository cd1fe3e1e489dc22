"""The solve of the minimum-derivative problem, in the compiled core.

Method
------
Two formulations of the same optimality conditions, in C++
(``cpp/include/quadtraj/min_derivative.hpp``):

- **The node system.** The unknowns are the free derivatives ``1 .. r-1`` at the nodes,
  each segment fixed by its Hermite data; the optimum solves a symmetric positive definite
  block-tridiagonal system with ``(r-1) x (r-1)`` blocks, the same matrix for every axis
  (and for every problem of a batch that shares the node times), scaled by the shorter
  segment at each node and factored by block LDL^T. Few operations, but its condition
  grows with the order and with the ratio of adjacent durations (the polynomials of
  degree < r that vanish at both ends of a segment cost nothing, so only the neighbours
  hold those directions).
- **The continuity system.** Each segment ``p`` is written in its normalised time
  ``s = tau / T_p`` with coefficients ``a_p0 .. a_p,2r-1``; the conditions are the
  waypoints at both ends of every segment, continuity of derivatives ``1 .. 2r-2`` at
  interior nodes (a fixed derivative ``k`` there gives its value on both sides instead,
  and derivative ``2r-1-k`` may jump) and, at an end, each derivative ``k = 1 .. r-1``
  given, or free with the natural condition ``x^(2r-1-k) = 0``. Rows of derivative ``k``
  are scaled by ``h**k``, ``h`` the shorter segment. Ordered by segment the system is banded
  (``r`` entries left of the diagonal, ``r - 1`` right of it), solved by a streaming
  banded LU with partial pivoting for all axes at once and refined (residuals in double,
  corrections with the same factors, at most three passes). Accurate at every order and
  ratio, about four times the work.

The node system takes ``r = 2 .. 4`` while every adjacent-duration ratio is below the one
where its error, measured against a 50-digit reference, stays at the continuity system's
level (``r = 2``: any; ``3``: 20; ``4``: 3; ``tests/planning/test_planning_formulations.py``), and
its result is kept when its residual is below 1e-10; every other problem goes to the
continuity system. Both are O(M) in time and memory, with no dense M x M anywhere; a batch
is split over threads with the GIL released, each thread reusing one workspace.

:func:`~quadtraj.plan` sends its common form (float64 arrays, rest or free ends, no
interior constraints) to one compiled call that validates as the problem type does and
solves; it declines anything else, which then goes through
:class:`~quadtraj.planning.problem.MinimumDerivativeProblem` and :func:`solve` with the same
numbers (``tests/planning/test_plan_fast_path.py``).

Measured against a 100-digit reference (``tests/planning/test_planning_accuracy.py``), the relative
error of the normalised coefficients stays below 1e-12 for adjacent-duration ratios up to
the limits of :data:`~quadtraj.planning.problem.MAX_DURATION_RATIO`, beyond which the
problem is refused.

The residual returned and checked estimates the relative error: for the node system, the
largest relative violation of the optimality conditions evaluated from the returned
coefficients (the jumps of derivatives ``r .. 2r-2`` at the nodes, in each node's time
scale); for the continuity system, the relative size of its last refinement correction.
Above ``RESIDUAL_TOLERANCE`` it raises :class:`~quadtraj.errors.NumericalError`, and so do
non-finite coefficients or costs.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from .._checks import readonly
from ..errors import InvalidInputError, NumericalError
from ..polynomial import PiecewisePolynomial
from .problem import MinimumDerivativeProblem
from .result import BatchPlanResult, PlanResult, scale_error

__all__ = ["solve"]

#: Largest accepted relative residual of the computed trajectory (see the module notes).
RESIDUAL_TOLERANCE = 1e-9

#: Batches of at least this many problems are split over two threads (measured: 10^4 paper
#: problems 140-189 ms on one thread, 91-93 ms on two; the threshold itself is a guess).
_THREADED_BATCH = 256


def solve(problem: MinimumDerivativeProblem) -> PlanResult | BatchPlanResult:
    """Solve a :class:`MinimumDerivativeProblem` exactly.

    Parameters
    ----------
    problem : MinimumDerivativeProblem
        A validated problem, single or batched.

    Returns
    -------
    PlanResult or BatchPlanResult
        A :class:`PlanResult` for a single problem and a :class:`BatchPlanResult` for a
        batch.

    Raises
    ------
    NumericalError
        When the computed trajectory fails its residual check or is not finite.
    """
    if not isinstance(problem, MinimumDerivativeProblem):
        raise InvalidInputError(
            f"`problem` must be a MinimumDerivativeProblem; got {type(problem).__name__}"
        )
    data = problem.solver_arrays()
    B = data.waypoints.shape[0]
    threads = 2 if B >= _THREADED_BATCH else 1
    coef, cost_axes, cost, residual, nodes = _core.solve_min_derivative(
        problem.order, data.times, data.waypoints, data.fixed, data.values, threads
    )
    _check(problem, coef, cost_axes, residual, nodes, data.times)
    if problem.batched:
        return BatchPlanResult(
            order=problem.order,
            breaks=problem.times,
            coefficients=readonly(coef),
            cost_per_axis=readonly(cost_axes),
            residual=readonly(residual),
            node_derivatives=readonly(nodes),
        )
    trajectory = PiecewisePolynomial.construct_fast(
        readonly(data.times[0].copy()), readonly(coef[0]), verify=True
    )
    return PlanResult(
        trajectory=trajectory,
        order=problem.order,
        cost=float(cost[0]),
        cost_per_axis=readonly(cost_axes[0]),
        residual=float(residual[0]),
        node_derivatives=readonly(nodes[0]),
    )


def _check(problem, coef, cost_axes, residual, nodes, times) -> None:
    """Raise NumericalError unless every output is finite and the residual is small."""
    for what, value in (
        ("coefficients", coef),
        ("per-axis cost", cost_axes),
        ("node derivatives", nodes),
    ):
        if not _all_finite(value):
            raise scale_error(times, problem.solver_arrays().waypoints, what)
    worst = float(residual.max())
    if not worst <= RESIDUAL_TOLERANCE:
        dur = np.diff(times, axis=-1)
        raise NumericalError(
            f"the minimum-derivative solve lost accuracy: relative residual {worst:.3g} > "
            f"{RESIDUAL_TOLERANCE:g} (order {problem.order}, {problem.num_segments} segments, "
            f"durations {float(dur.min()):.3g}..{float(dur.max()):.3g} s)"
        )


def _all_finite(value: np.ndarray) -> bool:
    """Whether every entry is finite: one summing pass (a NaN or an infinity makes the
    sum non-finite), the entry-wise test only when the sum is not finite (finite entries
    near the float64 limit can overflow the sum)."""
    with np.errstate(over="ignore", invalid="ignore"):
        if np.isfinite(np.add.reduce(value, axis=None)):
            return True
    return bool(np.isfinite(value).all())
