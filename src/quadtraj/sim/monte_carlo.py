"""Seeded Monte-Carlo flights: many perturbed starts and vehicles of one reference.

Every random number of a study is drawn up front from its ``seed``; the flights are
then flown in chunks, in this process or on any :class:`concurrent.futures.Executor`
(see :mod:`._chunks` for the work unit and the failure policy), and their metrics are
put back in flight order. The results therefore do not depend on the chunk size or on
where the chunks ran.
"""

from __future__ import annotations

import concurrent.futures as cf
import warnings
from dataclasses import dataclass, field

import numpy as np

from .._checks import describe, renamed_keyword, require_nonnegative, require_positive_int
from ..errors import InvalidInputError
from ._chunks import chunk_vehicles, make_chunks, run_chunks
from ._setup import FLIGHT_OPTIONS, check_controller, check_params, flight_settings
from .batch import (
    MAX_VEHICLES,
    perturbed_initial_states,
    random_generator,
    simulate_batch,
    unit_quaternion_states,
)

__all__ = [
    "MonteCarloResult",
    "monte_carlo",
]

#: The largest number of flights one call accepts.
MAX_FLIGHTS = 1_000_000
#: Flights per chunk unless ``chunk_size`` says otherwise.
DEFAULT_CHUNK_SIZE = 1000
#: The most flights whose paths one study keeps.
MAX_PATHS = 100

_STATE_PERTURBATIONS = ("position_std", "velocity_std", "attitude_std")
_VEHICLE_PERTURBATIONS = ("mass_scale_std", "inertia_scale_std", "rotor_gain_std")
#: The keys of ``perturb``.
PERTURBATION_KEYS = (*_STATE_PERTURBATIONS, *_VEHICLE_PERTURBATIONS)


def _empty_paths():
    return np.zeros((0, 0, 3))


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
    rotor_gains : ndarray, shape (n, 4)
        Each flight's rotor gains (:attr:`VehicleParams.rotor_gains`).
    path_index : ndarray of int, shape (k,)
        The flights whose paths are kept (the first ``paths`` flights), for figures.
    time : ndarray, shape (T,)
        The control instants of the kept paths, s (empty when none are kept).
    path_position : ndarray, shape (k, T, 3)
        Positions of those flights, m, world ENU; held after a flight ends.
    reference_position : ndarray, shape (T, 3)
        The reference's position at ``time``, m.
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
    rotor_gains: np.ndarray | None = None
    path_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    path_position: np.ndarray = field(default_factory=_empty_paths)
    reference_position: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def n(self) -> int:
        """Number of flights."""
        return int(self.status.shape[0])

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
            raise InvalidInputError(
                f"`q` must be a non-empty list of numbers in [0, 1]; got {describe(q)}"
            )
        ok = self.status == "completed"
        out = {}
        for name in ("rms_error_m", "max_error_m"):
            vals = getattr(self, name)[ok]
            out[name] = (
                np.quantile(vals, qq, axis=0) if vals.size else np.full((qq.size, 3), np.nan)
            )
        return out


def monte_carlo(
    reference,
    controller,
    params,
    n: int,
    *,
    perturb=None,
    seed=None,
    threads=None,
    executor: cf.Executor | None = None,
    chunk_size: int | None = None,
    paths: int = 0,
    progress=None,
    **simulate_options,
) -> MonteCarloResult:
    """Fly ``n`` seeded random starts about the reference's start and keep the metrics.

    Parameters
    ----------
    reference : Reference or PiecewisePolynomial
    controller : Controller
        A built-in controller flies in the compiled core; any other runs in the NumPy
        batch loop (with histories per chunk, so mind ``chunk_size``).
    params : VehicleParams
    n : int
        Number of flights, 1 .. :data:`MAX_FLIGHTS`.
    perturb : dict, optional
        Standard deviations per axis of the start: ``position_std`` (m),
        ``velocity_std`` (m/s), ``attitude_std`` (rad, a random rotation vector); and of
        the vehicle: ``mass_scale_std`` and ``inertia_scale_std``, the mass and the whole
        inertia tensor multiplied by ``exp(N(0, std))`` per flight (log-normal, so
        always positive); ``rotor_gain_std``, each rotor's gain (the force it produces
        per newton commanded) multiplied by its own ``exp(N(0, std))`` per flight.
        Missing keys are 0. The controller keeps the nominal ``params`` as its model of
        the vehicle (its mass and inertia in the thrust and moments it commands): the
        perturbations are what it does not know.
    seed : int, optional
        The only source of randomness: the same seed gives the same flights, whatever
        ``executor`` and ``chunk_size`` are.
    threads : int, optional
        Threads of the compiled batch per chunk, as in
        :func:`~quadtraj.sim.simulate_batch`; default all cores without an executor,
        1 with one (the executor's workers are the parallelism).
    executor : concurrent.futures.Executor, optional
        None (default) flies the chunks one after the other in this process. Otherwise
        every chunk is submitted to it (a ``ProcessPoolExecutor``, or a
        ``dask.distributed.Client(...).get_executor()``); the reference, controller and
        vehicle must then pickle. quadtraj does not retry a failed chunk: its exception
        propagates with a note naming the chunk's flights (a lost dask worker's chunks
        are run again by dask itself).
    chunk_size : int, optional
        Flights per chunk, 1 .. 100000 (default :data:`DEFAULT_CHUNK_SIZE`).
    paths : int, optional
        Also keep the positions of the first ``paths`` flights (at most
        :data:`MAX_PATHS`), flown again here with histories, for
        :func:`~quadtraj.plotting.plot_monte_carlo`'s fan of paths.
    progress : callable, optional
        Called as ``progress(flights_done, n)`` after each chunk.
    **simulate_options
        ``duration``, ``control_rate``, ``integration_step``, ``outside``,
        ``ground_height``, ``max_position_error``, ``max_body_rate`` as in
        :func:`~quadtraj.sim.simulate`.

    Returns
    -------
    MonteCarloResult
    """
    n = require_positive_int("n", n)
    if n > MAX_FLIGHTS:
        raise InvalidInputError(f"`n` must be at most {MAX_FLIGHTS}; got {n}")
    chunk_size, paths = _check_study_options(executor, chunk_size, paths, progress, n)
    perturb = _check_perturb(perturb)
    check_params(params)
    check_controller(controller)
    simulate_options = _current_names(simulate_options)
    _check_simulate_options(reference, simulate_options)
    rng = random_generator(seed)
    X0 = perturbed_initial_states(
        reference,
        params,
        n,
        seed=rng,
        **{k: v for k, v in perturb.items() if k in _STATE_PERTURBATIONS},
    )
    mass, inertia, rotor, drawn = _draw_vehicles(rng, perturb, params, n)
    if threads is None and executor is not None:
        threads = 1
    chunks = make_chunks(
        chunk_size,
        unit_quaternion_states(X0),  # flown as simulate_batch flies X0
        drawn,
        controller=controller,
        reference=reference,
        params=params,
        threads=threads,
        options=dict(simulate_options),
    )
    rows = run_chunks(chunks, executor, progress)
    kept = _paths(chunks[0], X0, drawn, paths) if paths else {}
    return MonteCarloResult(
        X0,
        rows["status"],
        rows["rms_error_m"],
        rows["max_error_m"],
        rows["saturation_count"],
        rows["final_state"],
        mass,
        inertia,
        int(seed) if isinstance(seed, int | np.integer) else None,
        rotor,
        **kept,
    )


def _draw_vehicles(rng: np.random.Generator, perturb: dict, params, n: int) -> tuple:
    """``(mass_scale (n,), inertia_scale (n,), rotor_gains (n, 4), drawn)``: the vehicle
    perturbations drawn from ``rng`` (ones where a std is 0; nothing is drawn for it), and
    ``drawn`` the three arrays when any vehicle perturbation is asked for, else None."""
    scales = []
    for key in _VEHICLE_PERTURBATIONS:
        std = require_nonnegative(key, perturb.get(key, 0.0))
        shape = (n, 4) if key == "rotor_gain_std" else n
        scales.append(np.exp(rng.normal(0.0, std, shape)) if std > 0 else np.ones(shape))
    mass, inertia, rotor = scales
    rotor = rotor * params.rotor_gains
    scaled = any(perturb.get(k, 0.0) for k in _VEHICLE_PERTURBATIONS)
    return mass, inertia, rotor, ((mass, inertia, rotor) if scaled else None)


def _check_study_options(executor, chunk_size, paths, progress, n: int) -> tuple[int, int]:
    """``chunk_size`` and ``paths`` checked; the executor and callback type-checked."""
    if executor is not None and not isinstance(executor, cf.Executor):
        raise InvalidInputError(
            f"`executor` must be None or a concurrent.futures.Executor; got {describe(executor)}"
        )
    if progress is not None and not callable(progress):
        raise InvalidInputError(f"`progress` must be callable; got {describe(progress)}")
    size = (
        DEFAULT_CHUNK_SIZE if chunk_size is None else require_positive_int("chunk_size", chunk_size)
    )
    if size > MAX_VEHICLES:
        raise InvalidInputError(f"`chunk_size` must be at most {MAX_VEHICLES}; got {chunk_size}")
    if (
        isinstance(paths, bool)
        or not isinstance(paths, int | np.integer)
        or not 0 <= paths <= MAX_PATHS
    ):
        raise InvalidInputError(
            f"`paths` must be an integer in [0, {MAX_PATHS}]; got {describe(paths)}"
        )
    if paths > n:
        raise InvalidInputError(f"`paths` must be at most `n`={n}; got {paths}")
    return min(size, n), int(paths)


def _current_names(options: dict) -> dict:
    """The simulation keywords with ``after_end`` (deprecated, warns) as ``outside``."""
    if "after_end" not in options:
        return options
    options = dict(options)
    old = options.pop("after_end")
    new = options.get("outside", "raise")
    with warnings.catch_warnings(record=True) as caught:  # warned again at the caller
        warnings.simplefilter("always")
        options["outside"] = renamed_keyword(
            "monte_carlo", "after_end", "outside", old, new, "raise"
        )
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=3)
    return options


def _check_simulate_options(reference, options: dict) -> None:
    """Refuse unknown or bad simulation keywords here, before any chunk is sent anywhere."""
    unknown = sorted(set(options) - set(FLIGHT_OPTIONS))
    if unknown:
        raise InvalidInputError(
            f"monte_carlo got an unknown keyword {describe(unknown[0])}; the simulation keywords are "
            f"{', '.join(FLIGHT_OPTIONS)}"
        )
    flight_settings(reference, **options)


def _check_perturb(perturb) -> dict:
    perturb = {} if perturb is None else perturb
    if not isinstance(perturb, dict):
        raise InvalidInputError(f"`perturb` must be a dict; got {type(perturb).__name__}")
    unknown = sorted(set(perturb) - set(PERTURBATION_KEYS), key=str)
    if unknown:
        raise InvalidInputError(
            f"`perturb` has unknown key {describe(unknown[0])}; the keys are {', '.join(PERTURBATION_KEYS)}"
        )
    return perturb


def _paths(first, X0, drawn, k: int) -> dict:
    """The first ``k`` flights of the study flown here with histories (positions only)."""
    vehicles = chunk_vehicles(first.params, None if drawn is None else tuple(a[:k] for a in drawn))
    res = simulate_batch(
        first.controller,
        first.reference,
        vehicles,
        X0[:k],
        histories=True,
        threads=first.threads,
        controller_params=first.params,
        **first.options,
    )
    return {
        "path_index": np.arange(k),
        "time": res.time,
        "path_position": res.position.copy(),
        "reference_position": res.desired.position.copy(),
    }
