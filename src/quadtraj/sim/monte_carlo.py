"""Seeded Monte-Carlo flights: many perturbed starts of one reference, metrics only."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import require_nonnegative, require_positive_int
from ..errors import InvalidInputError
from ._native import native_gains
from ._setup import check_params
from .batch import perturbed_initial_states, simulate_batch

__all__ = ["MAX_FLIGHTS", "MonteCarloResult", "monte_carlo"]

#: The largest number of flights one call accepts.
MAX_FLIGHTS = 1_000_000

_STATE_PERTURBATIONS = ("position_std", "velocity_std", "attitude_std")
_PERTURBATIONS = (*_STATE_PERTURBATIONS, "mass_scale_std", "inertia_scale_std")


@dataclass(frozen=True)
class MonteCarloResult:
    """Per-flight metrics of a Monte-Carlo study.

    Attributes
    ----------
    initial_states : ndarray, shape (n, 13)
        The sampled starts.
    status : ndarray of str, shape (n,)
        "completed", "diverged" or "crashed".
    rms_error_m, max_error_m : ndarray, shape (n, 3)
        Per flight and axis (x, y, z), m, over the valid part of each flight.
    saturation_count : ndarray of int, shape (n,)
        Control periods with a clamped rotor.
    final_state : ndarray, shape (n, 13)
    mass_scale, inertia_scale : ndarray, shape (n,)
        The factors applied to the vehicle's mass and inertia tensor per flight.
    seed : int or None
    """

    initial_states: np.ndarray
    status: np.ndarray
    rms_error_m: np.ndarray
    max_error_m: np.ndarray
    saturation_count: np.ndarray
    final_state: np.ndarray
    mass_scale: np.ndarray
    inertia_scale: np.ndarray
    seed: int | None

    @property
    def completed_fraction(self) -> float:
        """Share of the flights that completed."""
        return float(np.mean(self.status == "completed"))

    def quantiles(self, q=(0.05, 0.5, 0.95)) -> dict[str, np.ndarray]:
        """Quantiles of the per-axis errors over the completed flights.

        Returns
        -------
        dict
            ``"rms_error_m"`` and ``"max_error_m"``, each of shape (len(q), 3), m;
            NaN when no flight completed.
        """
        qq = np.asarray(q, dtype=float)
        if qq.ndim != 1 or qq.size == 0 or np.any(~np.isfinite(qq)) or np.any((qq < 0) | (qq > 1)):
            raise InvalidInputError(f"`q` must be a non-empty list of numbers in [0, 1]; got {q!r}")
        ok = self.status == "completed"
        out = {}
        for name in ("rms_error_m", "max_error_m"):
            vals = getattr(self, name)[ok]
            out[name] = np.quantile(vals, qq, axis=0) if vals.size else np.full((qq.size, 3), np.nan)
        return out


def monte_carlo(reference, controller, params, n: int, *, perturb=None, seed=None, threads=None,
                **simulate_options) -> MonteCarloResult:  # fmt: skip
    """Fly ``n`` seeded random starts about the reference's start and keep the metrics.

    Parameters
    ----------
    reference : Reference or PiecewisePolynomial
    controller : Controller
        A built-in controller flies in the compiled core over ``threads`` threads; any
        other runs in the NumPy batch loop (with histories, so mind ``n``).
    params : VehicleParams
    n : int
        Number of flights, 1 .. :data:`MAX_FLIGHTS`.
    perturb : dict, optional
        Standard deviations per axis of the start: ``position_std`` (m),
        ``velocity_std`` (m/s), ``attitude_std`` (rad, a random rotation vector); and of
        the vehicle: ``mass_scale_std`` and ``inertia_scale_std``, the mass and the whole
        inertia tensor multiplied by ``exp(N(0, std))`` per flight (log-normal, so
        always positive). Missing keys are 0.
    seed : int, optional
        The only source of randomness: the same seed gives the same flights.
    threads : int, optional
        As in :func:`~quadtraj.sim.simulate_batch`.
    **simulate_options
        ``duration``, ``control_rate``, ``integration_step``, ``after_end``,
        ``ground_height``, ``max_position_error``, ``max_body_rate`` as in
        :func:`~quadtraj.sim.simulate`.

    Returns
    -------
    MonteCarloResult
    """
    n = require_positive_int("n", n)
    if n > MAX_FLIGHTS:
        raise InvalidInputError(f"`n` must be at most {MAX_FLIGHTS}; got {n}")
    perturb = {} if perturb is None else perturb
    if not isinstance(perturb, dict):
        raise InvalidInputError(f"`perturb` must be a dict; got {type(perturb).__name__}")
    unknown = sorted(set(perturb) - set(_PERTURBATIONS))
    if unknown:
        raise InvalidInputError(
            f"`perturb` has unknown key {unknown[0]!r}; the keys are {', '.join(_PERTURBATIONS)}"
        )
    check_params(params)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    X0 = perturbed_initial_states(reference, params, n, seed=rng,
                                  **{k: v for k, v in perturb.items() if k in _STATE_PERTURBATIONS})
    scales = []
    for key in ("mass_scale_std", "inertia_scale_std"):
        std = require_nonnegative(key, perturb.get(key, 0.0))
        scales.append(np.exp(rng.normal(0.0, std, n)) if std > 0 else np.ones(n))
    vehicles = params
    if np.any(scales[0] != 1.0) or np.any(scales[1] != 1.0):
        vehicles = [params.replace(mass=params.mass * m, inertia=params.inertia * j)
                    for m, j in zip(scales[0].tolist(), scales[1].tolist(), strict=True)]  # fmt: skip
    lean = native_gains(controller) is not None
    res = simulate_batch(controller, reference, vehicles, X0, histories=not lean, threads=threads,
                         **simulate_options)  # fmt: skip
    return MonteCarloResult(X0, res.status, res.rms_error_m, res.max_error_m, res.saturation_count,
                            res.final_state, scales[0], scales[1],  # type: ignore[arg-type]
                            seed if isinstance(seed, int) else None)  # fmt: skip
