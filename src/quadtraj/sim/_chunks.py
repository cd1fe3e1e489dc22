"""Monte-Carlo flights in chunks: the picklable work unit, and running chunks on an executor.

A study's random draws are made up front (:mod:`.monte_carlo`); this module only cuts the
drawn flights into consecutive chunks (:class:`FlightChunk`), flies each one with
:func:`fly_chunk` (a module-level function of plain arrays and frozen dataclasses, so it
pickles for a process pool or a ``dask.distributed`` cluster) and puts the chunks' metrics
back in flight order (:func:`run_chunks`). Every flight depends only on its own draws, so
how the flights are cut into chunks and where each chunk runs does not change any result.

Failure policy: quadtraj does not retry. A chunk is a pure function of its inputs, so an
exception raised while flying it (a bad option, a bug in a user's controller) would be
raised again by a retry; it propagates from :func:`run_chunks` with a note naming the
chunk and its flights, and the chunks not yet started are cancelled. A lost worker is the
executor's business: ``dask.distributed`` runs the chunks of a worker that died again on
the others (until ``distributed.scheduler.allowed-failures``, then ``KilledWorker``
propagates); a :class:`concurrent.futures.ProcessPoolExecutor` whose worker dies raises
``BrokenProcessPool``, which propagates. Either way a study returns every flight once, or
raises.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..control.base import Controller
from ..errors import QuadtrajError
from ..vehicle.params import VehicleParams
from ._native import scaled_vehicle_arrays, vehicle_array
from .batch import batch_gains, native_batch, simulate_batch


@dataclass(frozen=True)
class FlightChunk:
    """Flights ``start .. start + len(initial_states) - 1`` of a study, ready to fly.

    Attributes
    ----------
    start : int
        Index of the chunk's first flight in the study.
    controller, reference
        As in :func:`~quadtraj.sim.simulate_batch` (picklable for an executor).
    params : VehicleParams
        The nominal vehicle.
    initial_states : ndarray, shape (m, 13)
    vehicles : tuple or None
        Per flight: the mass and inertia factors, shape (m,) each, and the rotor gains,
        shape (m, 4); None flies ``params`` itself.
    threads : int or None
        Threads of the compiled batch for this chunk.
    options : dict
        Keyword options of :func:`~quadtraj.sim.simulate_batch`.
    """

    start: int
    controller: Controller
    reference: object
    params: VehicleParams
    initial_states: np.ndarray
    vehicles: tuple | None
    threads: int | None
    options: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Number of flights in the chunk."""
        return int(self.initial_states.shape[0])


@dataclass(frozen=True)
class ChunkMetrics:
    """The metrics of one flown :class:`FlightChunk` (shapes as in MonteCarloResult)."""

    start: int
    status: np.ndarray
    rms_error_m: np.ndarray
    max_error_m: np.ndarray
    saturation_count: np.ndarray
    final_state: np.ndarray | None


#: The fields of :class:`ChunkMetrics` that hold one row per flight.
_PER_FLIGHT = ("status", "rms_error_m", "max_error_m", "saturation_count", "final_state")


def chunk_vehicles(params: VehicleParams, drawn):
    """``params`` itself, or one perturbed copy per flight from ``drawn`` (mass and inertia
    factors, rotor gains)."""
    if drawn is None:
        return params
    return [
        params.replace(mass=params.mass * m, inertia=params.inertia * j, rotor_gains=g)
        for m, j, g in zip(drawn[0].tolist(), drawn[1].tolist(), drawn[2], strict=True)
    ]


def fly_chunk(chunk: FlightChunk) -> ChunkMetrics:
    """Fly one chunk and keep its metrics (the unit of work sent to an executor).

    A built-in controller flies in the compiled batch without histories, the vehicles
    as arrays; any other controller runs in the batch loop (with histories, bounded per
    chunk). Either way every controller is given the nominal vehicle ``chunk.params``,
    whatever the flown vehicle's perturbation.
    """
    gains = batch_gains(chunk.controller, chunk.size)
    X0, drawn = chunk.initial_states, chunk.vehicles
    if gains is not None:
        vehicles = (
            vehicle_array(chunk.params)[None, :]
            if drawn is None
            else scaled_vehicle_arrays(chunk.params, *drawn)
        )
        res = native_batch(
            gains, vehicles, chunk.reference, X0, threads=chunk.threads, **chunk.options
        )
    else:
        res = simulate_batch(
            chunk.controller,
            chunk.reference,
            chunk_vehicles(chunk.params, drawn),
            X0,
            threads=chunk.threads,
            controller_params=chunk.params,
            **chunk.options,
        )
    return ChunkMetrics(
        chunk.start,
        res.status,
        res.rms_error_m,
        res.max_error_m,
        res.saturation_count,
        res.final_state,
    )


def make_chunks(chunk_size: int, initial_states, drawn, **common) -> list[FlightChunk]:
    """Cut the drawn flights into consecutive chunks of ``chunk_size`` (the last may be shorter)."""
    n = initial_states.shape[0]
    out = []
    for a in range(0, n, chunk_size):
        b = min(a + chunk_size, n)
        part = None if drawn is None else tuple(v[a:b].copy() for v in drawn)
        out.append(
            FlightChunk(a, initial_states=initial_states[a:b].copy(), vehicles=part, **common)
        )
    return out


def run_chunks(
    chunks: list[FlightChunk],
    executor: cf.Executor | None,
    progress: Callable[[int, int], object] | None = None,
) -> dict[str, np.ndarray]:
    """Fly every chunk (here, one after the other, or on ``executor``) and join them in order.

    Parameters
    ----------
    chunks : list of FlightChunk
        Consecutive, from flight 0.
    executor : concurrent.futures.Executor or None
        None flies the chunks in this process.
    progress : callable, optional
        Called as ``progress(flights_done, flights_total)`` in the calling thread after
        each chunk.

    Returns
    -------
    dict
        Each of ``status, rms_error_m, max_error_m, saturation_count, final_state`` with
        one row per flight, in flight order.
    """
    total = sum(c.size for c in chunks)
    results: list[ChunkMetrics | None] = [None] * len(chunks)
    done = 0
    if executor is None:
        for i, chunk in enumerate(chunks):
            with _named(i, chunk):
                results[i] = fly_chunk(chunk)
            done += chunk.size
            if progress is not None:
                progress(done, total)
        return _join(chunks, results)
    futures = {executor.submit(fly_chunk, chunk): i for i, chunk in enumerate(chunks)}
    try:
        for fut in cf.as_completed(futures):
            i = futures[fut]
            with _named(i, chunks[i]):
                results[i] = fut.result()
            done += chunks[i].size
            if progress is not None:
                progress(done, total)
    finally:  # after an error: the chunks not started yet are not flown
        for fut in futures:
            fut.cancel()
    return _join(chunks, results)


@contextlib.contextmanager
def _named(index: int, chunk: FlightChunk):
    """An exception inside gets a note naming the chunk and its flights."""
    try:
        yield
    except BaseException as exc:
        exc.add_note(
            f"while flying Monte-Carlo chunk {index} (flights {chunk.start} .. "
            f"{chunk.start + chunk.size - 1})"
        )
        raise


def _join(chunks: list[FlightChunk], results: list[ChunkMetrics | None]) -> dict[str, np.ndarray]:
    """The chunks' rows in flight order; every flight exactly once, or QuadtrajError."""
    for i, (chunk, res) in enumerate(zip(chunks, results, strict=True)):
        if res is None or res.start != chunk.start or res.status.shape != (chunk.size,):
            got = (
                "nothing"
                if res is None
                else f"flights from {res.start}, {res.status.shape[0]} of them"
            )
            raise QuadtrajError(
                f"Monte-Carlo chunk {i} (flights {chunk.start} .. {chunk.start + chunk.size - 1}) "
                f"came back as {got}"
            )
    return {name: np.concatenate([getattr(r, name) for r in results]) for name in _PER_FLIGHT}
