"""Closed-loop simulation: a fixed-rate controller flying the rigid-body model.

The controller runs at ``control_rate`` (Hz); its commanded wrench goes through the
rotor mixer and clamps (:func:`quadtraj.vehicle.dynamics.actuate`) and is held
constant (zero-order hold) while the model is integrated with classical RK4 in
``integration_step`` steps (default: one step per control period). With a held input
the right-hand side is smooth inside each period, so the integration error is
``O(h^4)``; at the default 500 Hz it is about 1e-13 m over the 12 s course helix (see the
tests, which compare with ``scipy.integrate.solve_ivp`` at rtol 1e-12).

A flight ends early, with a status instead of NaNs, when the state stops being
finite or leaves the stated envelope (``"diverged"``), or goes below
``ground_height`` (``"crashed"``); otherwise its status is ``"completed"``.

:func:`simulate` (:mod:`.single`) flies one vehicle with plain Python floats (no array
allocation in the loop); :func:`simulate_batch` (:mod:`.batch`) flies ``N`` vehicles at
once with numpy arrays of shape ``(N,)`` through the same equations. Both validate
their settings and sample the reference in :mod:`._setup`. The built-in controllers fly
in the compiled core (:mod:`._native`), bit for bit the Python loop's arithmetic; any
other controller runs in the Python loop. :func:`monte_carlo` flies seeded random starts
and keeps only the metrics.
"""

from ._setup import TrackingMetrics
from .attitude import AttitudeHistory, attitude_history
from .batch import BatchSimulationResult, perturbed_initial_states, simulate_batch
from .monte_carlo import MonteCarloResult, monte_carlo
from .single import SimulationResult, simulate

__all__ = [
    "AttitudeHistory",
    "BatchSimulationResult",
    "MonteCarloResult",
    "SimulationResult",
    "TrackingMetrics",
    "attitude_history",
    "monte_carlo",
    "perturbed_initial_states",
    "simulate",
    "simulate_batch",
]
