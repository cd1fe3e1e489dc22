"""Monte-Carlo studies in chunks: in this process, on a process pool and on a dask cluster."""

import concurrent.futures as cf
import logging
import multiprocessing
import os
import signal
from dataclasses import dataclass

import numpy as np
import pytest

from quadtraj.control.pd import PDController
from quadtraj.errors import InvalidInputError
from quadtraj.references import HelixReference
from quadtraj.sim import monte_carlo, simulate_batch
from quadtraj.vehicle.params import PAPER_VEHICLE

P = PAPER_VEHICLE
HELIX = HelixReference()
PERTURB = {
    "position_std": 0.05,
    "velocity_std": 0.05,
    "attitude_std": 0.02,
    "mass_scale_std": 0.1,
    "inertia_scale_std": 0.1,
    "rotor_gain_std": 0.05,
}
SHORT = {"control_rate": 100.0, "duration": 2.0}
_FIELDS = (
    "initial_states",
    "status",
    "rms_error_m",
    "max_error_m",
    "saturation_count",
    "final_state",
    "mass_scale",
    "inertia_scale",
    "rotor_gains",
)


def _assert_same_study(a, b):
    for name in _FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@dataclass(frozen=True)
class InPython:
    """The PD controller seen as a user-defined one (the NumPy batch loop); picklable."""

    name: str = "pd (Python loop)"

    def command(self, state, reference, vehicle, xp):
        return PDController().command(state, reference, vehicle, xp)


@dataclass(frozen=True)
class Faulty:
    """A user controller that fails on flights that start above z = 0.02 m."""

    name: str = "faulty"

    def command(self, state, reference, vehicle, xp):
        z = state.position[2] if hasattr(state, "position") else state[2]
        if np.any(np.asarray(z) > 0.02):
            raise ValueError("a bug in the user's controller")
        return PDController().command(state, reference, vehicle, xp)


@dataclass(frozen=True)
class DiesInAWorker:
    """A user controller whose process dies when it runs anywhere but in ``parent``."""

    parent: int
    name: str = "dies"

    def command(self, state, reference, vehicle, xp):
        if os.getpid() != self.parent:
            os._exit(3)
        return PDController().command(state, reference, vehicle, xp)


def test_chunks_do_not_change_the_study():
    one = monte_carlo(
        HELIX, PDController(), P, 200, perturb=PERTURB, seed=5, chunk_size=200, **SHORT
    )
    many = monte_carlo(
        HELIX, PDController(), P, 200, perturb=PERTURB, seed=5, chunk_size=37, threads=1, **SHORT
    )
    _assert_same_study(one, many)
    assert one.n == 200 and np.unique(one.final_state[:, 0]).size == 200  # distinct flights
    # the per-flight vehicles really are the drawn ones: flight 123 alone, by hand
    i = 123
    v = P.replace(
        mass=P.mass * one.mass_scale[i],
        inertia=P.inertia * one.inertia_scale[i],
        rotor_gains=one.rotor_gains[i],
    )
    x0 = one.initial_states[i : i + 1]
    alone = simulate_batch(PDController(), HELIX, v, x0, controller_params=P, **SHORT)
    assert np.array_equal(alone.final_state[0], one.final_state[i])
    # the controller is given the nominal vehicle, not the perturbed one it flies
    told = simulate_batch(PDController(), HELIX, v, x0, **SHORT)
    assert not np.array_equal(told.final_state[0], one.final_state[i])


def test_chunks_do_not_change_the_numpy_loop():
    kw = {"control_rate": 100.0, "duration": 1.0}
    one = monte_carlo(HELIX, InPython(), P, 30, perturb=PERTURB, seed=2, chunk_size=30, **kw)
    many = monte_carlo(HELIX, InPython(), P, 30, perturb=PERTURB, seed=2, chunk_size=7, **kw)
    _assert_same_study(one, many)
    native = monte_carlo(HELIX, PDController(), P, 30, perturb=PERTURB, seed=2, **kw)
    assert np.allclose(native.max_error_m, one.max_error_m, rtol=1e-12, atol=0)


def test_progress_is_called_per_chunk_in_order():
    calls = []
    monte_carlo(
        HELIX,
        PDController(),
        P,
        50,
        seed=1,
        chunk_size=20,
        progress=lambda d, t: calls.append((d, t)),
        duration=0.2,
    )
    assert calls == [(20, 50), (40, 50), (50, 50)]


def test_process_pool_equals_this_process_bit_for_bit():
    local = monte_carlo(HELIX, PDController(), P, 300, perturb=PERTURB, seed=9, **SHORT)
    done = []
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        pooled = monte_carlo(
            HELIX,
            PDController(),
            P,
            300,
            perturb=PERTURB,
            seed=9,
            executor=pool,
            chunk_size=40,
            progress=lambda d, t: done.append(d),
            **SHORT,
        )
        python = monte_carlo(
            HELIX,
            InPython(),
            P,
            20,
            perturb=PERTURB,
            seed=9,
            executor=pool,
            chunk_size=6,
            duration=1.0,
            control_rate=100.0,
        )
    _assert_same_study(local, pooled)
    assert sorted(done) == done and done[-1] == 300 and len(done) == 8
    here = monte_carlo(
        HELIX,
        InPython(),
        P,
        20,
        perturb=PERTURB,
        seed=9,
        chunk_size=6,
        duration=1.0,
        control_rate=100.0,
    )
    _assert_same_study(here, python)


@pytest.mark.parametrize("where", ["here", "threads"])
def test_a_failing_chunk_propagates_with_its_flights_named(where):
    X = {"position_std": 0.01}
    ex = cf.ThreadPoolExecutor(2) if where == "threads" else None
    try:
        with pytest.raises(ValueError, match="bug") as info:
            monte_carlo(
                HELIX,
                Faulty(),
                P,
                40,
                perturb=X,
                seed=4,
                chunk_size=10,
                executor=ex,
                duration=0.2,
                control_rate=100.0,
            )
    finally:
        if ex is not None:
            ex.shutdown()
    notes = " ".join(info.value.__notes__)
    assert "while flying Monte-Carlo chunk" in notes and "(flights " in notes


def test_a_dead_pool_worker_fails_the_study_instead_of_losing_flights():
    ctx = multiprocessing.get_context("spawn")
    with (
        cf.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool,
        pytest.raises(cf.process.BrokenProcessPool) as info,
    ):
        monte_carlo(
            HELIX,
            DiesInAWorker(os.getpid()),
            P,
            20,
            seed=1,
            chunk_size=5,
            executor=pool,
            duration=0.1,
            control_rate=100.0,
        )
    assert "while flying Monte-Carlo chunk" in " ".join(info.value.__notes__)


def test_paths_are_the_first_flights_with_histories():
    res = monte_carlo(
        HELIX, PDController(), P, 60, perturb=PERTURB, seed=3, chunk_size=25, paths=8, **SHORT
    )
    assert res.path_position.shape == (8, 201, 3) and res.time.shape == (201,)
    assert np.array_equal(res.path_index, np.arange(8))
    assert np.array_equal(res.path_position[:, -1], res.final_state[:8, :3])
    assert np.array_equal(res.path_position[:, 0], res.initial_states[:8, :3])
    assert np.allclose(res.reference_position, HELIX.sample(res.time).position, rtol=0, atol=1e-12)
    none = monte_carlo(HELIX, PDController(), P, 5, seed=3, duration=0.1)
    assert none.path_position.shape == (0, 0, 3) and none.time.size == 0


def test_bad_study_options_raise():
    for bad in (0, 100_001, 2.5, True):
        with pytest.raises(InvalidInputError, match="chunk_size"):
            monte_carlo(HELIX, PDController(), P, 2, chunk_size=bad, duration=0.1)
    for bad in (-1, 101, 1.0):
        with pytest.raises(InvalidInputError, match="paths"):
            monte_carlo(HELIX, PDController(), P, 200, paths=bad, duration=0.1)
    with pytest.raises(InvalidInputError, match="at most `n`=2"):
        monte_carlo(HELIX, PDController(), P, 2, paths=3, duration=0.1)
    with pytest.raises(InvalidInputError, match="executor"):
        monte_carlo(HELIX, PDController(), P, 2, executor="dask", duration=0.1)
    with pytest.raises(InvalidInputError, match="progress"):
        monte_carlo(HELIX, PDController(), P, 2, progress=3, duration=0.1)


# ---- dask.distributed ---------------------------------------------------------------


def test_dask_cluster_with_a_killed_worker_loses_no_flight():
    distributed = pytest.importorskip(
        "distributed", reason="needs the dask extra: pip install 'quadtraj[dask]'"
    )
    kw = {"control_rate": 500.0, "duration": 4.0}  # chunks long enough to be killed mid-way
    local = monte_carlo(HELIX, PDController(), P, 300, perturb=PERTURB, seed=3, **kw)
    with (
        distributed.LocalCluster(
            n_workers=2,
            processes=True,
            threads_per_worker=1,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = client.run(os.getpid)
        killed = {}

        def kill_a_busy_worker(done, total):  # after the first chunk: kill a worker mid-task
            if killed:
                return
            busy = [(addr, keys) for addr, keys in client.processing().items() if keys]
            addr, keys = busy[0]
            os.kill(pids[addr], signal.SIGKILL)
            killed.update(address=addr, keys=list(keys), done=done)

        dask = monte_carlo(
            HELIX,
            PDController(),
            P,
            300,
            perturb=PERTURB,
            seed=3,
            executor=client.get_executor(),
            chunk_size=15,
            progress=kill_a_busy_worker,
            **kw,
        )
        assert killed["keys"] and killed["done"] < 300
        assert killed["address"] not in client.run(os.getpid)  # that worker is gone
        stories = {
            key: [(s[1], s[2]) for s in cluster.scheduler.story(key)] for key in killed["keys"]
        }
        # A chunk on the killed worker was lost either mid-run (processing -> released) or
        # after it finished, with its result held only there (memory -> released before the
        # client gathered it). Either way dask must have run it again: it entered
        # "processing" more than once, and its last run ended in memory.
        runs = {
            key: [i for i, (_, finish) in enumerate(m) if finish == "processing"]
            for key, m in stories.items()
        }
        rerun = {key: at[-1] for key, at in runs.items() if len(at) >= 2}
        assert rerun, stories  # the kill took at least one chunk down with it ...
        for key, at in rerun.items():  # ... and dask ran it again, to completion
            assert ("processing", "memory") in stories[key][at:], stories[key]
    _assert_same_study(local, dask)


def test_bad_simulation_keywords_and_seeds_raise_before_any_chunk_is_sent():
    class Refusing(cf.Executor):
        def submit(self, fn, /, *args, **kwargs):
            raise AssertionError("a chunk was sent")

    for kw, match in (
        ({"duraton": 1.0}, "unknown keyword 'duraton'"),
        ({"duration": -1.0}, "`duration`"),
        ({"duration": 20.0}, "outside"),
        ({"control_rate": 0}, "`control_rate`"),
    ):
        with pytest.raises(InvalidInputError, match=match):
            monte_carlo(HELIX, PDController(), P, 4, executor=Refusing(), **kw)
    for bad in (-1, 1.5, "1", True):
        with pytest.raises(InvalidInputError, match="`seed`"):
            monte_carlo(HELIX, PDController(), P, 4, seed=bad, duration=0.1)
    rng = np.random.default_rng(8)
    by_generator = monte_carlo(HELIX, PDController(), P, 4, seed=rng, perturb=PERTURB, duration=0.1)
    assert np.array_equal(
        by_generator.initial_states,
        monte_carlo(
            HELIX, PDController(), P, 4, seed=8, perturb=PERTURB, duration=0.1
        ).initial_states,
    )


def test_a_chunk_that_comes_back_as_other_flights_is_an_error():
    from quadtraj.errors import QuadtrajError

    class Mixing(cf.Executor):
        """Answers every chunk with the first chunk's metrics (a broken executor)."""

        first = None

        def submit(self, fn, /, *args, **kwargs):
            fut = cf.Future()
            self.first = self.first or fn(*args, **kwargs)
            fut.set_result(self.first)
            return fut

    with pytest.raises(
        QuadtrajError, match=r"chunk 1 \(flights 10 .. 19\) came back as flights from 0"
    ):
        monte_carlo(
            HELIX, PDController(), P, 30, seed=1, chunk_size=10, executor=Mixing(), duration=0.1
        )
