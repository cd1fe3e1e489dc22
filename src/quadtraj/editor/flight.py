"""Flying the edited mission: a closed-loop simulation of its current trajectory.

The vehicle, the controller's gains and the simulation settings come from the mission
(:mod:`quadtraj.missions`); the controller type is chosen on the page (the paper's
near-hover PD or the geometric SE(3) controller).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._checks import describe
from ..missions import mission_controller, mission_simulation_options, mission_vehicle
from ..references import PolynomialReference
from ..sim.single import SimulationResult, simulate
from .state import Snapshot

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: Controller choices on the page.
CONTROLLERS = ("pd", "geometric")


@dataclasses.dataclass(frozen=True)
class Flight:
    """A flight of one snapshot's trajectory, ready to play back.

    Attributes
    ----------
    version : int
        The snapshot version flown.
    result : SimulationResult
    error_norm : ndarray, shape (N,)
        |reference - actual position| at each control instant, m.
    wxyz : ndarray, shape (N, 4)
        Attitude as (w, x, y, z) quaternions (the simulator's ``xyzw`` reordered).
    """

    version: int
    result: SimulationResult
    error_norm: np.ndarray
    wxyz: np.ndarray

    @property
    def time(self) -> np.ndarray:
        return self.result.time

    @property
    def position(self) -> np.ndarray:
        return self.result.state[:, :3]

    def summary(self) -> str:
        """Markdown lines: status, max and RMS tracking error per axis."""
        r, m = self.result, self.result.metrics
        fmt = ", ".join
        return (
            f"**{r.controller}** on {r.vehicle}: {r.status} after "
            f"{float(r.time[-1] - r.time[0]):.2f} s  \n"
            f"max error [x, y, z]: [{fmt(f'{v:.3f}' for v in m.max_error_m)}] m  \n"
            f"RMS error [x, y, z]: [{fmt(f'{v:.3f}' for v in m.rms_error_m)}] m  \n"
            f"max |error| {float(self.error_norm.max()):.3f} m"
        )


def fly(snapshot: Snapshot, controller: str = "pd") -> Flight:
    """Simulate the vehicle of ``snapshot.mission`` flying ``snapshot.curve``.

    Parameters
    ----------
    snapshot : Snapshot
    controller : {"pd", "geometric"}
    """
    from ..errors import InvalidInputError

    if controller not in CONTROLLERS:
        raise InvalidInputError(
            f"`controller` must be one of {CONTROLLERS}; got {describe(controller)}"
        )
    mission = snapshot.mission
    params = mission_vehicle(mission)
    ctl = mission_controller(mission, controller)
    reference = PolynomialReference(snapshot.curve.trajectory)
    options = mission_simulation_options(mission, reference, params)
    result = simulate(ctl, reference, params, **options)
    n = len(result.time)
    error = result.desired.position[:n] - result.state[:, :3]
    q = result.state[:, 6:10]
    return Flight(snapshot.version, result, np.linalg.norm(error, axis=1), q[:, [3, 0, 1, 2]])
