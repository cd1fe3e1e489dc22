"""Hard linear constraints for all time: safe-flight corridors and derivative boxes.

A minimum-derivative trajectory through fixed waypoints at fixed times is planned as one
sparse quadratic programme over every segment's polynomial coefficients, solved by
clarabel (an interior-point conic solver; optional extra ``quadtraj[qp]``):

* cost: ``sum_i integral (x_i^(r))^2 dt``, exactly (Hilbert-type matrices);
* equalities: the waypoints at both ends of every segment, continuity of the derivatives
  ``1 .. r - 1`` at interior nodes (at the optimum without active inequalities the
  trajectory is ``C^(2r-2)`` and equals :func:`quadtraj.plan`'s), and the end conditions;
* inequalities: on each segment the position lies in its corridor (an axis-aligned
  :class:`Box` or a convex :class:`Polytope` ``A x <= b``), velocity and acceleration
  lie in per-axis boxes, and a node assigned to a hoop crosses its plane within
  ``radius - margin`` of the centre.

Each inequality is imposed on the Bernstein (Bezier) control points of the segment in
normalised time ``s in [0, 1]`` (of each of ``subdivisions`` equal sub-intervals): a
polynomial lies in the convex hull of its control points, so the constraint then holds
for every ``t`` of the segment, not only at samples.
It is solved in the nodes' free derivatives, with the equalities built in, by
constraint generation (:mod:`quadtraj.planning.corridor_qp`): the same optimum.
The convex-hull condition is sufficient, not necessary: a trajectory that stays inside
with control points outside is excluded (the price of a guarantee with linear
constraints). The result names the active constraints; a problem with no solution
raises :class:`~quadtraj.InfeasibleError` naming the constraint group (the corridor of a
segment, or a box) whose removal makes it solvable; nothing is relaxed silently.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, describe, readonly, require_increasing, require_positive_int
from ..errors import InfeasibleError, InvalidInputError, NumericalError
from ..polynomial import PiecewisePolynomial
from .corridor_qp import ReducedQP, coefficients, cost, kkt_residual, node_map, reduce, solve
from .corridor_rows import RowBlocks, control_point_rows
from .problem import parse_order

__all__ = ["Box", "CorridorPlan", "Polytope", "plan_in_corridors"]


_BOX_NORMALS = np.vstack([np.eye(3), -np.eye(3)])


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``lower <= x <= upper`` (m, world ENU).

    Parameters
    ----------
    lower, upper : array_like, shape (3,)
        The corners, metres, world ENU; ``lower < upper`` on every axis.
    """

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lo = as_float_array("lower", self.lower, shape=(3,)).copy()
        hi = as_float_array("upper", self.upper, shape=(3,)).copy()
        if np.any(lo >= hi):
            raise InvalidInputError(
                f"a Box needs lower < upper on every axis; got {lo.tolist()}, {hi.tolist()}"
            )
        object.__setattr__(self, "lower", readonly(lo))
        object.__setattr__(self, "upper", readonly(hi))

    def halfspaces(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with ``A x <= b``, shape (6, 3) and (6,)."""
        return _BOX_NORMALS.copy(), np.concatenate([self.upper, -self.lower])


@dataclass(frozen=True)
class Polytope:
    """A convex polytope ``A x <= b`` (m, world ENU).

    Parameters
    ----------
    A : array_like, shape (k, 3)
        Outward face normals, one row per face (any non-zero length), k >= 1.
    b : array_like, shape (k,)
        Offsets: ``A[i] @ x <= b[i]`` inside, metres times the row's length.
    """

    A: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        a = as_float_array("A", self.A, shape=(None, 3)).copy()
        b = as_float_array("b", self.b, shape=(a.shape[0],)).copy()
        if a.shape[0] == 0 or np.any(np.linalg.norm(a, axis=1) == 0):
            raise InvalidInputError("a Polytope needs at least one face and no zero row in `A`")
        object.__setattr__(self, "A", readonly(a))
        object.__setattr__(self, "b", readonly(b))

    def halfspaces(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with ``A x <= b``."""
        return self.A, self.b


@dataclass(frozen=True)
class CorridorPlan:
    """The result of :func:`plan_in_corridors`.

    Attributes
    ----------
    trajectory : PiecewisePolynomial
        The constrained minimum-derivative trajectory (3 axes, m).
    cost : float
        Its cost ``sum integral (x^(r))^2 dt``.
    active : tuple of str
        Constraint groups with at least one active control-point constraint:
        ``"corridor[i]"``, ``"velocity_box[i]"``, ``"acceleration_box[i]"`` (segment i),
        ``"hoop[j]"`` (node j on its hoop's rim polygon).
    kkt_residual : float
        Largest of the relative stationarity, primal and complementarity residuals of
        the returned primal-dual point.
    iterations : int
        Interior-point iterations, summed over the rounds.
    rounds : int
        clarabel solves: the QP is solved with the control-point rows that the previous
        solution violates added each round (0: the unconstrained optimum violates none).
    """

    trajectory: PiecewisePolynomial
    cost: float
    active: tuple[str, ...]
    kkt_residual: float
    iterations: int
    rounds: int = 1


#: Sides of the polygon inscribed in a hoop's disc (radius minus margin).
HOOP_POLYGON_SIDES = 16


def _rows(nodes, faces, vbox, abox, dur: np.ndarray, parts: int, hoops: dict) -> RowBlocks:
    """Every inequality, as control-point rows in node-data space (one pass per kind).

    ``faces`` are the corridors' faces from :func:`_check_corridors` (or None).
    """
    r, m = nodes.order, dur.size
    blocks = RowBlocks(r)
    if faces is not None:
        normals, rhs, segments = faces
        placed, codes = np.unique(segments, return_inverse=True)
        blocks.add_faces(
            control_point_rows(r, 0, parts),
            normals,
            rhs,
            segments,
            nodes.factors[segments],
            [f"corridor[{i}]" for i in placed],
            codes,
        )
    signs = np.vstack([np.eye(3), -np.eye(3)])
    for k, box, name in ((1, vbox, "velocity_box"), (2, abox, "acceleration_box")):
        if box is None or k > 2 * r - 1:  # a derivative of degree < 0 is zero: nothing to bound
            continue
        segments = np.repeat(np.arange(m), 6)
        blocks.add_faces(
            control_point_rows(r, k, parts),
            np.tile(signs, (m, 1)),
            np.tile(np.r_[box, box], m),
            segments,
            nodes.factors[segments] / dur[segments, None, None] ** k,
            [f"{name}[{i}]" for i in range(m)],
            segments,
        )
    for node, (hoop, margin) in sorted(hoops.items()):  # inside the inscribed polygon
        e1, e2 = hoop.basis
        ang = 2 * np.pi * np.arange(HOOP_POLYGON_SIDES) / HOOP_POLYGON_SIDES
        faces = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
        rho = (hoop.radius - margin) * np.cos(np.pi / HOOP_POLYGON_SIDES)
        blocks.add_node_faces(node, faces, faces @ hoop.center + rho, f"hoop[{node}]")
    return blocks


def _check_hoop_nodes(hoop_nodes, n: int) -> dict:
    from .hoops import Hoop

    if hoop_nodes is None:
        return {}
    out = {}
    for node, spec in dict(hoop_nodes).items():
        if isinstance(node, bool) or not isinstance(node, int | np.integer) or not 0 < node < n - 1:
            raise InvalidInputError(
                f"`hoop_nodes` keys must be interior node indices 1 .. {n - 2}; got {describe(node)}"
            )
        hoop, margin = spec if isinstance(spec, tuple) else (spec, 0.0)
        if not isinstance(hoop, Hoop):
            raise InvalidInputError(
                f"`hoop_nodes[{node}]` must be a Hoop or (Hoop, margin); got {describe(spec)}"
            )
        margin = float(as_float_array(f"hoop_nodes[{node}] margin", margin, ndim=0))
        if not 0 <= margin < hoop.radius:
            raise InvalidInputError(
                f"`hoop_nodes[{node}]` margin must lie in [0, radius={describe(hoop.radius)}); got {describe(margin)}"
            )
        out[int(node)] = (hoop, margin)
    return out


def _check_corridors(corridors, m: int, w: np.ndarray, free: set):
    """The corridors' faces ``(normals (F, 3), offsets (F,), segment (F,))``, or None.

    Raises when a fixed waypoint lies outside a corridor of a segment it ends.
    """
    if corridors is None:
        return None
    if not isinstance(corridors, Sequence) or len(corridors) != m:
        raise InvalidInputError(
            f"`corridors` must hold one Box, Polytope or None per segment ({m})"
        )
    for i, c in enumerate(corridors):
        if c is not None and not isinstance(c, Box | Polytope):
            raise InvalidInputError(
                f"`corridors[{i}]` must be a Box, a Polytope or None; got {type(c).__name__}"
            )
    placed = [i for i, c in enumerate(corridors) if c is not None]
    if not placed:
        return None
    faces, rhs, segment = _halfspaces([corridors[i] for i in placed], placed)
    fixed = np.ones(m + 1, bool)
    fixed[list(free)] = False
    for node in sorted({int(n) for e in (0, 1) for n in _outside(faces, rhs, segment, w, e)}):
        for i in (node - 1, node):  # the segment ending there first, then the one starting
            on = segment == i
            if 0 <= i < m and fixed[node] and on.any():
                excess = faces[on] @ w[node] - rhs[on]
                if np.any(excess > 1e-12 * (1 + np.abs(rhs[on]))):
                    raise InfeasibleError(
                        f"waypoint {node} {w[node].tolist()} lies outside corridor[{i}] (face "
                        f"{int(np.argmax(excess))} by {float(excess.max()):.3g} m): segment {i} "
                        "cannot start or end there"
                    )
    return faces, rhs, segment


def _halfspaces(regions: list, placed: list[int]):
    """Every face ``(normals (F, 3), offsets (F,), segment (F,))`` of the regions; boxes
    stacked in one pass (their six faces each)."""
    if all(isinstance(c, Box) for c in regions):
        upper, lower = np.array([c.upper for c in regions]), np.array([c.lower for c in regions])
        rhs = np.hstack([upper, -lower]).ravel()  # per box: upper bounds, then -lower
        return np.tile(_BOX_NORMALS, (len(regions), 1)), rhs, np.repeat(placed, 6)
    spaces = [c.halfspaces() for c in regions]
    faces, rhs = np.concatenate([a for a, _ in spaces]), np.concatenate([b for _, b in spaces])
    return faces, rhs, np.repeat(placed, [a.shape[0] for a, _ in spaces])


def _outside(faces, rhs, segment, w, end: int) -> np.ndarray:
    """Nodes at ``end`` (0: start, 1: end) of a segment outside one of its corridor's faces."""
    node = segment + end
    excess = np.einsum("fd,fd->f", faces, w[node]) - rhs
    return np.unique(node[excess > 1e-12 * (1 + np.abs(rhs))])


def _box(name: str, value):
    if value is None:
        return None
    box = as_float_array(name, value, shape=(3,))
    if np.any(box <= 0):
        raise InvalidInputError(f"`{name}` must hold 3 positive numbers; got {box.tolist()}")
    return box


#: Largest relative KKT residual accepted from the interior-point solve.
KKT_LIMIT = 1e-5
#: Single constraint groups tried when naming the cause of an infeasible problem.
MAX_NAMING_SOLVES = 60


def _solvable(qp: ReducedQP, keep: np.ndarray) -> bool:
    """Whether the problem has a solution with only the rows ``keep``."""
    return solve(qp, keep).status in ("Solved", "AlmostSolved")


def _name_infeasible(qp: ReducedQP) -> str:
    """The first constraint group (or kind) whose removal makes the problem solvable."""

    def key(code: int):
        name = qp.names[code]
        return name.split("[")[0], int(name.split("[")[1][:-1])

    ordered = sorted(range(len(qp.names)), key=key)
    for code in ordered[:MAX_NAMING_SOLVES]:
        if _solvable(qp, qp.group != code):
            return qp.names[code].replace("[", " of segment ").rstrip("]")
    for kind in dict.fromkeys(key(c)[0] for c in ordered):
        codes = [c for c in ordered if key(c)[0] == kind]
        if _solvable(qp, ~np.isin(qp.group, codes)):
            return f"the {kind} (on several segments together)"
    return "the corridors and boxes together"


def plan_in_corridors(
    waypoints,
    times,
    order="snap",
    *,
    corridors: Sequence[Box | Polytope | None] | None = None,
    velocity_box=None,
    acceleration_box=None,
    start: str = "rest",
    end: str = "rest",
    subdivisions: int = 2,
    hoop_nodes=None,
) -> CorridorPlan:
    """The minimum-derivative trajectory that stays in its corridors for all time.

    Parameters
    ----------
    waypoints : array_like, shape (n, 3)
        Positions (m) at the node times.
    times : array_like, shape (n,)
        Strictly increasing node times, s.
    order : {"jerk", "snap"} or int, optional
        The minimised derivative r (segments of degree 2r - 1).
    corridors : sequence of Box, Polytope or None, optional
        One per segment: the region its positions must stay in (None: unconstrained).
    velocity_box, acceleration_box : array_like of 3 floats, optional
        Per-axis bounds ``|x_d'| <= v_d``, ``|x_d''| <= a_d`` for all time (m/s, m/s^2).
    start, end : {"rest", "free"}, optional
        End conditions (derivatives 1 .. r-1 zero, or free).
    subdivisions : int, optional
        Each segment's control points are taken on this many equal sub-intervals (1 .. 16,
        default 2): more sub-intervals bring the convex hull closer to the curve (less
        conservative) at the price of more constraint rows.
    hoop_nodes : mapping of int to Hoop or (Hoop, margin), optional
        Interior nodes whose position is free but must lie in the hoop's plane, within
        ``radius - margin`` of its centre (m): the crossing point is then a hard
        constraint, imposed through the regular polygon of :data:`HOOP_POLYGON_SIDES` sides
        inscribed in that disc. The waypoint rows of these nodes are not used.

    Returns
    -------
    CorridorPlan

    Raises
    ------
    InfeasibleError
        A waypoint outside its segment's corridor, or no trajectory meeting every
        constraint; the message names the segment's corridor or box that cannot be met.
    ImportError
        clarabel is missing (with the install hint).
    """
    w, t, r = _checked_path(waypoints, times, order)
    dur = np.diff(t)
    faces = _check_corridors(corridors, dur.size, w, set(hoop_nodes or ()))
    vbox, abox = _box("velocity_box", velocity_box), _box("acceleration_box", acceleration_box)
    parts = require_positive_int("subdivisions", subdivisions)
    if parts > 16:
        raise InvalidInputError(f"`subdivisions` must be at most 16; got {describe(subdivisions)}")
    hoops = _check_hoop_nodes(hoop_nodes, w.shape[0])
    for where, spec in (("start", start), ("end", end)):
        if spec not in ("rest", "free"):
            raise InvalidInputError(
                f"`{where}` must be 'rest' or 'free' here; got {describe(spec)}"
            )
    nodes = node_map(w, dur, r, start, end, hoops)
    return _solved(reduce(nodes, dur, _rows(nodes, faces, vbox, abox, dur, parts, hoops)), t)


def _checked_path(waypoints, times, order) -> tuple[np.ndarray, np.ndarray, int]:
    """Waypoints (n, 3), strictly increasing times (n,) and the order, checked."""
    w = as_float_array("waypoints", waypoints, shape=(None, 3))
    t = as_float_array("times", times, shape=(w.shape[0],))
    if w.shape[0] < 2:
        raise InvalidInputError(f"`waypoints` must hold at least 2 points; got {w.shape[0]}")
    require_increasing("times", t)
    return w, t, parse_order(order)


def _solved(qp: ReducedQP, t: np.ndarray) -> CorridorPlan:
    """The corridor QP solved, checked (status, KKT residual, finite) and named."""
    sol = solve(qp)
    if sol.status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        culprit = _name_infeasible(qp)
        raise InfeasibleError(f"no trajectory meets the constraints: {culprit} cannot be met")
    if sol.status not in ("Solved", "AlmostSolved"):
        raise NumericalError(f"the corridor QP ended with status {sol.status}")
    residual = kkt_residual(qp, sol.y, sol.z, sol.slack, sol.atz)
    coef = coefficients(qp, sol.y, np.diff(t))
    if not np.all(np.isfinite(coef)) or residual > KKT_LIMIT:
        raise NumericalError(
            f"the corridor QP's KKT residual is {residual:.3g} (status {sol.status})"
        )
    tight = (sol.slack <= 1e-7 * qp.scale) & (sol.z > 1e-9 * max(1.0, sol.z.max(initial=0.0)))
    active = tuple(dict.fromkeys(qp.names[g] for g in qp.group[tight]))
    return CorridorPlan(
        PiecewisePolynomial(t, coef), cost(qp, sol.y), active, residual, sol.iterations, sol.rounds
    )
