"""The corridor QP over the nodes' free derivatives, built in one pass, solved in rounds.

:func:`quadtraj.plan_in_corridors` states its problem over every piece's polynomial
coefficients; this module solves the same problem in fewer unknowns. A piece of order
``r`` is fixed by its Hermite data, the derivatives ``0 .. r-1`` at both ends, so a
trajectory that is ``C^(r-1)`` at every node is fixed by one set of derivatives per node:

* unknowns ``y``: the derivatives ``1 .. r-1`` of each node that no end condition fixes,
  scaled to metres (``tau_j**k x^(k)`` with ``tau_j`` the mean duration of the pieces at
  node j), and the in-plane coordinates ``(u, v)`` of each hoop node (its position is
  ``c + u e1 + v e2``, in the plane by construction);
* the waypoints, the continuity at the nodes and the end conditions hold by construction:
  no equality rows remain;
* the cost is ``sum_i T_i**(1-2r) h_i^T G h_i`` (:func:`~.hermite.hermite_tables`);
* each inequality is a row on the Bernstein control points of one piece, written in
  exact rationals from the Hermite data (:func:`control_point_rows`), rounded once.

Every matrix is built in one vectorised pass over the rows in node-data space and mapped
to ``y`` by one sparse product. The QP is solved by constraint generation: clarabel
solves it with the rows violated at the unconstrained optimum, the rows the solution
violates are added and it is solved again, until no row is violated. The last solution
is optimal for the subset and feasible for every row, hence optimal for the whole
problem, which its KKT residual (the multipliers of the rows left out are zero) checks.
clarabel runs without iterative refinement of its linear solves (its termination tests
do not change); a solve that ends other than "Solved" is repeated with it.
A subset without solution proves the whole problem has none.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from fractions import Fraction
from functools import cache
from typing import Any

import numpy as np

from .hermite import hermite_tables

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: Relative excess (over ``1 + |b|``) above which a row counts as violated.
FEASIBILITY_TOLERANCE = 1e-10
#: Rounds of adding violated rows before all rows are handed to the solver at once.
MAX_ROUNDS = 12


# ---------------------------------------------------------------------- exact rows
def _bernstein_from_hermite(r: int) -> list[list[Fraction]]:
    """(2r, 2r): Bernstein coefficients of a piece from ``h = [p^(i)(0)] + [p^(i)(1)]``."""
    n = 2 * r - 1
    out = [[Fraction(0)] * (2 * r) for _ in range(n + 1)]
    for k in range(r):  # b_k and b_(n-k) from the first k derivatives at each end
        for i in range(k + 1):
            c = Fraction(math.comb(k, i), math.perm(n, i))
            out[k][i] += c
            out[n - k][r + i] += c * (-1) ** i
    return out


def _monomial_from_bernstein(n: int) -> list[list[Fraction]]:
    """(n+1, n+1): ``a_j = C(n, j) sum_{i <= j} (-1)^(j-i) C(j, i) b_i``."""
    return [
        [
            Fraction(math.comb(n, j) * math.comb(j, i) * (-1) ** (j - i)) if i <= j else Fraction(0)
            for i in range(n + 1)
        ]
        for j in range(n + 1)
    ]


def _bernstein_from_monomial(n: int) -> list[list[Fraction]]:
    """(n+1, n+1): ``b_k = sum_{j <= k} C(k, j) / C(n, j) a_j``."""
    return [
        [
            Fraction(math.comb(k, j), math.comb(n, j)) if j <= k else Fraction(0)
            for j in range(n + 1)
        ]
        for k in range(n + 1)
    ]


def _sub_interval(n: int, start: Fraction, width: Fraction) -> list[list[Fraction]]:
    """(n+1, n+1): monomial coefficients of ``p(start + width u)`` in ``u``."""
    return [
        [
            Fraction(math.comb(l, j)) * start ** (l - j) * width**j if l >= j else Fraction(0)
            for l in range(n + 1)
        ]
        for j in range(n + 1)
    ]


def _derivative(n: int, k: int) -> list[list[Fraction]]:
    """(n+1-k, n+1): monomial coefficients of ``d^k/ds^k p``."""
    return [
        [Fraction(math.perm(j, k)) if j == i + k else Fraction(0) for j in range(n + 1)]
        for i in range(n + 1 - k)
    ]


def _mul(a, b):
    return [
        [
            sum((x * y for x, y in zip(row, col, strict=True)), Fraction(0))
            for col in zip(*b, strict=True)
        ]
        for row in a
    ]


@cache
def control_point_rows(r: int, k: int, parts: int) -> np.ndarray:
    """Rows mapping a piece's Hermite data to control points of its k-th s-derivative.

    Parameters
    ----------
    r : int
        Order (pieces of degree ``2r - 1``).
    k : int
        Derivative in normalised time, ``0 <= k <= 2r - 1``.
    parts : int
        Equal sub-intervals of ``[0, 1]``, each with its own control points.

    Returns
    -------
    ndarray, shape (parts * (2r - k), 2r)
        Computed in exact rationals and rounded once, so a control point that depends on
        one end's data only has exact zeros for the other end's. Read-only.
    """
    n = 2 * r - 1
    base = _mul(_derivative(n, k), _mul(_monomial_from_bernstein(n), _bernstein_from_hermite(r)))
    to_bern = _bernstein_from_monomial(n - k)
    width = Fraction(1, parts)
    rows = []
    for p in range(parts):
        rows += _mul(to_bern, _mul(_sub_interval(n - k, p * width, width), base))
    out = np.array([[float(x) for x in row] for row in rows])
    out.flags.writeable = False
    return out


# ---------------------------------------------------------------------- the problem
@dataclass(frozen=True)
class NodeMap:
    """Node data ``d = G y + g0``: ``d[(j * 3 + axis) * r + k] = tau_j**k x^(k)(t_j)``.

    ``factors`` (M, 2, r) turns node data into piece i's Hermite data at its end e:
    ``(T_i / tau_(i+e))**k``.
    """

    G: Any  # scipy.sparse csr, (3 r (M+1), len(y))
    g0: np.ndarray
    factors: np.ndarray
    order: int

    @property
    def num_pieces(self) -> int:
        return self.factors.shape[0]


def node_map(w: np.ndarray, dur: np.ndarray, r: int, start: str, end: str, hoops: dict) -> NodeMap:
    """The unknowns of the reduced problem (see the module notes)."""
    from scipy.sparse import csr_matrix

    m = dur.size
    tau = np.empty(m + 1)
    tau[0], tau[-1] = dur[0], dur[-1]
    tau[1:-1] = 0.5 * (dur[:-1] + dur[1:])
    free = np.ones((m + 1, 3, r), bool)
    free[:, :, 0] = False
    free[0, :, 1:] &= start != "rest"
    free[m, :, 1:] &= end != "rest"
    g0 = np.zeros((m + 1, 3, r))
    g0[:, :, 0] = w
    nfree = int(free.sum())
    rows, cols, vals = [np.flatnonzero(free)], [np.arange(nfree)], [np.ones(nfree)]
    for h, (node, (hoop, _)) in enumerate(sorted(hoops.items())):
        g0[node, :, 0] = hoop.center
        for c, e in enumerate(hoop.basis):  # column u (c = 0) and v (c = 1)
            rows.append((node * 3 + np.arange(3)) * r)
            cols.append(np.full(3, nfree + 2 * h + c))
            vals.append(e)
    nvar = nfree + 2 * len(hoops)
    G = csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(g0.size, nvar),
    )
    factors = (dur[:, None, None] / np.stack([tau[:-1], tau[1:]], axis=1)[:, :, None]) ** np.arange(
        r
    )
    return NodeMap(G, g0.ravel(), factors, r)


def _piece_columns(pieces: np.ndarray, r: int) -> np.ndarray:
    """Node-data indices (len, 3, 2, r) of the Hermite data of the given pieces."""
    node = pieces[:, None, None, None] + np.arange(2)[None, None, :, None]
    return (node * 3 + np.arange(3)[None, :, None, None]) * r + np.arange(r)


@dataclass
class RowBlocks:
    """Inequality rows ``A_nd d <= b`` in node-data space, collected as COO blocks."""

    order: int
    rows: list
    cols: list
    vals: list
    rhs: list
    group: list
    names: list
    count: int = 0

    def add_faces(self, cp, faces, rhs, pieces, factors, names, codes) -> None:
        """``faces[f] . (control point p of piece pieces[f]) <= rhs[f]`` for every p.

        ``cp`` (P, 2r) maps Hermite data to control points, ``factors`` (F, 2, r) is the
        Hermite scaling of each face's piece (times any derivative scale); face f belongs
        to the constraint group ``names[codes[f]]``.
        """
        r, npts = self.order, cp.shape[0]
        f, d = np.nonzero(faces)  # only the axes a face involves (one for a box's faces)
        vals = faces[f, d][:, None, None, None] * cp.reshape(npts, 2, r) * factors[f][:, None]
        cols = _piece_columns(pieces[f], r)[np.arange(f.size), d]  # (K, 2, r)
        ids = (self.count + f[:, None] * npts + np.arange(npts))[:, :, None, None]
        keep = vals != 0.0  # a third: control points that depend on one end's data only
        self.rows.append(np.broadcast_to(ids, vals.shape)[keep])
        self.cols.append(np.broadcast_to(cols[:, None], vals.shape)[keep])
        self.vals.append(vals[keep])
        self.rhs.append(np.repeat(rhs, npts))
        self.group.append(np.repeat(len(self.names) + np.asarray(codes), npts))
        self.names.extend(names)
        self.count += faces.shape[0] * npts

    def add_node_faces(self, node: int, faces: np.ndarray, rhs: np.ndarray, name: str) -> None:
        """``faces[f] . x(t_node) <= rhs[f]`` on a node's position."""
        r, nf = self.order, faces.shape[0]
        self.rows.append(np.repeat(self.count + np.arange(nf), 3))
        self.cols.append(np.tile((node * 3 + np.arange(3)) * r, nf))
        self.vals.append(faces.ravel())
        self.rhs.append(rhs)
        self.group.append(np.full(nf, len(self.names)))
        self.names.append(name)
        self.count += nf


@dataclass(frozen=True)
class ReducedQP:
    """``min y^T P y / 2 + q^T y`` s.t. ``A y <= b``, with the map back to node data.

    ``scale`` (rows,) is ``1 + |b_nd|`` (the row's size before the fixed data moved to
    the right-hand side); ``group`` (rows,) indexes ``names``; ``free`` is the
    unconstrained optimum, or None where ``P`` is singular (then there is no unique one).
    """

    P: Any  # scipy.sparse, as every matrix here
    P_upper: Any
    q: np.ndarray
    A: Any
    b: np.ndarray
    scale: np.ndarray
    group: np.ndarray
    names: list
    nodes: NodeMap
    cost_nd: Any
    free: np.ndarray | None


def _cost(nodes: NodeMap, dur: np.ndarray):
    """``P_nd`` (csr) with ``d^T P_nd d / 2 = sum_i T_i^(1-2r) h_i^T G h_i`` over the axes."""
    from scipy.sparse import csr_matrix

    r, m = nodes.order, dur.size
    f = nodes.factors.reshape(m, 2 * r)
    blocks = (
        2.0
        * dur[:, None, None] ** (1 - 2 * r)
        * f[:, :, None]
        * hermite_tables(r).gram
        * f[:, None, :]
    )
    cols = _piece_columns(np.arange(m), r).reshape(m, 3, 2 * r)
    rr = np.broadcast_to(cols[:, :, :, None], (m, 3, 2 * r, 2 * r))
    cc = np.broadcast_to(cols[:, :, None, :], (m, 3, 2 * r, 2 * r))
    vv = np.broadcast_to(blocks[:, None], (m, 3, 2 * r, 2 * r))
    size = nodes.g0.size
    return csr_matrix((vv.ravel(), (rr.ravel(), cc.ravel())), shape=(size, size))


def _unconstrained(P, q: np.ndarray) -> np.ndarray | None:
    """The solution of ``P y = -q`` by a sparse LU, or None where P is singular."""
    from scipy.sparse.linalg import MatrixRankWarning, spsolve

    if q.size == 0:
        return np.zeros(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MatrixRankWarning)
        with np.errstate(all="ignore"):
            y = np.atleast_1d(spsolve(P.tocsc(), -q))
    ok = np.all(np.isfinite(y)) and np.abs(P @ y + q).max() <= 1e-9 * max(1.0, np.abs(q).max())
    return y if ok else None


def reduce(nodes: NodeMap, dur: np.ndarray, blocks: RowBlocks) -> ReducedQP:
    """Map the node-data problem to the unknowns (two sparse products)."""
    from scipy.sparse import csr_matrix, triu

    size = nodes.g0.size
    if blocks.count:
        a_nd = csr_matrix(
            (
                np.concatenate(blocks.vals),
                (np.concatenate(blocks.rows), np.concatenate(blocks.cols)),
            ),
            shape=(blocks.count, size),
        )
        b_nd, group = np.concatenate(blocks.rhs), np.concatenate(blocks.group)
    else:
        a_nd, b_nd, group = csr_matrix((0, size)), np.zeros(0), np.zeros(0, int)
    G = nodes.G
    cost_nd = _cost(nodes, dur)
    P = (G.T @ cost_nd @ G).tocsc()
    q = G.T @ (cost_nd @ nodes.g0)
    A = (a_nd @ G).tocsr()
    b = b_nd - a_nd @ nodes.g0
    return ReducedQP(
        P=P,
        P_upper=triu(P, format="csc"),
        q=q,
        A=A,
        b=b,
        scale=1.0 + np.abs(b_nd),
        group=group,
        names=blocks.names,
        nodes=nodes,
        cost_nd=cost_nd,
        free=_unconstrained(P, q),
    )


# ---------------------------------------------------------------------- solving
@dataclass(frozen=True)
class QPSolution:
    """``status`` (clarabel's name, or "Solved" without a solve), ``y``, the multipliers
    ``z`` of every row (zero for the rows left out), interior-point iterations, rounds."""

    status: str
    y: np.ndarray
    z: np.ndarray
    iterations: int
    rounds: int


def _import_clarabel():
    try:
        import clarabel
    except ImportError as exc:  # pragma: no cover - clarabel is a dependency of the qp extra
        raise ImportError(
            "corridor planning needs the clarabel QP solver: pip install 'quadtraj[qp]' "
            "(or pip install clarabel)"
        ) from exc
    return clarabel


def _clarabel(qp: ReducedQP, rows: np.ndarray, base: np.ndarray, refine: bool):
    """clarabel on the rows ``rows``, in the step ``y - base``, with or without iterative
    refinement of its linear solves (its termination tests are the same either way)."""
    clarabel = _import_clarabel()
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    settings.iterative_refinement_enable = refine
    a = qp.A[rows]
    cones = [clarabel.NonnegativeConeT(rows.size)] if rows.size else []
    solver = clarabel.DefaultSolver(
        qp.P_upper,
        qp.P @ base + qp.q,
        a.tocsc(),
        qp.b[rows] - a @ base,
        cones,
        settings,
    )
    return solver.solve()


def solve(qp: ReducedQP, allowed: np.ndarray | None = None) -> QPSolution:
    """The QP with the rows ``allowed`` (bool, default all) by constraint generation."""
    allowed = np.ones(qp.b.size, bool) if allowed is None else allowed
    slack_tol = FEASIBILITY_TOLERANCE * qp.scale
    if qp.free is None:  # no unique unconstrained optimum: start from y = 0, no rows
        base, rows = np.zeros(qp.q.size), np.zeros(0, int)
    else:
        base = qp.free
        rows = np.flatnonzero(allowed & (qp.A @ base - qp.b > slack_tol))
        if rows.size == 0:
            return QPSolution("Solved", base, np.zeros(qp.b.size), 0, 0)
    iterations = 0
    for round_ in range(1, MAX_ROUNDS + 2):
        if round_ > MAX_ROUNDS:
            rows = np.flatnonzero(allowed)
        sol = _clarabel(qp, rows, base, refine=False)
        iterations += int(sol.iterations)
        status = str(sol.status).split(".")[-1]
        if status != "Solved":  # anything else is decided with refined linear solves
            sol = _clarabel(qp, rows, base, refine=True)
            iterations += int(sol.iterations)
            status = str(sol.status).split(".")[-1]
        y = base + np.array(sol.x)
        z = np.zeros(qp.b.size)
        z[rows] = np.array(sol.z)
        if status not in ("Solved", "AlmostSolved"):
            return QPSolution(status, y, z, iterations, round_)
        new = allowed & (qp.A @ y - qp.b > slack_tol)
        new[rows] = False
        if not new.any():
            return QPSolution(status, y, z, iterations, round_)
        rows = np.union1d(rows, np.flatnonzero(new))
    raise AssertionError("unreachable: the last round holds every row")  # pragma: no cover


def kkt_residual(qp: ReducedQP, y: np.ndarray, z: np.ndarray) -> float:
    """Largest relative KKT residual of ``min y^T P y / 2 + q^T y, A y + s = b, s >= 0``.

    Stationarity ``P y + q + A^T z = 0``, primal feasibility, dual feasibility ``z >= 0``
    and complementarity ``z * s = 0``, each relative to the data's scale.
    """
    s = qp.b - qp.A @ y
    grad = qp.P @ y + qp.q
    atz = qp.A.T @ z
    stat = np.abs(grad + atz).max(initial=0.0) / max(
        1.0,
        np.abs(grad).max(initial=0.0),
        np.abs(qp.q).max(initial=0.0),
        np.abs(atz).max(initial=0.0),
    )
    prim = (-s / qp.scale).max(initial=0.0)
    zmax = max(1.0, np.abs(z).max(initial=0.0))
    dual = max(0.0, (-z).max(initial=0.0)) / zmax
    comp = np.abs(z * s / qp.scale).max(initial=0.0) / zmax
    return float(max(stat, prim, dual, comp))


def node_data(qp: ReducedQP, y: np.ndarray) -> np.ndarray:
    """``G y + g0`` shaped (M+1, 3, r)."""
    m, r = qp.nodes.num_pieces, qp.nodes.order
    return (qp.nodes.G @ y + qp.nodes.g0).reshape(m + 1, 3, r)


def coefficients(qp: ReducedQP, y: np.ndarray, dur: np.ndarray) -> np.ndarray:
    """Ascending local-time coefficients (M, 2r, 3) of the trajectory of ``y``."""
    d = node_data(qp, y)
    r = qp.nodes.order
    h = np.concatenate([d[:-1], d[1:]], axis=2) * qp.nodes.factors.reshape(-1, 1, 2 * r)
    c = np.einsum("jl,mdl->mjd", hermite_tables(r).hermite_inverse, h)
    return c / dur[:, None, None] ** np.arange(2 * r)[None, :, None]


def cost(qp: ReducedQP, y: np.ndarray) -> float:
    """``sum integral (x^(r))^2 dt`` of the trajectory of ``y``."""
    d = qp.nodes.G @ y + qp.nodes.g0
    return float(0.5 * d @ (qp.cost_nd @ d))
