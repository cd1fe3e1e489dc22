"""The numerical core of time allocation: the objective, SLSQP or L-BFGS-B, and a Newton polish.

Stage 1 on short courses (up to ``SQP_MAX_SEGMENTS``) is scipy's SLSQP in log
durations with the exact gradient, the bounds and the total entering natively. On
longer ones it minimises ``E(T) + w sum T`` in logarithmic coordinates ``u = log T`` with
scipy's L-BFGS-B (the cost behaves like ``T**(1-2r)``, so steps in ``u`` are better
scaled; every iterate stays inside the box). A fixed total adds one round of a
bound-constrained augmented Lagrangian on ``sum T / S - 1`` (Nocedal and Wright,
*Numerical Optimization*, 2nd ed., Sec. 17.4).

Stage 2 polishes with projected Newton steps on the segments whose bounds are not
active, the total (when fixed or active) entering as a bordered equality. The Hessian
is approximated by coloured forward differences of the exact gradient (Curtis, Powell
and Reid, 1974): ``2b + 1`` solves give every entry within ``b`` of the diagonal;
the entries of the true, dense Hessian decay fast away from the diagonal. A step is
accepted when it lowers the KKT residual, which the L-BFGS-B line search cannot drive
below about 1e-5 on long courses because it works with function values.

The planner refuses adjacent durations whose ratio exceeds its accuracy limit
(``MAX_DURATION_RATIO``, 1e4 for minimum snap). That limit is not modelled as a
constraint: a trial point beyond it is refused (a large objective makes the line search
step back; the polish halves its step), so a course whose optimum lies beyond the
limit ends "not_converged" near it, with a logged warning, rather than with an error.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, cast

import numpy as np

from .problem import MAX_DURATION_RATIO, MinimumDerivativeProblem, parse_order
from .result import PlanResult
from .sensitivity import duration_gradient
from .solver import solve

__all__ = ["ConvergenceStatus"]

ConvergenceStatus = Literal["converged", "not_converged"]
"""The status of an optimised result: its KKT residual met the tolerance, or not."""

#: Augmented-Lagrangian rounds before the Newton polish takes over a fixed total.
AL_ROUNDS = 1
#: Projected-gradient tolerance of the L-BFGS-B stage (scaled objective, log durations).
COARSE_GTOL = 1e-4


def kkt_residual(
    energy_gradient,
    time_weight: float,
    durations,
    lower,
    upper,
    total: float | None = None,
    total_kind: str = "none",
    *,
    active_tol: float = 1e-9,
) -> tuple[float, float]:
    """Relative KKT residual of a point of the box-and-sum constrained problem.

    With ``g = dE/dT + time_weight`` and the constraints ``lower <= T <= upper`` and
    ``sum T = total`` (``total_kind="equal"``), ``sum T <= total`` ("upper") or none
    ("none"), the KKT conditions read ``g + nu = mu_lower - mu_upper`` with
    ``mu >= 0`` zero off the active bounds (a bound is active within the relative
    tolerance ``active_tol``). The residual is the largest violation, minimised over the
    total's multiplier ``nu`` (free for "equal", ``nu >= 0`` when "upper" is active,
    0 otherwise), divided by ``max |dE/dT| + time_weight``: a dimensionless number, 0
    at an exact KKT point.

    Parameters
    ----------
    energy_gradient : array_like, shape (M,)
        ``dE/dT``, e.g. from :func:`duration_gradient`.
    time_weight : float
        ``K_tau``, units of E per second.
    durations, lower, upper : array_like, shape (M,)
        The point and its bounds, seconds.
    total : float, optional
        The total-duration constraint's value, seconds.
    total_kind : {"none", "equal", "upper"}
        The kind of total-duration constraint.

    Returns
    -------
    residual : float
        The relative residual.
    nu : float
        The minimising multiplier of the total constraint (units of E per second).
    """
    de = np.asarray(energy_gradient, dtype=float)
    g = de + time_weight
    t = np.asarray(durations, dtype=float)
    at_lo = t <= np.asarray(lower) * (1.0 + active_tol)
    at_hi = t >= np.asarray(upper) * (1.0 - active_tol)

    # every violation is one of max(0, -(g_i + nu)) (lower side: free or at a lower
    # bound) and max(0, g_i + nu) (upper side: free or at an upper bound), so the worst
    # is max(0, A - nu, B + nu), minimised exactly at nu = (A - B) / 2
    # a segment with lo == hi is at both bounds and on neither side
    lower_side = ~at_hi
    upper_side = ~at_lo
    a = float((-g[lower_side]).max(initial=-np.inf))
    b = float(g[upper_side].max(initial=-np.inf))

    def violation(nu: float) -> float:
        return max(0.0, a - nu, b + nu)

    scale = float(np.abs(de).max(initial=0.0)) + float(time_weight)
    scale = scale if scale > 0 else 1.0
    active = total_kind == "equal" or (
        total_kind == "upper" and total is not None and t.sum() >= total * (1.0 - active_tol)
    )
    nu = 0.0
    if active and np.isfinite(a) and np.isfinite(b):
        nu = 0.5 * (a - b)
    elif active:  # one side empty: any nu far enough removes its violations
        nu = a if np.isfinite(a) else (-b if np.isfinite(b) else 0.0)
    if total_kind == "upper":
        nu = max(nu, 0.0)
    return violation(nu) / scale, nu


def duration_ratio_limit(order: int) -> float:
    """The planner's largest accepted ratio of adjacent durations for order ``r``."""
    limit = MAX_DURATION_RATIO
    return float(limit[order]) if isinstance(limit, Mapping) else float(limit)


def within_ratio_limit(durations: np.ndarray, limit: float) -> bool:
    """Whether adjacent ``durations`` differ by at most the factor ``limit`` (the planner's)."""
    if durations.size < 2:
        return True
    ratio = np.maximum(durations[1:] / durations[:-1], durations[:-1] / durations[1:])
    return bool(ratio.max() <= limit * (1.0 - 1e-12))


class _RatioLimit(Exception):
    """A finite-difference point fell outside the planner's duration-ratio limit."""


#: Scaled objective returned for a trial point the planner would refuse (see the notes).
REFUSED = 1e10


class Energy:
    """``E`` and ``dE/dT`` at given durations, with a one-entry cache and a solve count."""

    def __init__(self, waypoints, order, start, end, derivatives, start_time: float) -> None:
        self.args = (waypoints, order)
        self.order = parse_order(order)
        self.kwargs = {"start": start, "end": end, "derivatives": derivatives}
        self.start_time = start_time
        self.count = 0
        self._key: bytes | None = None
        self._value: tuple[PlanResult, float, np.ndarray] | None = None
        self.best: tuple[float, np.ndarray] | None = None  # lowest E + w sum T seen

        self.ratio_limit = duration_ratio_limit(self.order)
        self._problem: MinimumDerivativeProblem | None = None  # validated once, re-timed

    def times(self, durations: np.ndarray) -> np.ndarray:
        return self.start_time + np.concatenate([[0.0], np.cumsum(durations)])

    def record(self, objective: float, durations: np.ndarray) -> None:
        """Remember the best objective seen, the fallback when an optimiser ends refused."""
        if self.best is None or objective < self.best[0]:
            self.best = (float(objective), np.array(durations, dtype=float))

    def fallback(self, durations: np.ndarray) -> np.ndarray:
        """``durations`` if the planner accepts them, else the best point seen."""
        if self.admissible(durations) or self.best is None:
            return durations
        return self.best[1].copy()

    def admissible(self, durations: np.ndarray) -> bool:
        """Whether the planner accepts these durations (its adjacent-ratio limit)."""
        return within_ratio_limit(durations, self.ratio_limit)

    def __call__(self, durations: np.ndarray) -> tuple[PlanResult, float, np.ndarray]:
        key = np.asarray(durations, dtype=float).tobytes()
        if key != self._key:
            if self._problem is None:
                times = self.times(durations)
                self._problem = MinimumDerivativeProblem(
                    self.args[0], times, self.args[1], **self.kwargs
                )
                problem = self._problem
            else:
                problem = self._problem.with_durations(durations)
            result = cast(PlanResult, solve(problem))  # a single problem, never a batch
            self.count += 1
            self._value = (result, result.cost, duration_gradient(result))
            self._key = key
        assert self._value is not None  # set above on the first call
        return self._value


def fit_total(shape: np.ndarray, lo, hi, total: float) -> np.ndarray:
    """``clip(a * shape, lo, hi)`` with the scale ``a`` that makes the sum ``total``."""
    from scipy.optimize import brentq

    def excess(log_a: float) -> float:
        return float(np.clip(np.exp(log_a) * shape, lo, hi).sum()) - total

    a_lo = float(np.log(np.min(lo / shape))) - 1.0
    a_hi = float(np.log(np.max(hi / shape))) + 1.0
    if excess(a_lo) >= 0:
        return lo.copy()
    if excess(a_hi) <= 0:
        return hi.copy()
    log_a = brentq(excess, a_lo, a_hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return np.clip(np.exp(log_a) * shape, lo, hi)


@dataclass
class OptimiserRun:
    """Mutable bookkeeping of one optimisation."""

    iterations: int = 0
    message: str = ""


@dataclass(frozen=True)
class Search:
    """What the stages of one optimisation share: the objective, its bounds and scales.

    Attributes
    ----------
    energy : Energy
        ``E`` and ``dE/dT`` at given durations.
    weight : float
        The time weight ``w`` of ``E + w sum T``.
    lo, hi : ndarray, shape (M,)
        Bounds on the durations, s.
    fscale : float
        The objective's scale (its value at the start), for the optimisers' tolerances.
    gtol : float
        L-BFGS-B's projected-gradient tolerance.
    maxiter : int
        Iteration cap per optimiser run.
    """

    energy: Energy
    weight: float
    lo: np.ndarray
    hi: np.ndarray
    fscale: float
    gtol: float
    maxiter: int


@dataclass(frozen=True)
class Penalty:
    """The augmented-Lagrangian term ``lam c + rho c**2 / 2`` of ``c = sum T / total - 1``."""

    total: float
    lam: float
    rho: float


def box_minimise(search: Search, t0: np.ndarray, run, penalty: Penalty | None = None):
    """L-BFGS-B in ``u = log T`` on the (augmented) objective divided by ``fscale``."""
    from scipy.optimize import minimize  # imported here: scipy.optimize is slow to import

    energy, weight, lo, hi, fscale = (
        search.energy,
        search.weight,
        search.lo,
        search.hi,
        search.fscale,
    )
    total, lam, rho = (
        (None, 0.0, 0.0) if penalty is None else (penalty.total, penalty.lam, penalty.rho)
    )

    def fun(u: np.ndarray) -> tuple[float, np.ndarray]:
        t = np.clip(np.exp(u), lo, hi)
        if not energy.admissible(t):
            return REFUSED, np.zeros_like(u)
        _, e, de = energy(t)
        if total is None or abs(t.sum() - total) <= 1e-9 * total:
            energy.record(e + weight * t.sum(), t)
        f = (e + weight * t.sum()) / fscale
        g = t * (de + weight) / fscale
        if total is not None:
            c = t.sum() / total - 1.0
            f += lam * c + 0.5 * rho * c * c
            g = g + (lam + rho * c) * t / total
        return f, g

    res = minimize(
        fun,
        np.log(t0),
        jac=True,
        method="L-BFGS-B",
        bounds=list(zip(np.log(lo), np.log(hi), strict=True)),
        options={"maxiter": search.maxiter, "maxcor": 30, "ftol": 1e-15, "gtol": search.gtol},
    )
    run.iterations += int(getattr(res, "nit", 0))  # absent when every bound is fixed
    run.message = str(res.message)
    return energy.fallback(np.clip(np.exp(res.x), lo, hi))


def fixed_total(search: Search, t0: np.ndarray, total: float, run) -> np.ndarray:
    """Bound-constrained augmented Lagrangian for ``sum T = total`` (N&W Alg. 17.4)."""
    lo, hi = search.lo, search.hi
    lam, rho, c_prev = 0.0, 100.0, np.inf
    t = fit_total(t0, lo, hi, total)
    for _ in range(AL_ROUNDS):
        t = box_minimise(search, t, run, Penalty(total, lam, rho))
        c = t.sum() / total - 1.0
        if abs(c) <= 1e-6:
            break
        if abs(c) > 0.25 * c_prev:
            rho *= 10.0
        else:
            lam += rho * c
        c_prev = abs(c)
    return fit_total(t, lo, hi, total)


#: Half-bandwidth of the finite-difference Hessian used by the Newton polish.
HESSIAN_BAND = 8


def _banded_hessian(energy, t, free, lo, hi, band: int) -> np.ndarray:
    """Banded approximation of ``d2E/dT2`` by coloured forward differences of the gradient.

    Segments ``band * 2 + 1`` apart share one perturbation (Curtis, Powell and Reid,
    1974), so ``2 band + 1`` solves give every entry within ``band`` of the diagonal.
    The true Hessian is dense but its entries decay quickly away from the diagonal.
    Returns the lower band in LAPACK storage, shape (band + 1, M), symmetrised.
    """
    m = t.size
    _, _, g0 = energy(t)
    step = 1e-6 * t
    step = np.where(t + step > hi, -step, step)
    width = 2 * band + 1
    full = np.zeros((band + 1, m))  # full[k, j] ~ H[j + k, j]
    upper = np.zeros((band + 1, m))  # upper[k, j] ~ H[j, j + k]
    idx = np.arange(m)
    for colour in range(min(width, m)):
        cols = idx[(idx % width == colour) & free]
        if cols.size == 0:
            continue
        tp = t.copy()
        tp[cols] += step[cols]
        if not energy.admissible(tp):
            tp[cols] -= 2.0 * step[cols]
            step[cols] = -step[cols]
        if not energy.admissible(tp):
            raise _RatioLimit
        _, _, g1 = energy(tp)
        dg = g1 - g0
        for k in range(band + 1):
            rows = cols + k
            ok = rows < m
            full[k, cols[ok]] = dg[rows[ok]] / step[cols[ok]]
            rows = cols - k
            ok = rows >= 0
            upper[k, rows[ok]] = dg[rows[ok]] / step[cols[ok]]
    return 0.5 * (full + upper)


def _newton_step(hband, grad, free, equality: bool, slack: float) -> tuple[np.ndarray, float]:
    """Newton step on the free durations, bordered by ``sum d = slack`` if ``equality``."""
    from scipy.linalg import LinAlgError, solveh_banded

    f = np.nonzero(free)[0]
    # the reduced Hessian on the free segments: entries k apart in the reduced order
    # are the original ones f[a + k] - f[a] apart, dropped beyond the computed band
    rows = min(hband.shape[0], f.size)
    sub = np.zeros((rows, f.size))
    for k in range(rows):
        dist = f[k:] - f[: f.size - k]
        ok = dist < hband.shape[0]
        sub[k, : f.size - k] = np.where(
            ok, hband[np.minimum(dist, hband.shape[0] - 1), f[: f.size - k]], 0.0
        )
    rhs = np.stack([grad[f], np.ones(f.size)], axis=1)
    shift = 0.0
    diag = np.abs(sub[0]).max(initial=1.0)
    for _ in range(12):
        try:
            ab = sub.copy()
            ab[0] += shift
            x = solveh_banded(ab, rhs, lower=True)
            break
        except (LinAlgError, ValueError):
            shift = max(shift * 10.0, 1e-8 * diag)
    else:
        raise LinAlgError("the banded Hessian could not be made positive definite")
    nu = 0.0
    if equality:
        nu = (-slack - x[:, 0].sum()) / x[:, 1].sum()
    d = np.zeros(grad.size)
    d[f] = -(x[:, 0] + nu * x[:, 1])
    return d, nu


def polish(energy, weight, t, lo, hi, total, kind, run, tol, max_steps: int = 30):
    """Projected Newton steps with a banded Hessian until the KKT residual meets ``tol``."""
    equality = kind == "equal" or (kind == "upper" and t.sum() >= total * (1.0 - 1e-9))
    best_t = t
    _, _, de = energy(t)
    best, nu = kkt_residual(de, weight, t, lo, hi, total, "equal" if equality else "none")
    for _ in range(max_steps):
        if best <= 0.1 * tol:
            break
        g = de + weight
        at_lo = (t <= lo * (1 + 1e-9)) & (g + nu > 0)
        at_hi = (t >= hi * (1 - 1e-9)) & (g + nu < 0)
        free = ~(at_lo | at_hi)
        if not free.any():
            break
        try:
            hband = _banded_hessian(energy, t, free, lo, hi, HESSIAN_BAND)
        except _RatioLimit:
            run.message = "Newton polish stopped at the planner's duration-ratio limit"
            break
        slack = (total - t.sum()) if equality else 0.0
        d, _ = _newton_step(hband, g, free, equality, slack)
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(d > 0, (hi - t) / d, np.where(d < 0, (lo - t) / d, np.inf))
        alpha = min(1.0, float(room.min()))
        improved = False
        for _ in range(8):
            trial = np.clip(t + alpha * d, lo, hi)
            if not energy.admissible(trial):
                alpha *= 0.5
                continue
            _, _, de_trial = energy(trial)
            res, nu_trial = kkt_residual(
                de_trial, weight, trial, lo, hi, total, "equal" if equality else "none"
            )
            if res < best:
                t, de, best, nu, improved = trial, de_trial, res, nu_trial, True
                break
            alpha *= 0.5
        run.iterations += 1
        if not improved:
            break
        best_t = t
    if equality:
        best_t = fit_total(best_t, lo, hi, total)
    return best_t


def sqp_minimise(search: Search, t0: np.ndarray, total: float, kind: str, run):
    """SLSQP in ``u = log T`` with the exact gradient, for short courses.

    Its dense quadratic subproblems cost O(M^3) per iteration, so it is used up to
    :data:`SQP_MAX_SEGMENTS` segments; the bounds and the total enter natively.
    """
    from scipy.optimize import minimize

    energy, weight, lo, hi, fscale = (
        search.energy,
        search.weight,
        search.lo,
        search.hi,
        search.fscale,
    )

    def fun(u: np.ndarray) -> tuple[float, np.ndarray]:
        t = np.clip(np.exp(u), lo, hi)
        if not energy.admissible(t):
            return REFUSED, np.zeros_like(u)
        _, e, de = energy(t)
        if kind == "none" or abs(t.sum() - total) <= 1e-9 * total or t.sum() < total:
            energy.record(e + weight * t.sum(), t)
        return (e + weight * t.sum()) / fscale, t * (de + weight) / fscale

    cons = []
    if kind != "none":
        cons = [
            {
                "type": "eq" if kind == "equal" else "ineq",
                "fun": lambda u: 1.0 - np.exp(u).sum() / total,
                "jac": lambda u: -np.exp(u) / total,
            }
        ]
    res = minimize(
        fun,
        np.log(t0),
        jac=True,
        method="SLSQP",
        bounds=list(zip(np.log(lo), np.log(hi), strict=True)),
        constraints=cons,
        options={"maxiter": search.maxiter, "ftol": 1e-10},
    )
    run.iterations += int(getattr(res, "nit", 0))
    run.message = str(res.message)
    t = np.clip(np.exp(res.x), lo, hi)
    t = fit_total(t, lo, hi, total) if kind == "equal" else t
    return energy.fallback(t)


#: Longest course (segments) whose first stage is SLSQP rather than L-BFGS-B: measured
#: on random courses, SLSQP needs fewer solves up to about 5 segments, more beyond.
SQP_MAX_SEGMENTS = 5


def optimise(energy, weight, lo, hi, t0, total, kind, *, tol, maxiter):
    """Both stages from ``t0``; returns the durations and the run's bookkeeping."""
    _, e0, _ = energy(t0)
    if kind == "none" or t0.sum() <= total * (1.0 + 1e-9):
        energy.record(e0 + weight * t0.sum(), t0)
    fscale = max(e0 + weight * t0.sum(), np.finfo(float).tiny)
    gtol = COARSE_GTOL / max(1.0, t0.size)
    run = OptimiserRun()
    search = Search(energy, weight, lo, hi, fscale, gtol, maxiter)
    if t0.size <= SQP_MAX_SEGMENTS:
        t = sqp_minimise(search, t0, total, kind, run)
    elif kind == "equal":
        t = fixed_total(search, t0, total, run)
    else:
        t = box_minimise(search, t0, run)
        if kind == "upper" and t.sum() > total:
            t = fixed_total(search, t, total, run)
    t = energy.fallback(t)
    return polish(energy, weight, t, lo, hi, total, kind, run, tol), run
