"""Edits of a mission as pure functions: a :class:`~quadtraj.io.mission_spec.Mission` in, a new one out.

Every function returns a new, validated mission or raises the same
:class:`~quadtraj.io.mission_spec.MissionError` that loading a file with the edited content
gives (the edit goes through :func:`~quadtraj.io.mission_file.mission_from_dict`), so a
refused edit in the editor reads exactly like the error of the file it would have
written. The input mission is never changed.

Node indices are 0-based. Interior derivative constraints (``derivatives``) travel with
their node when nodes are inserted, deleted or reordered; an edit that would drop one
is refused, never done silently.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np

from .._checks import describe
from ..errors import InvalidInputError
from ..io.mission_file import mission_from_dict, mission_to_dict
from ..io.mission_spec import Mission, MissionError, TimingSpec

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: Largest number of waypoints the editor accepts (a bound on a user-controlled count).
MAX_WAYPOINTS = 500
#: Largest number of hoops the editor accepts.
MAX_HOOPS = 100


def validated(mission: Mission) -> Mission:
    """The mission re-read from its plain structure: every rule of a mission file applies."""
    return mission_from_dict(mission_to_dict(mission), source=mission.source or "<mission>")


def _index(name: str, i, n: int) -> int:
    if n == 0:
        raise InvalidInputError(f"`{name}`: the mission has none; got {name} {describe(i)}")
    if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < n:
        raise InvalidInputError(f"`{name}` must be an integer in [0, {n - 1}]; got {describe(i)}")
    return int(i)


def _fixed(mission: Mission, times) -> TimingSpec:
    t = tuple(float(v) for v in times)
    return TimingSpec("fixed", times=t, t0=t[0] if t else 0.0)


def set_waypoint(
    mission: Mission, i: int, *, position=None, yaw=None, time=None, current_times=None
) -> Mission:
    """Change waypoint ``i``'s position (3 numbers, m), yaw (rad) and/or node time (s).

    A node time needs ``current_times`` (the times in use, shape (n,)) when the
    mission's timing is not ``fixed``; a time different from the one in use makes the
    timing ``fixed`` at those times with the one changed.
    """
    n = len(mission.waypoints)
    i = _index("index", i, n)
    row = list(mission.waypoints[i])
    if position is not None:
        p = np.asarray(position, dtype=float).reshape(-1)
        if p.shape != (3,):
            raise InvalidInputError(f"`position` must be 3 numbers (m); got {describe(position)}")
        row[:3] = p.tolist()
    if yaw is not None:
        if not mission.has_yaw:
            raise InvalidInputError(
                f"`yaw`: the mission's waypoints have no yaw axis; got yaw={describe(yaw)}"
            )
        row[3] = float(yaw)
    rows = list(mission.waypoints)
    rows[i] = tuple(row)
    timing = mission.timing
    if time is not None:
        times = list(_times_in_use(mission, current_times))
        if float(time) != times[i]:  # the same time keeps the timing as it is
            times[i] = float(time)
            timing = _fixed(mission, times)
    return validated(dataclasses.replace(mission, waypoints=tuple(rows), timing=timing))


def _times_in_use(mission: Mission, current_times) -> tuple[float, ...]:
    if mission.timing.mode == "fixed":
        return tuple(mission.timing.times)  # type: ignore[arg-type]  # fixed: times given
    if current_times is None or len(current_times) != len(mission.waypoints):
        raise InvalidInputError(
            f"`current_times` must give the {len(mission.waypoints)} node times in use "
            f"when the timing is {describe(mission.timing.mode)}"
        )
    return tuple(float(t) for t in current_times)


def set_times(mission: Mission, times) -> Mission:
    """Fixed node times (s, strictly increasing, one per waypoint)."""
    return validated(dataclasses.replace(mission, timing=_fixed(mission, np.ravel(times))))


def _shift_derivatives(mission: Mission, mapping) -> MappingProxyType:
    """Interior constraints renumbered by ``mapping(old) -> new``, refusing any lost."""
    out = {}
    for node, spec in mission.derivatives.items():
        new = mapping(node)
        if new is None:
            raise MissionError(
                f"{mission.source or '<mission>'}: derivatives.{node}: waypoints[{node}] has "
                "fixed derivatives; remove them from the mission before deleting the waypoint"
            )
        out[new] = spec
    return MappingProxyType(out)


def _segment_bounds(values, m_new: int, where: int, insert: bool):
    if values is None:
        return None
    v = list(values)
    if insert:  # the split segment's bound serves both halves
        v.insert(where, v[min(where, len(v) - 1)])
    else:
        del v[min(where, len(v) - 1)]
    return tuple(v[:m_new])


def _timing_after(mission: Mission, times, at: int, insert: bool) -> TimingSpec:
    t = mission.timing
    m_new = len(mission.waypoints) - 1 + (1 if insert else -1)
    if t.mode == "fixed":
        return _fixed(mission, times)
    if t.mode == "optimize":
        seg = at if insert else max(at - 1, 0)
        return dataclasses.replace(
            t,
            min_duration=_segment_bounds(t.min_duration, m_new, seg, insert),
            max_duration=_segment_bounds(t.max_duration, m_new, seg, insert),
        )
    return t


def insert_waypoint(mission: Mission, after: int) -> Mission:
    """A new waypoint after node ``after``: half-way to the next, or one step past the last.

    Its node time (fixed timing) is half-way too, or one segment past the end.
    """
    n = len(mission.waypoints)
    if n >= MAX_WAYPOINTS:
        raise InvalidInputError(f"a mission holds at most {MAX_WAYPOINTS} waypoints; got {n}")
    i = _index("after", after, n)
    w = mission.waypoint_array
    fixed = mission.timing.mode == "fixed"
    times = np.array(mission.timing.times if fixed else np.arange(n, dtype=float))
    if i < n - 1:
        row, t = 0.5 * (w[i] + w[i + 1]), 0.5 * (times[i] + times[i + 1])
    else:
        row, t = 2 * w[i] - w[i - 1], 2 * times[i] - times[i - 1]
    rows = [tuple(r) for r in w[: i + 1]] + [tuple(row)] + [tuple(r) for r in w[i + 1 :]]
    new_times = [*times[: i + 1], t, *times[i + 1 :]]
    derivs = _shift_derivatives(mission, lambda k: k + 1 if k > i else k)
    out = dataclasses.replace(
        mission,
        waypoints=tuple(rows),
        derivatives=derivs,
        timing=_timing_after(mission, new_times, i, True),
    )
    return validated(out)


def delete_waypoint(mission: Mission, i: int) -> Mission:
    """Mission without node ``i`` (at least two waypoints stay)."""
    n = len(mission.waypoints)
    i = _index("index", i, n)
    if n <= 2:
        raise InvalidInputError(f"a mission needs at least 2 waypoints; it has {n}")
    times = list(mission.timing.times) if mission.timing.mode == "fixed" else [0.0] * n  # type: ignore[arg-type]
    del times[i]
    rows = mission.waypoints[:i] + mission.waypoints[i + 1 :]
    derivs = _shift_derivatives(mission, lambda k: None if k == i else (k - 1 if k > i else k))
    out = dataclasses.replace(
        mission, waypoints=rows, derivatives=derivs, timing=_timing_after(mission, times, i, False)
    )
    return validated(out)


def move_waypoint(mission: Mission, i: int, j: int) -> Mission:
    """Swap the positions of nodes ``i`` and ``j`` in the order of flight.

    The node times stay where they are (node ``k`` keeps time ``t_k``); the waypoints'
    coordinates and interior constraints move.
    """
    n = len(mission.waypoints)
    i, j = _index("index", i, n), _index("to", j, n)
    rows = list(mission.waypoints)
    rows[i], rows[j] = rows[j], rows[i]
    swap = {i: j, j: i}
    derivs = _shift_derivatives(mission, lambda k: swap.get(k, k))
    return validated(dataclasses.replace(mission, waypoints=tuple(rows), derivatives=derivs))


def set_order(mission: Mission, order) -> Mission:
    """The minimised derivative: "jerk", "snap" or an integer 1..8."""
    data = mission_to_dict(mission)
    data["order"] = order
    return mission_from_dict(data, source=mission.source or "<mission>")


def set_optimize_timing(
    mission: Mission,
    *,
    k_tau: float,
    min_duration: float | None,
    max_duration: float | None,
    t0: float = 0.0,
    tf: float | None = None,
) -> Mission:
    """Timing by the paper's Eq. 4: ``K_tau``, per-segment bounds (s), optional ``tf`` (s)."""
    data = mission_to_dict(mission)
    timing = {"mode": "optimize", "t0": t0, "k_tau": k_tau}
    if min_duration is not None:
        timing["min_duration"] = min_duration
    if max_duration is not None:
        timing["max_duration"] = max_duration
    if tf is not None:
        timing["tf"] = tf
    data["timing"] = timing
    return mission_from_dict(data, source=mission.source or "<mission>")


# ---------------------------------------------------------------------- hoops
def set_hoop(mission: Mission, j: int, *, center=None, normal=None, radius=None) -> Mission:
    """Move (centre, m), rotate (normal) or resize (radius, m) hoop ``j``."""
    j = _index("hoop", j, len(mission.hoops))
    data = mission_to_dict(mission)
    hoop = data["hoops"][j]
    if center is not None:
        hoop["center"] = np.asarray(center, dtype=float).tolist()
    if normal is not None:
        hoop["normal"] = np.asarray(normal, dtype=float).tolist()
    if radius is not None:
        hoop["radius"] = float(radius)
    return mission_from_dict(data, source=mission.source or "<mission>")


def add_hoop(mission: Mission, center, radius: float = 0.5, normal=None) -> Mission:
    """A new hoop at the end of the course."""
    if len(mission.hoops) >= MAX_HOOPS:
        raise InvalidInputError(
            f"a mission holds at most {MAX_HOOPS} hoops; got {len(mission.hoops)}"
        )
    data = mission_to_dict(mission)
    hoop = {"center": np.asarray(center, dtype=float).tolist(), "radius": radius}
    if normal is not None:
        hoop["normal"] = np.asarray(normal, dtype=float).tolist()
    data["hoops"] = [*data.get("hoops", []), hoop]
    return mission_from_dict(data, source=mission.source or "<mission>")


def delete_hoop(mission: Mission, j: int) -> Mission:
    """Mission without hoop ``j``."""
    j = _index("hoop", j, len(mission.hoops))
    data = mission_to_dict(mission)
    del data["hoops"][j]
    if not data["hoops"]:
        del data["hoops"]
    return mission_from_dict(data, source=mission.source or "<mission>")
