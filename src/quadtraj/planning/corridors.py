"""Hard linear constraints for all time: safe-flight corridors and derivative boxes.

A minimum-derivative trajectory through fixed waypoints at fixed times is planned as one
sparse quadratic programme over every piece's polynomial coefficients, solved by
clarabel (an interior-point conic solver; optional extra ``quadtraj[qp]``):

* cost: ``sum_i integral (x_i^(r))^2 dt``, exactly (Hilbert-type matrices);
* equalities: the waypoints at both ends of every piece, continuity of the derivatives
  ``1 .. r - 1`` at interior nodes (at the optimum without active inequalities the
  trajectory is ``C^(2r-2)`` and equals :func:`quadtraj.plan`'s), and the end conditions;
* inequalities: on each piece the position lies in its corridor (an axis-aligned
  :class:`Box` or a convex :class:`Polytope` ``A x <= b``), velocity and acceleration
  lie in per-axis boxes, and a node assigned to a hoop crosses its plane within
  ``radius - margin`` of the centre.

Each inequality is imposed on the Bernstein (Bezier) control points of the piece in
normalised time ``s in [0, 1]`` (of each of ``subdivisions`` equal sub-intervals): a
polynomial lies in the convex hull of its control points, so the constraint then holds
for every ``t`` of the piece, not only at samples.
The convex-hull condition is sufficient, not necessary: a trajectory that stays inside
with control points outside is excluded (the price of a guarantee with linear
constraints). The result names the active constraints; a problem with no solution
raises :class:`~quadtraj.InfeasibleError` naming the constraint group (the corridor of a
segment, or a box) whose removal makes it solvable; nothing is relaxed silently.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import as_float_array, readonly, require_increasing, require_positive_int
from ..errors import InfeasibleError, InvalidInputError, NumericalError
from ..polynomial import PiecewisePolynomial
from .problem import parse_order

__all__ = ["Box", "CorridorPlan", "Polytope", "plan_in_corridors"]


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
        eye = np.eye(3)
        return np.vstack([eye, -eye]), np.r_[self.upper, -self.lower]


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
        Interior-point iterations.
    """

    trajectory: PiecewisePolynomial
    cost: float
    active: tuple[str, ...]
    kkt_residual: float
    iterations: int


def _bernstein(n: int) -> np.ndarray:
    """``W`` (n+1, n+1): Bernstein coefficients ``W @ c`` of ``sum_j c_j s^j`` (degree n)."""
    w = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for j in range(k + 1):
            w[k, j] = math.comb(k, j) / math.comb(n, j)
    return w


def _derivative_rows(n: int, k: int, s: float) -> np.ndarray:
    """Row ``a`` with ``a @ c = d^k/ds^k p(s)``."""
    return np.array([math.perm(j, k) * s ** (j - k) if j >= k else 0.0 for j in range(n + 1)])


def _derivative_matrix(n: int, k: int) -> np.ndarray:
    """(n+1-k, n+1): coefficients of ``d^k/ds^k p`` from those of ``p``."""
    d = np.zeros((n + 1 - k, n + 1))
    for j in range(k, n + 1):
        d[j - k, j] = math.perm(j, k)
    return d


class _Builder:
    """Sparse rows of the QP: z holds coefficients in s, index ((i * 3) + d) * (n+1) + j."""

    def __init__(self, m: int, n: int) -> None:
        self.m, self.n, self.w = m, n, n + 1
        self.eq_rows: list = []
        self.eq_b: list = []
        self.in_coo: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.in_b: list = []
        self.in_group: list = []

    def var(self, i: int, d: int) -> int:
        return (i * 3 + d) * self.w

    def eq(self, entries: dict, value: float) -> None:
        self.eq_rows.append(entries)
        self.eq_b.append(value)

    def ineq_block(
        self, rows: np.ndarray, i: int, axes_coef: np.ndarray, b: np.ndarray, group: str
    ):
        """``sum_d axes_coef[f, d] * (rows @ c_{i,d}) <= b[f]`` for every row and face f."""
        nf, nr = axes_coef.shape[0], rows.shape[0]
        # values (face, row, axis, coefficient) and their column indices
        vals = axes_coef[:, None, :, None] * rows[None, :, None, :]
        cols = np.broadcast_to(
            (self.var(i, 0) + np.arange(3)[:, None] * self.w + np.arange(self.w)[None, :]),
            vals.shape,
        )
        first = len(self.in_b)
        row_ids = np.broadcast_to((first + np.arange(nf * nr)).reshape(nf, nr, 1, 1), vals.shape)
        keep = vals != 0.0
        self.in_coo.append((row_ids[keep], cols[keep], vals[keep]))
        self.in_b.extend(np.repeat(b, nr).tolist())
        self.in_group.extend([group] * (nf * nr))


def _sparse(rows: list[dict], ncols: int):
    from scipy.sparse import csc_matrix

    r, c, v = [], [], []
    for k, entries in enumerate(rows):
        for j, val in entries.items():
            r.append(k)
            c.append(j)
            v.append(val)
    return csc_matrix((v, (r, c)), shape=(len(rows), ncols))


def _coo(blocks, nrows: int, ncols: int):
    from scipy.sparse import csc_matrix

    if not blocks:
        return csc_matrix((nrows, ncols))
    r, c, v = (np.concatenate(parts) for parts in zip(*blocks, strict=True))
    return csc_matrix((v, (r, c)), shape=(nrows, ncols))


def _cost_matrix(m: int, n: int, r: int, durations: np.ndarray):
    """Upper triangle of ``P`` (2 x the cost) over z, sparse; per piece ``T^(1-2r) Q``."""
    from scipy.sparse import block_diag

    q = np.zeros((n + 1, n + 1))
    for j in range(r, n + 1):
        for k in range(r, n + 1):
            q[j, k] = math.perm(j, r) * math.perm(k, r) / (j + k - 2 * r + 1)
    blocks = [2.0 * durations[i] ** (1 - 2 * r) * q for i in range(m) for _ in range(3)]
    return block_diag(blocks, format="csc"), q


def _equalities(b: _Builder, w, r: int, dur, start: str, end: str, hoops: dict) -> None:
    m, n = b.m, b.n
    for i in range(m):
        for d in range(3):
            v = b.var(i, d)
            if i not in hoops:
                b.eq({v: 1.0}, w[i, d])
            if i + 1 not in hoops:
                b.eq({v + j: 1.0 for j in range(n + 1)}, w[i + 1, d])
    for node, (hoop, _) in hoops.items():  # a free node: continuous, in the hoop's plane
        for d in range(3):
            entries = {b.var(node - 1, d) + j: 1.0 for j in range(n + 1)}
            entries[b.var(node, d)] = -1.0
            b.eq(entries, 0.0)
        b.eq(
            {b.var(node, d): float(hoop.normal[d]) for d in range(3) if hoop.normal[d]},
            float(hoop.normal @ hoop.center),
        )
    for i in range(m - 1):  # continuity of derivatives 1 .. r-1 in t at node i+1
        for k in range(1, r):
            left, right = (
                _derivative_rows(n, k, 1.0) / dur[i] ** k,
                _derivative_rows(n, k, 0.0) / dur[i + 1] ** k,
            )
            for d in range(3):
                entries = {b.var(i, d) + j: c for j, c in enumerate(left) if c}
                entries.update({b.var(i + 1, d) + j: -c for j, c in enumerate(right) if c})
                b.eq(entries, 0.0)
    for where, spec, i, s in (("start", start, 0, 0.0), ("end", end, m - 1, 1.0)):
        if spec not in ("rest", "free"):
            raise InvalidInputError(f"`{where}` must be 'rest' or 'free' here; got {spec!r}")
        if spec == "rest":
            for k in range(1, r):
                row = _derivative_rows(n, k, s)
                for d in range(3):
                    b.eq({b.var(i, d) + j: c for j, c in enumerate(row) if c}, 0.0)


def _control_point_rows(n: int, k: int, parts: int) -> np.ndarray:
    """Rows mapping a piece's coefficients to the control points of its k-th s-derivative
    on each of ``parts`` equal sub-intervals, shape (parts * (n + 1 - k), n + 1)."""
    from .limit_polynomials import split_matrices

    deriv = _derivative_matrix(n, k)
    bern = _bernstein(n - k)
    return np.vstack([bern @ sub @ deriv for sub in split_matrices(n + 1 - k, parts)])


#: Sides of the polygon inscribed in a hoop's disc (radius minus margin).
HOOP_POLYGON_SIDES = 16


def _hoop_rows(b: _Builder, hoops: dict) -> None:
    """The node inside the regular polygon inscribed in the disc of radius ``R - margin``."""
    k = HOOP_POLYGON_SIDES
    first = np.zeros((1, b.w))
    first[0, 0] = 1.0  # the piece's position at s = 0
    for node, (hoop, margin) in hoops.items():
        e1, e2 = hoop.basis
        ang = 2 * np.pi * np.arange(k) / k
        faces = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
        rho = (hoop.radius - margin) * np.cos(np.pi / k)
        b.ineq_block(first, node, faces, faces @ hoop.center + rho, f"hoop[{node}]")


def _inequalities(b: _Builder, corridors, vbox, abox, dur: np.ndarray, parts: int) -> None:
    n = b.n
    w_pos = _control_point_rows(n, 0, parts)
    eye = np.eye(3)
    for i in range(b.m):
        if corridors is not None and corridors[i] is not None:
            a, rhs = corridors[i].halfspaces()
            b.ineq_block(w_pos, i, a, rhs, f"corridor[{i}]")
        for k, box, name in ((1, vbox, "velocity_box"), (2, abox, "acceleration_box")):
            if box is not None:
                rows = _control_point_rows(n, k, parts) / dur[i] ** k
                b.ineq_block(rows, i, np.vstack([eye, -eye]), np.r_[box, box], f"{name}[{i}]")


def _check_hoop_nodes(hoop_nodes, n: int) -> dict:
    from .hoops import Hoop

    if hoop_nodes is None:
        return {}
    out = {}
    for node, spec in dict(hoop_nodes).items():
        if isinstance(node, bool) or not isinstance(node, int | np.integer) or not 0 < node < n - 1:
            raise InvalidInputError(
                f"`hoop_nodes` keys must be interior node indices 1 .. {n - 2}; got {node!r}"
            )
        hoop, margin = spec if isinstance(spec, tuple) else (spec, 0.0)
        if not isinstance(hoop, Hoop):
            raise InvalidInputError(
                f"`hoop_nodes[{node}]` must be a Hoop or (Hoop, margin); got {spec!r}"
            )
        margin = float(as_float_array(f"hoop_nodes[{node}] margin", margin, ndim=0))
        if not 0 <= margin < hoop.radius:
            raise InvalidInputError(
                f"`hoop_nodes[{node}]` margin must lie in [0, radius={hoop.radius!r}); got {margin!r}"
            )
        out[int(node)] = (hoop, margin)
    return out


def _check_corridors(corridors, m: int, w: np.ndarray, free: set):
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
        if c is not None:
            a, rhs = c.halfspaces()
            for node in {i, i + 1} - free:
                excess = a @ w[node] - rhs
                if np.any(excess > 1e-12 * (1 + np.abs(rhs))):
                    raise InfeasibleError(
                        f"waypoint {node} {w[node].tolist()} lies outside corridor[{i}] (face "
                        f"{int(np.argmax(excess))} by {float(excess.max()):.3g} m): segment {i} "
                        "cannot start or end there"
                    )
    return corridors


def _box(name: str, value):
    if value is None:
        return None
    box = as_float_array(name, value, shape=(3,))
    if np.any(box <= 0):
        raise InvalidInputError(f"`{name}` must hold 3 positive numbers; got {box.tolist()}")
    return box


def _import_clarabel():
    try:
        import clarabel
    except ImportError as exc:  # pragma: no cover - clarabel is a dependency of the qp extra
        raise ImportError(
            "corridor planning needs the clarabel QP solver: pip install 'quadtraj[qp]' "
            "(or pip install clarabel)"
        ) from exc
    return clarabel


def _solve_qp(P, A_eq, b_eq, A_in, b_in):
    """clarabel on ``min z^T P z / 2`` s.t. ``A_eq z = b_eq``, ``A_in z <= b_in``."""
    from scipy.sparse import vstack

    clarabel = _import_clarabel()
    A = vstack([A_eq, A_in], format="csc")
    b = np.r_[b_eq, b_in]
    cones = [clarabel.ZeroConeT(A_eq.shape[0])]
    if A_in.shape[0]:
        cones.append(clarabel.NonnegativeConeT(A_in.shape[0]))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    from scipy.sparse import triu

    solver = clarabel.DefaultSolver(
        triu(P, format="csc"), np.zeros(P.shape[0]), A, b, cones, settings
    )
    return solver.solve(), A, b


def kkt_residuals(P, A, b, n_eq: int, x: np.ndarray, z: np.ndarray) -> float:
    """Largest relative KKT residual of ``min x^T P x / 2, A x + s = b, s in {0}^n_eq x R+``.

    Stationarity ``P x + A^T z = 0``, primal feasibility, dual feasibility ``z_in >= 0`` and
    complementarity ``z_in * s_in = 0``, each relative to the data's scale.
    """
    s = b - A @ x
    px = P @ x
    stat = np.abs(px + A.T @ z).max() / max(1.0, np.abs(px).max(), np.abs(A.T @ z).max())
    scale_b = max(1.0, np.abs(b).max())
    prim = max(np.abs(s[:n_eq]).max(initial=0.0), (-s[n_eq:]).max(initial=0.0)) / scale_b
    dual = max(0.0, (-z[n_eq:]).max(initial=0.0)) / max(1.0, np.abs(z).max())
    comp = np.abs(z[n_eq:] * s[n_eq:]).max(initial=0.0) / max(1.0, np.abs(z).max() * scale_b)
    return float(max(stat, prim, dual, comp))


def _build(w, dur, r, corridors, vbox, abox, start, end, parts, hoops):
    m, n = dur.size, 2 * r - 1
    b = _Builder(m, n)
    _equalities(b, w, r, dur, start, end, hoops)
    _inequalities(b, corridors, vbox, abox, dur, parts)
    _hoop_rows(b, hoops)
    ncols = m * 3 * (n + 1)
    P, _ = _cost_matrix(m, n, r, dur)
    return (
        b,
        P,
        _sparse(b.eq_rows, ncols),
        np.array(b.eq_b),
        _coo(b.in_coo, len(b.in_b), ncols),
        np.array(b.in_b),
    )


#: Largest relative KKT residual accepted from the interior-point solve.
KKT_LIMIT = 1e-5
#: Single constraint groups tried when naming the cause of an infeasible problem.
MAX_NAMING_SOLVES = 60


def _solvable_without(args, drop) -> bool:
    """Whether the problem has a solution with the groups for which ``drop(group)`` is true removed."""
    b, P, Ae, be, Ai, bi = _build(*args)
    keep = np.array([not drop(g) for g in b.in_group], bool)
    sol, _, _ = _solve_qp(P, Ae, be, Ai[keep], bi[keep])
    return str(sol.status).split(".")[-1] in ("Solved", "AlmostSolved")


def _name_infeasible(args, groups) -> str:
    """The first constraint group (or kind) whose removal makes the problem solvable."""

    def key(g: str):
        return g.split("[")[0], int(g.split("[")[1][:-1])

    ordered = sorted(groups, key=key)
    for g in ordered[:MAX_NAMING_SOLVES]:
        if _solvable_without(args, lambda x, g=g: x == g):
            return f"{g.replace('[', ' of segment ').rstrip(']')}"
    for kind in dict.fromkeys(key(g)[0] for g in ordered):
        if _solvable_without(args, lambda x, kind=kind: x.startswith(kind + "[")):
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
        The minimised derivative r (pieces of degree 2r - 1).
    corridors : sequence of Box, Polytope or None, optional
        One per segment: the region its positions must stay in (None: unconstrained).
    velocity_box, acceleration_box : array_like of 3 floats, optional
        Per-axis bounds ``|x_d'| <= v_d``, ``|x_d''| <= a_d`` for all time (m/s, m/s^2).
    start, end : {"rest", "free"}, optional
        End conditions (derivatives 1 .. r-1 zero, or free).
    subdivisions : int, optional
        Each piece's control points are taken on this many equal sub-intervals (1 .. 16,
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
    w = as_float_array("waypoints", waypoints, shape=(None, 3))
    t = as_float_array("times", times, shape=(w.shape[0],))
    if w.shape[0] < 2:
        raise InvalidInputError(f"`waypoints` must hold at least 2 points; got {w.shape[0]}")
    require_increasing("times", t)
    r = parse_order(order)
    dur = np.diff(t)
    corridors = _check_corridors(corridors, dur.size, w, set(hoop_nodes or ()))
    vbox, abox = _box("velocity_box", velocity_box), _box("acceleration_box", acceleration_box)
    parts = require_positive_int("subdivisions", subdivisions)
    if parts > 16:
        raise InvalidInputError(f"`subdivisions` must be at most 16; got {subdivisions!r}")
    hoops = _check_hoop_nodes(hoop_nodes, w.shape[0])
    args = (w, dur, r, corridors, vbox, abox, start, end, parts, hoops)
    b, P, Ae, be, Ai, bi = _build(*args)
    sol, A, rhs = _solve_qp(P, Ae, be, Ai, bi)
    status = str(sol.status).split(".")[-1]
    if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        culprit = _name_infeasible(args, set(b.in_group))
        raise InfeasibleError(f"no trajectory meets the constraints: {culprit} cannot be met")
    if status not in ("Solved", "AlmostSolved"):
        raise NumericalError(f"the corridor QP ended with status {status}")
    x, z = np.array(sol.x), np.array(sol.z)
    residual = kkt_residuals(P, A, rhs, Ae.shape[0], x, z)
    if not np.all(np.isfinite(x)) or residual > KKT_LIMIT:
        raise NumericalError(f"the corridor QP's KKT residual is {residual:.3g} (status {status})")
    slack = bi - Ai @ x
    zin = z[Ae.shape[0] :]
    tight = (slack <= 1e-7 * (1 + np.abs(bi))) & (
        zin > 1e-9 * max(1.0, np.abs(zin).max(initial=0.0))
    )
    active = tuple(dict.fromkeys(g for g, on in zip(b.in_group, tight, strict=True) if on))
    m, n = dur.size, 2 * r - 1
    coef = (
        x.reshape(m, 3, n + 1).transpose(0, 2, 1)
        / dur[:, None, None] ** np.arange(n + 1)[None, :, None]
    )
    traj = PiecewisePolynomial(t, coef)
    return CorridorPlan(traj, float(0.5 * x @ (P @ x)), active, residual, int(sol.iterations))
