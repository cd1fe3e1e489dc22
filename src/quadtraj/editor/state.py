"""The editor's model: one mission, its live plan, and edits applied one at a time.

:class:`EditorState` holds the current :class:`~quadtraj.io.mission_spec.Mission` and its
:class:`Snapshot` (the planned trajectory of the mission's order, optionally the other
of minimum jerk / minimum snap at the same node times, the hoop check and the limit
marks). Every edit builds a new mission (:mod:`.mission_edits`), plans it, and only
then replaces the current one; a refused edit (an invalid value, a failed plan) raises
with the library's message and changes nothing. A lock makes edits from several pages
apply one at a time.

A new version is made in two steps, and the listeners hear of both: first the plan and
its samples (what the page needs to draw the new curve, the quick part), then
the same version with the checks (hoop crossings and margins, limits), which take most
of the time. So the curve can be on screen before the checks are done.

No viser here: this is what the server draws, and what the tests drive directly.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable

import numpy as np

from ..errors import QuadtrajError
from ..io.mission_spec import ORDER_WORDS, Mission, TimingSpec
from ..missions import mission_hoops, plan_mission
from ..planning.allocation import allocate_times
from ..planning.hoops import Hoop, HoopCheck, check_hoops
from ..planning.plan import plan
from ..polynomial import PiecewisePolynomial
from . import mission_edits as edits
from .limits import LimitMarks, find_limits_checker

__all__ = ["EditorState", "Snapshot"]

#: Points drawn per curve (the trajectory is sampled uniformly in time).
SAMPLES_PER_CURVE = 400

_OTHER = {3: 4, 4: 3}


@dataclasses.dataclass(frozen=True)
class Curve:
    """One planned trajectory and its samples for drawing.

    Attributes
    ----------
    order : int
        Minimised derivative (3 jerk, 4 snap).
    trajectory : PiecewisePolynomial
    cost : float
        The minimum-derivative cost.
    time : ndarray, shape (S,)
        Sample times, s.
    position : ndarray, shape (S, 3)
        Positions, m (world ENU).
    speed : ndarray, shape (S,)
        |velocity|, m/s.
    """

    order: int
    trajectory: PiecewisePolynomial
    cost: float
    time: np.ndarray
    position: np.ndarray
    speed: np.ndarray

    @property
    def name(self) -> str:
        return ORDER_WORDS.get(self.order, f"order {self.order}")

    @classmethod
    def sample(
        cls, order: int, traj: PiecewisePolynomial, cost: float, samples: int = SAMPLES_PER_CURVE
    ) -> Curve:
        t = np.linspace(traj.start_time, traj.end_time, samples)
        pos = traj(t)[:, :3]
        speed = np.linalg.norm(traj(t, 1)[:, :3], axis=1)
        return cls(order, traj, float(cost), t, pos, speed)


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """Everything the page shows for one version of the mission.

    Attributes
    ----------
    version : int
        Increases by one with every accepted edit.
    mission : Mission
    times : ndarray, shape (n,)
        Node times in use, s (given, or from the heuristic or the allocation).
    timing : str
        How they were found.
    curve : Curve
        The mission's own order.
    other : Curve or None
        Minimum jerk for a snap mission and vice versa, at the same node times (None when
        not asked for, or when the mission's constraints do not fit that order).
    hoops : tuple of Hoop
        The hoops with their normals resolved.
    hoop_check : HoopCheck or None
        None also while :attr:`checked` is False.
    limits : LimitMarks or None
        Violations from the limits checker, when one is installed (and checked).
    plan_seconds : float
        Wall time of planning and sampling this version, s.
    checked : bool
        Whether the checks (hoops, limits) have run for this version.
    check_seconds : float
        Wall time of the checks, s (0 until checked).
    """

    version: int
    mission: Mission
    times: np.ndarray
    timing: str
    curve: Curve
    other: Curve | None
    hoops: tuple[Hoop, ...]
    hoop_check: HoopCheck | None
    limits: LimitMarks | None
    plan_seconds: float
    checked: bool = False
    check_seconds: float = 0.0


class EditorState:
    """A mission being edited; thread-safe.

    Parameters
    ----------
    mission : Mission
        The starting mission (validated).
    show_other : bool, optional
        Also plan the other of minimum jerk / minimum snap. Default True.
    limits_checker : callable, optional
        ``checker(trajectory, mission) -> LimitMarks``; default: the library's limits
        check when it is installed (see :mod:`.limits`), else none.

    Raises
    ------
    QuadtrajError
        When the starting mission cannot be planned.
    """

    def __init__(
        self, mission: Mission, *, show_other: bool = True, limits_checker: Callable | None = None
    ) -> None:
        self._lock = threading.RLock()
        self._listeners: list[Callable[[Snapshot], None]] = []
        self.show_other = bool(show_other)
        self._limits = limits_checker if limits_checker is not None else find_limits_checker()
        self.saved_version = 0
        self._snapshot = self._check(self._plan(edits.validated(mission), 0, None))

    # ------------------------------------------------------------ reading
    @property
    def snapshot(self) -> Snapshot:
        """The current version."""
        return self._snapshot

    @property
    def mission(self) -> Mission:
        return self._snapshot.mission

    @property
    def dirty(self) -> bool:
        """Whether the current version differs from the last one saved (or loaded)."""
        return self._snapshot.version != self.saved_version

    def on_change(self, listener: Callable[[Snapshot], None]) -> None:
        """Call ``listener(snapshot)`` twice for every accepted edit (under the edit lock):
        once planned (``snapshot.checked`` False), once checked."""
        self._listeners.append(listener)

    @property
    def lock(self) -> threading.RLock:
        """The edit lock (held while an edit is planned and its listeners run)."""
        return self._lock

    # ------------------------------------------------------------ planning
    def _plan(self, mission: Mission, version: int, previous: Snapshot | None) -> Snapshot:
        start = time.perf_counter()
        order = mission.order
        if mission.timing.mode == "optimize":
            traj, times, cost, timing = self._allocate(mission, previous)
        else:
            planned = plan_mission(mission)
            traj, times, cost, timing = (
                planned.trajectory,
                planned.times,
                planned.cost,
                planned.timing,
            )
        curve = Curve.sample(order, traj, cost)
        other = self._other(mission, times) if self.show_other else None
        if all(h.normal is not None for h in mission.hoops):  # no facing to find
            hoops = tuple(
                Hoop(np.asarray(h.center), np.asarray(h.normal), h.radius) for h in mission.hoops
            )
        else:
            hoops = tuple(mission_hoops(mission, traj))
        return Snapshot(
            version,
            mission,
            np.asarray(times, dtype=float),
            timing,
            curve,
            other,
            hoops,
            None,
            None,
            time.perf_counter() - start,
        )

    def _check(self, snap: Snapshot) -> Snapshot:
        """``snap`` with its hoop check and limit marks."""
        start = time.perf_counter()
        traj = snap.curve.trajectory
        check = check_hoops(traj, snap.hoops) if snap.hoops else None
        limits = self._limits(traj, snap.mission) if self._limits is not None else None
        return dataclasses.replace(
            snap,
            hoop_check=check,
            limits=limits,
            checked=True,
            check_seconds=time.perf_counter() - start,
        )

    def _allocate(self, mission: Mission, previous: Snapshot | None):
        """Eq. 4 allocation, warm-started from the previous durations when they fit."""
        args = mission.allocation_arguments()
        if args["time_weight"] is None:
            args["time_weight"] = 1.0
        initial = None
        if previous is not None and len(previous.times) == len(mission.waypoints):
            d = np.diff(previous.times)
            lo, hi = args["min_duration"], args["max_duration"]
            fits = (lo is None or np.all(d >= lo)) and (hi is None or np.all(d <= hi))
            if args["total_duration"] is not None:
                d = d * args["total_duration"] / d.sum()
                fits = fits and (lo is None or np.all(d >= lo)) and (hi is None or np.all(d <= hi))
            initial = d if fits else None
        res = (
            allocate_times(**args, initial=initial)
            if initial is not None
            else allocate_times(**args)
        )
        return res.trajectory, res.times, res.energy, f"optimized ({res.status})"

    def _other(self, mission: Mission, times) -> Curve | None:
        order = _OTHER.get(mission.order)
        if order is None:
            return None
        args = dataclasses.replace(
            mission, timing=TimingSpec("fixed", times=tuple(times))
        ).plan_arguments()
        args["order"] = order
        try:
            res = plan(**args)
        except QuadtrajError:  # e.g. a fixed jerk has no place in a minimum-jerk plan
            return None
        return Curve.sample(order, res.trajectory, res.cost)

    # ------------------------------------------------------------ editing
    def apply(self, edit: Callable[[Mission], Mission]) -> Snapshot:
        """Apply ``edit(mission) -> new mission``, plan it and make it current.

        An edit that leaves the mission as it is returns the current snapshot (no new
        version). Raises whatever the edit or the plan raises; the state is then unchanged.
        """
        with self._lock:
            old = self._snapshot
            mission = edit(old.mission)
            if mission == old.mission:
                return old
            planned = self._commit(self._plan(mission, old.version + 1, old))
            return self._commit(self._check(planned))

    def replan(self) -> Snapshot:
        """Plan the current mission again as a new version (after :attr:`show_other` changes)."""
        with self._lock:
            old = self._snapshot
            planned = self._commit(self._plan(old.mission, old.version + 1, old))
            return self._commit(self._check(planned))

    def _commit(self, new: Snapshot) -> Snapshot:
        with self._lock:
            self._snapshot = new
            for listener in list(self._listeners):
                listener(new)
            return new

    def set_waypoint(self, i: int, *, position=None, yaw=None, time=None) -> Snapshot:
        """Change waypoint ``i`` (position m, yaw rad, node time s)."""
        return self.apply(
            lambda m: edits.set_waypoint(  # under the lock: current times
                m, i, position=position, yaw=yaw, time=time, current_times=self._snapshot.times
            )
        )

    def insert_waypoint(self, after: int) -> Snapshot:
        return self.apply(lambda m: edits.insert_waypoint(m, after))

    def delete_waypoint(self, i: int) -> Snapshot:
        return self.apply(lambda m: edits.delete_waypoint(m, i))

    def move_waypoint(self, i: int, j: int) -> Snapshot:
        return self.apply(lambda m: edits.move_waypoint(m, i, j))

    def set_times(self, times) -> Snapshot:
        return self.apply(lambda m: edits.set_times(m, times))

    def set_order(self, order) -> Snapshot:
        return self.apply(lambda m: edits.set_order(m, order))

    def allocate(
        self, *, k_tau: float, min_duration=None, max_duration=None, tf: float | None = None
    ) -> Snapshot:
        """Timing by the paper's Eq. 4 from now on (re-allocated after every edit)."""
        t0 = float(self._snapshot.times[0])
        return self.apply(
            lambda m: edits.set_optimize_timing(
                m, k_tau=k_tau, min_duration=min_duration, max_duration=max_duration, t0=t0, tf=tf
            )
        )

    def fix_times(self) -> Snapshot:
        """Freeze the node times in use as fixed times."""
        return self.apply(lambda m: edits.set_times(m, self._snapshot.times))

    def set_hoop(self, j: int, *, center=None, normal=None, radius=None) -> Snapshot:
        known = isinstance(j, int) and 0 <= j < len(self.mission.hoops)
        if normal is None and center is not None and known and self.mission.hoops[j].normal is None:
            normal = self._snapshot.hoops[j].normal  # moving keeps the facing shown
        return self.apply(
            lambda m: edits.set_hoop(m, j, center=center, normal=normal, radius=radius)
        )

    def add_hoop(self, center, radius: float = 0.5) -> Snapshot:
        return self.apply(lambda m: edits.add_hoop(m, center, radius))

    def delete_hoop(self, j: int) -> Snapshot:
        return self.apply(lambda m: edits.delete_hoop(m, j))

    def mark_saved(self, version: int) -> None:
        """Record that ``version`` was written to the mission file."""
        self.saved_version = version
