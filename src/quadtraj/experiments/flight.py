"""The paper's flight experiments (its Section VI-C), one function each.

* :func:`helix_pd`: the near-hover PD controller with the gains of equation (13) on
  the course helix. The paper saw x and y follow the reference and a z error of
  "about 0.1 m" between 5 and 9 s that no tuning removed. The result measures that
  error and carries the evidence for its cause (see :class:`ZErrorEvidence`):
  equation (8) sets the *body* thrust ``u1 = m (g + a_des,3)``, but only
  ``u1 cos(phi) cos(theta)`` of it acts vertically; on the helix the vehicle banks up
  to about 26 degrees for the centripetal acceleration, so the vertical acceleration
  falls short by ``d(t) = (u1 / m) (1 - cos(phi) cos(theta))``, about 1 m/s^2 at
  the fastest point. The z error then obeys ``e'' + k_d e' + k_p e = d(t)`` (exact
  but for the zero-order hold): a tilt-driven forcing that gains only scale, never
  cancel (the static part is ``d / k_p``). Dividing the thrust by ``cos(phi) cos(theta)``
  (``tilt_compensation=True``) removes it.
* :func:`helix_geometric`: the SE(3) controller with flatness feed-forward on the
  same helix.

Both helix flights start **at rest** by default, as the course simulator does: at the
helix's first point, level, with the reference yaw, zero velocity and zero body
rates (:func:`rest_state`). ``start="flat"`` starts instead in the helix's flat state
(its attitude and body rates at t = 0: the rest-to-rest quintic has a non-zero jerk
there, so the flat state turns at about -0.11 rad/s); the two starts differ by a few
millimetres in the tracking errors (the y error most).
* :func:`fly_trajectory`: both controllers on a given trajectory (e.g. the
  minimum-snap trajectory through the paper's hoops).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Self

import numpy as np

from .._checks import describe
from ..control.geometric import GeometricController
from ..control.pd import PDController, PDGains
from ..errors import InvalidInputError
from ..polynomial import PiecewisePolynomial
from ..references import HelixReference, PolynomialReference
from ..sim import SimulationResult, simulate
from ..vehicle.params import PAPER_VEHICLE, VehicleParams
from ..vehicle.rotations import quat_to_rotation

__all__ = [
    "FlightResult",
    "HelixPDResult",
    "TrajectoryFlights",
    "ZErrorEvidence",
    "fly_trajectory",
    "helix_geometric",
    "helix_pd",
]

STARTS = ("rest", "flat")
"""How a helix flight starts: at rest (the course's) or in the reference's flat state."""

Z_ERROR_WINDOW_S = (5.0, 9.0)
"""The interval in which the paper reports the z error, s."""


@dataclass(frozen=True)
class FlightResult:
    """One flight and its tracking numbers.

    Attributes
    ----------
    name : str
        Controller and reference.
    simulation : SimulationResult
        The full time histories.
    max_error_m, rms_error_m, max_error_time_s : ndarray, shape (3,)
        Per axis x, y, z (m, m, s).
    saturation_count : int
        Control periods with a clamped rotor.
    status : str
        ``"completed"``, ``"diverged"`` or ``"crashed"``.
    """

    name: str
    simulation: SimulationResult
    max_error_m: np.ndarray
    rms_error_m: np.ndarray
    max_error_time_s: np.ndarray
    saturation_count: int
    status: str

    @classmethod
    def from_simulation(cls, name: str, sim: SimulationResult, **extra) -> Self:
        m = sim.metrics
        return cls(
            name,
            sim,
            m.max_error_m,
            m.rms_error_m,
            m.max_error_time_s,
            sim.saturation_count,
            sim.status,
            **extra,
        )

    def summary(self) -> dict:
        """JSON-ready numbers (no time histories)."""
        return {
            "name": self.name,
            "status": self.status,
            "max_error_m": self.max_error_m.tolist(),
            "rms_error_m": self.rms_error_m.tolist(),
            "max_error_time_s": self.max_error_time_s.tolist(),
            "saturation_count": self.saturation_count,
        }


@dataclass(frozen=True)
class ZErrorEvidence:
    """Why the PD controller loses height on the helix.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Control instants, s.
    z_error : ndarray, shape (n,)
        Reference minus actual z, m (positive: the vehicle is low).
    tilt : ndarray, shape (n,)
        Angle between body z and world z, rad.
    vertical_deficit : ndarray, shape (n,)
        ``g + a_des,3 - (u1 / m) cos(phi) cos(theta)``: the vertical acceleration
        equation (6) asks for minus what the applied thrust gives, m/s^2. For the
        paper's controller it equals ``(u1 / m) (1 - cos(phi) cos(theta))``, the
        share of the thrust lost to the tilt; with tilt compensation it is ~0.
    predicted_z_error : ndarray, shape (n,)
        The response of ``e'' + k_d e' + k_p e = d(t)`` from rest to that deficit, m.
    prediction_max_mismatch_m : float
        ``max |z_error - predicted_z_error|``, m.
    max_tilt_rad, max_tilt_time_s : float
        Largest tilt and when.
    """

    time: np.ndarray
    z_error: np.ndarray
    tilt: np.ndarray
    vertical_deficit: np.ndarray
    predicted_z_error: np.ndarray
    prediction_max_mismatch_m: float
    max_tilt_rad: float
    max_tilt_time_s: float


@dataclass(frozen=True)
class HelixPDResult(FlightResult):
    """:func:`helix_pd`'s result: a :class:`FlightResult` plus the z-error analysis.

    Attributes
    ----------
    name, simulation, max_error_m, rms_error_m, max_error_time_s, saturation_count, status
        As in :class:`FlightResult`.
    tilt_compensation : bool
        Whether the thrust was divided by ``cos(phi) cos(theta)``.
    z_error_window_s : tuple of 2 floats
        ``(5, 9)``, the paper's interval.
    z_error_window_max_m, z_error_window_mean_m : float
        Largest and mean ``|z error|`` in that interval, m.
    evidence : ZErrorEvidence
    """

    tilt_compensation: bool = False
    z_error_window_s: tuple = Z_ERROR_WINDOW_S
    z_error_window_max_m: float = float("nan")
    z_error_window_mean_m: float = float("nan")
    evidence: ZErrorEvidence | None = None

    def summary(self) -> dict:
        out = super().summary()
        ev = self.evidence
        assert ev is not None  # set by helix_pd, the only constructor
        out.update(
            tilt_compensation=self.tilt_compensation,
            z_error_window_s=list(self.z_error_window_s),
            z_error_window_max_m=self.z_error_window_max_m,
            z_error_window_mean_m=self.z_error_window_mean_m,
            max_tilt_deg=float(np.degrees(ev.max_tilt_rad)),
            max_tilt_time_s=ev.max_tilt_time_s,
            max_vertical_deficit_mps2=float(ev.vertical_deficit.max()),
            prediction_max_mismatch_m=ev.prediction_max_mismatch_m,
        )
        return out


def _z_evidence(
    sim: SimulationResult, gains: PDGains, mass: float, gravity: float
) -> ZErrorEvidence:
    """Tilt, vertical deficit, and the z error the linear error dynamics predict from it."""
    from scipy import signal  # imported here: scipy.signal is slow to import

    R33 = quat_to_rotation(sim.quat_xyzw)[:, 2, 2]
    n = sim.command.shape[0]
    t = sim.time[:n]
    kp, kd = gains.kp_position[2], gains.kd_position[2]
    ep, ev = sim.position_error[:n, 2], sim.velocity_error[:n, 2]
    asked = gravity + sim.desired.acceleration[:n, 2] + kd * ev + kp * ep  # equation (6)
    deficit = asked - sim.wrench[:, 0] / mass * R33[:n]
    system = signal.lti([1.0], [1.0, kd, kp])
    # the deficit is held over each control period: feed it as a staircase
    fine = np.linspace(t[0], sim.time[n], 8 * n + 1)
    held = deficit[np.minimum(np.searchsorted(t, fine, side="right") - 1, n - 1)]
    _, y, _ = signal.lsim(system, held, fine)
    predicted = np.interp(sim.time, fine, y)
    tilt = np.arccos(np.clip(R33, -1.0, 1.0))
    i = int(np.argmax(tilt))
    z_err = sim.position_error[:, 2]
    return ZErrorEvidence(
        sim.time,
        z_err,
        tilt,
        np.append(deficit, deficit[-1]),
        predicted,
        float(np.max(np.abs(z_err - predicted))),
        float(tilt[i]),
        float(sim.time[i]),
    )


def rest_state(reference) -> np.ndarray:
    """At rest at the reference's start: its position and yaw, level, still; shape (13,).

    Position (m), zero velocity, the quaternion ``xyzw`` of the start yaw about world
    z, zero body rates: how the course simulator starts its flights.
    """
    flat = reference.sample(np.array([reference.start_time]))
    half = 0.5 * float(flat.yaw[0])
    x0 = np.zeros(13)
    x0[:3] = flat.position[0]
    x0[6:10] = [0.0, 0.0, np.sin(half), np.cos(half)]
    return x0


def _initial_state(start: str, reference):
    if start not in STARTS:
        raise InvalidInputError(f"`start` must be one of {STARTS}; got {describe(start)}")
    return rest_state(reference) if start == "rest" else None  # None: the flat state


def helix_pd(
    *,
    tilt_compensation: bool = False,
    gains: PDGains | None = None,
    params: VehicleParams = PAPER_VEHICLE,
    control_rate: float = 500.0,
    reference: HelixReference | None = None,
    start: Literal["rest", "flat"] = "rest",
) -> HelixPDResult:
    """The paper's PD controller on the course helix (Section VI-C, Figs. 8-10).

    Parameters
    ----------
    tilt_compensation : bool, optional
        False (default): the paper's controller exactly. True: thrust divided by
        ``cos(phi) cos(theta)``.
    gains : PDGains, optional
        Default: equation (13).
    params : VehicleParams, optional
        Default: the paper's vehicle.
    control_rate : float, optional
        Hz.
    reference : HelixReference, optional
        Default: the course helix.
    start : {"rest", "flat"}, optional
        At rest, as the course simulator starts (default), or in the helix's flat
        state (see the module notes).

    Returns
    -------
    HelixPDResult
    """
    gains = PDGains() if gains is None else gains
    ctl = PDController(gains, tilt_compensation=tilt_compensation)
    ref = reference or HelixReference()
    sim = simulate(
        ctl, ref, params, control_rate=control_rate, initial_state=_initial_state(start, ref)
    )
    ev = _z_evidence(sim, gains, params.mass, params.gravity)
    lo, hi = Z_ERROR_WINDOW_S
    w = (sim.time >= lo) & (sim.time <= hi)
    zabs = np.abs(sim.position_error[w, 2]) if np.any(w) else np.array([np.nan])
    return HelixPDResult.from_simulation(
        f"{ctl.name} on the course helix",
        sim,
        tilt_compensation=tilt_compensation,
        z_error_window_max_m=float(zabs.max()),
        z_error_window_mean_m=float(zabs.mean()),
        evidence=ev,
    )


def helix_geometric(
    *,
    controller: GeometricController | None = None,
    params: VehicleParams = PAPER_VEHICLE,
    control_rate: float = 500.0,
    reference: HelixReference | None = None,
    start: Literal["rest", "flat"] = "rest",
) -> FlightResult:
    """The geometric SE(3) controller with flatness feed-forward on the course helix.

    Parameters
    ----------
    controller : GeometricController, optional
        The controller (default its default gains).
    params : VehicleParams, optional
        The vehicle (default the paper's).
    control_rate : float, optional
        Controller updates per second, Hz.
    reference : HelixReference, optional
        The helix (default the course's).
    start : {"rest", "flat"}, optional
        As in :func:`helix_pd`.

    Returns
    -------
    FlightResult
        The flight and its tracking numbers.
    """
    ctl = controller or GeometricController()
    ref = reference or HelixReference()
    sim = simulate(
        ctl, ref, params, control_rate=control_rate, initial_state=_initial_state(start, ref)
    )
    return FlightResult.from_simulation(f"{ctl.name} on the course helix", sim)


@dataclass(frozen=True)
class TrajectoryFlights:
    """The controllers flown on one trajectory.

    Attributes
    ----------
    pd : FlightResult
        The paper's PD controller (equation 13 gains), exactly as written.
    pd_tilt : FlightResult
        The PD controller with tilt compensation.
    geometric : FlightResult
        The SE(3) controller with flatness feed-forward.
    """

    pd: FlightResult
    pd_tilt: FlightResult
    geometric: FlightResult

    def summary(self) -> dict:
        """JSON-ready numbers per controller."""
        return {k: getattr(self, k).summary() for k in ("pd", "pd_tilt", "geometric")}


def fly_trajectory(
    trajectory: PiecewisePolynomial,
    *,
    yaw=None,
    params: VehicleParams = PAPER_VEHICLE,
    control_rate: float = 500.0,
    label: str = "trajectory",
) -> TrajectoryFlights:
    """Fly the paper's PD controller (with and without tilt compensation) and the
    geometric controller on ``trajectory``, starting on it.

    The flight ends at the last control instant at or before the trajectory's end.

    Parameters
    ----------
    trajectory : PiecewisePolynomial
        What to fly: x, y, z (m, world ENU), and the yaw (rad) as a fourth axis.
    yaw : float or PiecewisePolynomial, optional
        The yaw of a 3-axis trajectory, as in :class:`~quadtraj.PolynomialReference`.
    params : VehicleParams, optional
        The vehicle (default the paper's).
    control_rate : float, optional
        Controller updates per second, Hz.
    label : str, optional
        Names the trajectory in the flights' names.

    Returns
    -------
    TrajectoryFlights
        One flight per controller.
    """
    ref = PolynomialReference(trajectory, yaw=yaw)
    out = {}
    for key, ctl in (
        ("pd", PDController()),
        ("pd_tilt", PDController(tilt_compensation=True)),
        ("geometric", GeometricController()),
    ):
        sim = simulate(ctl, ref, params, control_rate=control_rate)
        out[key] = FlightResult.from_simulation(f"{ctl.name} on the {label}", sim)
    return TrajectoryFlights(**out)
