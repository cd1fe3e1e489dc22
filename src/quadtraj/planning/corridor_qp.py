"""The corridor QP over the nodes' free derivatives, solved in rounds of held rows.

:func:`quadtraj.plan_in_corridors` states its problem over every segment's polynomial
coefficients; this module solves the same problem in fewer unknowns. A segment of order
``r`` is fixed by its Hermite data, the derivatives ``0 .. r-1`` at both ends, so a
trajectory that is ``C^(r-1)`` at every node is fixed by one set of derivatives per node:

* unknowns ``y``: the derivatives ``1 .. r-1`` of each node that no end condition fixes,
  scaled to metres (``tau_j**k x^(k)`` with ``tau_j`` the mean duration of the segments at
  node j), and the in-plane coordinates ``(u, v)`` of each hoop node (its position is
  ``c + u e1 + v e2``, in the plane by construction);
* the waypoints, the continuity at the nodes and the end conditions hold by construction:
  no equality rows remain;
* the cost is ``sum_i T_i**(1-2r) h_i^T G h_i`` (:func:`~.hermite.hermite_tables`);
* each inequality is a row on the Bernstein control points of one segment, written in
  exact rationals from the Hermite data (:func:`~.corridor_rows.control_point_rows`),
  rounded once.

The rows stay in node-data space, dense by blocks (:mod:`~.corridor_rows`): all of them
are evaluated at a point by a few array products, and a sparse matrix over ``y`` is built
only for the rows a solve holds. The QP is solved by constraint generation: clarabel
solves it with the rows violated at the unconstrained optimum, the rows the solution
violates are added and it is solved again, until no row is violated (when the first
solution violates none, that is the only solve). The last solution is optimal for the
subset and feasible for every row, hence optimal for the whole problem, which its KKT
residual (the multipliers of the rows left out are zero) checks.
Before each solve, the unknowns that no held row involves are minimised out exactly
(:class:`~.corridor_elimination.Elimination`, a Schur complement): clarabel sees only the unknowns its rows
touch (about half here), and the others follow from them by one sparse solve.
clarabel runs without iterative refinement of its linear solves (its termination tests
do not change); a solve that ends other than "Solved" is repeated with it.
A subset without solution proves the whole problem has none.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .corridor_elimination import NATURAL_LU, Elimination, eliminate, upper
from .corridor_rows import RowBlocks, segment_columns
from .hermite import hermite_tables

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: Relative excess (over ``1 + |b|``) above which a row counts as violated.
FEASIBILITY_TOLERANCE = 1e-10
#: Rounds of adding violated rows before all rows are handed to the solver at once.
MAX_ROUNDS = 12


# ---------------------------------------------------------------------- the problem
@dataclass(frozen=True)
class NodeMap:
    """Node data ``d = G y + g0``: ``d[(j * 3 + axis) * r + k] = tau_j**k x^(k)(t_j)``.

    ``factors`` (M, 2, r) turns node data into segment i's Hermite data at its end e:
    ``(T_i / tau_(i+e))**k``. ``column`` (3 r (M+1),) is the unknown that a node datum
    equals, or -1 where it is fixed; None where hoop nodes make G more than a selection.
    ``ends`` (start free, end free) then names the selection, and None with hoops.
    """

    G: Any  # scipy.sparse csr, (3 r (M+1), len(y))
    g0: np.ndarray
    factors: np.ndarray
    order: int
    column: np.ndarray | None
    ends: tuple[bool, bool] | None

    @property
    def num_segments(self) -> int:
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
    column, ends = None, None
    if not hoops:
        column = np.full(g0.size, -1)
        column[free.ravel()] = np.arange(nfree)
        ends = (start != "rest", end != "rest")
    return NodeMap(G, g0.ravel(), factors, r, column, ends)


@dataclass(frozen=True)
class ReducedQP:
    """``min y^T P y / 2 + q^T y`` s.t. ``A y <= b``, with the map back to node data.

    The rows ``A y <= b`` are ``A_nd (G y + g0) <= b_nd``: ``rows`` holds ``A_nd`` dense
    by blocks (:class:`~.corridor_rows.RowBlocks`), ``b_nd`` its right-hand side and
    ``fixed`` the part ``A_nd g0`` of the fixed data; :func:`row_matrix` builds ``A`` for
    the rows a solve needs and :func:`slack` evaluates ``b - A y`` for all of them.
    ``scale`` (rows,) is ``1 + |b_nd|``; ``group`` (rows,) indexes ``names``; ``free`` is
    the unconstrained optimum, or None where ``P`` is singular (then there is no unique one).
    """

    P: Any  # scipy.sparse csc, as every matrix here
    P_upper: Any
    q: np.ndarray
    rows: RowBlocks
    b_nd: np.ndarray
    fixed: np.ndarray
    scale: np.ndarray
    group: np.ndarray
    names: list
    nodes: NodeMap
    cost_nd: Any
    free: np.ndarray | None

    @property
    def num_rows(self) -> int:
        return self.b_nd.size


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
    cols = segment_columns(np.arange(m), r).reshape(m, 3, 2 * r)
    rr = np.broadcast_to(cols[:, :, :, None], (m, 3, 2 * r, 2 * r))
    cc = np.broadcast_to(cols[:, :, None, :], (m, 3, 2 * r, 2 * r))
    vv = np.broadcast_to(blocks[:, None], (m, 3, 2 * r, 2 * r))
    size = nodes.g0.size
    return csr_matrix((vv.ravel(), (rr.ravel(), cc.ravel())), shape=(size, size))


#: Smallest pivot, relative to the largest, of a factorisation of P taken as regular.
PIVOT_FLOOR = 1e-12


def _unconstrained(P, q: np.ndarray) -> np.ndarray | None:
    """The solution of ``P y = -q`` (sparse LU in the chain's own order, no pivoting: P is
    positive semidefinite and block-banded), or None where P is singular: a zero pivot, or
    one below :data:`PIVOT_FLOOR` times the largest (a minimiser that is not unique)."""
    from scipy.sparse.linalg import splu

    if q.size == 0:
        return np.zeros(0)
    try:
        lu = splu(P, **NATURAL_LU)
    except RuntimeError:  # an exactly zero pivot
        return None
    pivots = lu.U.diagonal()
    if not pivots.min() > PIVOT_FLOOR * pivots.max():
        return None
    with np.errstate(all="ignore"):
        y = lu.solve(-q)
        ok = np.all(np.isfinite(y)) and np.abs(P @ y + q).max() <= 1e-9 * max(1.0, np.abs(q).max())
    return y if ok else None


def _cost_blocks(nodes: NodeMap, dur: np.ndarray) -> np.ndarray:
    """(M, 2r, 2r): ``2 T_i^(1-2r) F_i G F_i`` per segment, F_i its Hermite scaling."""
    r, m = nodes.order, dur.size
    f = nodes.factors.reshape(m, 2 * r)
    gram = hermite_tables(r).gram
    return 2.0 * dur[:, None, None] ** (1 - 2 * r) * f[:, :, None] * gram * f[:, None, :]


def _entries(m: int, r: int) -> tuple[np.ndarray, np.ndarray]:
    """Node-data row and column (M * 3 * 2r * 2r,) of every cost entry, axes repeated."""
    cols = segment_columns(np.arange(m), r).reshape(m, 3, 2 * r)
    shape = (m, 3, 2 * r, 2 * r)
    return (
        np.broadcast_to(cols[:, :, :, None], shape).ravel(),
        np.broadcast_to(cols[:, :, None, :], shape).ravel(),
    )


def _compressed(major: np.ndarray, minor: np.ndarray, n_major: int, n_minor: int):
    """``(slot, indices, indptr)`` that sum entries into a compressed sparse layout."""
    unique, slot = np.unique(major * n_minor + minor, return_inverse=True)
    indptr = np.zeros(n_major + 1, np.int64)
    np.cumsum(np.bincount(unique // n_minor, minlength=n_major), out=indptr[1:])
    return slot, unique % n_minor, indptr


@lru_cache(maxsize=4)
def _cost_pattern(m: int, r: int, start_free: bool, end_free: bool):
    """The sparsity of ``P_nd`` (csr) and, without hoops, of ``P`` (csc), per size."""
    rr, cc = _entries(m, r)
    size = 3 * r * (m + 1)
    nd = _compressed(rr, cc, size, size)
    free = np.ones((m + 1, 3, r), bool)
    free[:, :, 0] = False
    free[0, :, 1:] = start_free
    free[m, :, 1:] = end_free
    column = np.full(size, -1)
    column[free.ravel()] = np.arange(int(free.sum()))
    i, j = column[rr], column[cc]
    keep = (i >= 0) & (j >= 0)
    n = int(free.sum())
    return nd, keep, _compressed(j[keep], i[keep], n, n)


def _cost_and_map(nodes: NodeMap, dur: np.ndarray):
    """``P_nd`` (csr) and ``P = G^T P_nd G`` (csc, sorted): without hoops G selects, and
    P is summed from the same entries into a layout cached per size (no product)."""
    from scipy.sparse import csc_matrix, csr_matrix

    r, m = nodes.order, dur.size
    vv = np.broadcast_to(_cost_blocks(nodes, dur)[:, None], (m, 3, 2 * r, 2 * r)).ravel()
    size = nodes.g0.size
    if nodes.ends is None:  # hoop nodes: G mixes coordinates
        rr, cc = _entries(m, r)
        cost_nd = csr_matrix((vv, (rr, cc)), shape=(size, size))
        P = (nodes.G.T @ cost_nd @ nodes.G).tocsc()
        P.sort_indices()
        return cost_nd, P
    (slot, indices, indptr), keep, (p_slot, p_indices, p_indptr) = _cost_pattern(m, r, *nodes.ends)
    cost_nd = csr_matrix((np.bincount(slot, vv, indices.size), indices, indptr), shape=(size, size))
    n = nodes.G.shape[1]
    data = np.bincount(p_slot, vv[keep], p_indices.size)
    return cost_nd, csc_matrix((data, p_indices, p_indptr), shape=(n, n))


def reduce(nodes: NodeMap, dur: np.ndarray, blocks: RowBlocks) -> ReducedQP:
    """Map the node-data cost to the unknowns; the rows stay in node-data space."""
    cost_nd, P = _cost_and_map(nodes, dur)
    q = nodes.G.T @ (cost_nd @ nodes.g0)
    b_nd = np.concatenate(blocks.rhs) if blocks.count else np.zeros(0)
    group = np.concatenate(blocks.group) if blocks.count else np.zeros(0, int)
    return ReducedQP(
        P=P,
        P_upper=upper(P),
        q=q,
        rows=blocks,
        b_nd=b_nd,
        fixed=blocks.values(nodes.g0),
        scale=1.0 + np.abs(b_nd),
        group=group,
        names=blocks.names,
        nodes=nodes,
        cost_nd=cost_nd,
        free=_unconstrained(P, q),
    )


def row_matrix(qp: ReducedQP, ids: np.ndarray):
    """``A[ids]`` (csc, (len(ids), len(y))): the rows ``ids`` mapped to the unknowns."""
    from scipy.sparse import csc_matrix

    pos, cols, vals = qp.rows.entries(ids)
    nodes = qp.nodes
    shape = (ids.size, nodes.G.shape[1])
    if nodes.column is not None:  # G selects: one unknown per free datum, no duplicates
        unknown = nodes.column[cols]
        keep = unknown >= 0
        unknown, pos, vals = unknown[keep], pos[keep], vals[keep]
        order = np.argsort(unknown * max(ids.size, 1) + pos, kind="stable")
        indptr = np.zeros(shape[1] + 1, np.int64)
        np.cumsum(np.bincount(unknown, minlength=shape[1]), out=indptr[1:])
        return csc_matrix((vals[order], pos[order], indptr), shape=shape)
    G = nodes.G  # csr: one entry per free datum, two per coordinate of a hoop node
    count = np.diff(G.indptr)[cols]
    first = np.repeat(G.indptr[cols] - np.cumsum(count) + count, count)
    at = first + np.arange(first.size)
    entry = np.repeat(np.arange(cols.size), count)
    return csc_matrix((vals[entry] * G.data[at], (pos[entry], G.indices[at])), shape=shape)


def row_rhs(qp: ReducedQP, ids: np.ndarray) -> np.ndarray:
    """``b[ids] = b_nd[ids] - (A_nd g0)[ids]``."""
    return qp.b_nd[ids] - qp.fixed[ids]


def slack(qp: ReducedQP, y: np.ndarray) -> np.ndarray:
    """``b - A y`` for every row, evaluated in node-data space."""
    return qp.b_nd - qp.rows.values(qp.nodes.G @ y + qp.nodes.g0)


# ---------------------------------------------------------------------- solving
@dataclass(frozen=True)
class QPSolution:
    """``status`` (clarabel's name, or "Solved" without a solve), ``y``, the multipliers
    ``z`` of every row (zero for the rows left out), interior-point iterations, rounds;
    ``slack`` (rows,) is ``b - A y`` and ``atz`` is ``A^T z`` (from the rows held)."""

    status: str
    y: np.ndarray
    z: np.ndarray
    iterations: int
    rounds: int
    slack: np.ndarray
    atz: np.ndarray


def _import_clarabel():
    try:
        import clarabel
    except ImportError as exc:  # pragma: no cover - clarabel is a dependency of the qp extra
        raise ImportError(
            "corridor planning needs the clarabel QP solver: pip install 'quadtraj[qp]' "
            "(or pip install clarabel)"
        ) from exc
    return clarabel


@dataclass(frozen=True)
class _Step:
    """A round's QP ``min x^T S x / 2 + g^T x`` s.t. ``A x <= b`` in the step ``x = y - base``
    over the unknowns its rows involve (all of them where ``elimination`` is None)."""

    S_upper: Any
    g: np.ndarray
    A: Any
    b: np.ndarray
    elimination: Elimination | None
    grad: np.ndarray
    rows_matrix: Any  # the rows over every unknown (csc)

    def full(self, x: np.ndarray) -> np.ndarray:
        """The step over every unknown from the solver's step."""
        return x if self.elimination is None else self.elimination.full(x, self.grad)


def _step(qp: ReducedQP, rows: np.ndarray, base: np.ndarray) -> _Step:
    """The QP of the rows ``rows`` in the step from ``base``, with the unknowns that no
    row involves eliminated (none where P has no unique minimiser)."""
    a = row_matrix(qp, rows)
    grad = qp.P @ base + qp.q
    b = row_rhs(qp, rows) - a @ base
    used = np.diff(a.indptr) > 0
    elim = None if qp.free is None or used.all() else eliminate(qp.P, used)
    if elim is None:
        return _Step(qp.P_upper, grad, a, b, None, grad, a)
    return _Step(elim.schur_upper, elim.gradient(grad), a[:, elim.kept], b, elim, grad, a)


def _clarabel(step: _Step, refine: bool):
    """clarabel on a round's step QP, with or without iterative refinement of its linear
    solves (its termination tests are the same either way)."""
    clarabel = _import_clarabel()
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    settings.iterative_refinement_enable = refine
    cones = [clarabel.NonnegativeConeT(step.b.size)] if step.b.size else []
    return clarabel.DefaultSolver(step.S_upper, step.g, step.A, step.b, cones, settings).solve()


def solve(qp: ReducedQP, allowed: np.ndarray | None = None) -> QPSolution:
    """The QP with the rows ``allowed`` (bool, default all) by constraint generation."""
    allowed = np.ones(qp.num_rows, bool) if allowed is None else allowed
    slack_tol = FEASIBILITY_TOLERANCE * qp.scale
    if qp.free is None:  # no unique unconstrained optimum: start from y = 0, no rows
        base, rows = np.zeros(qp.q.size), np.zeros(0, int)
    else:
        base = qp.free
        s = slack(qp, base)
        rows = np.flatnonzero(allowed & (s < -slack_tol))
        if rows.size == 0:
            return QPSolution("Solved", base, np.zeros(qp.num_rows), 0, 0, s, np.zeros(base.size))
    iterations = 0
    for round_ in range(1, MAX_ROUNDS + 2):
        if round_ > MAX_ROUNDS:
            rows = np.flatnonzero(allowed)
        step = _step(qp, rows, base)
        sol = _clarabel(step, refine=False)
        iterations += int(sol.iterations)
        status = str(sol.status).split(".")[-1]
        if status != "Solved":  # anything else is decided with refined linear solves
            sol = _clarabel(step, refine=True)
            iterations += int(sol.iterations)
            status = str(sol.status).split(".")[-1]
        y = base + step.full(np.array(sol.x))
        z = np.zeros(qp.num_rows)
        z[rows] = np.array(sol.z)
        s = slack(qp, y)
        done = QPSolution(status, y, z, iterations, round_, s, step.rows_matrix.T @ z[rows])
        if status not in ("Solved", "AlmostSolved"):
            return done
        new = allowed & (s < -slack_tol)
        new[rows] = False
        if not new.any():
            return done
        rows = np.union1d(rows, np.flatnonzero(new))
    raise AssertionError("unreachable: the last round holds every row")  # pragma: no cover


def kkt_residual(qp: ReducedQP, y: np.ndarray, z: np.ndarray, s=None, atz=None) -> float:
    """Largest relative KKT residual of ``min y^T P y / 2 + q^T y, A y + s = b, s >= 0``.

    Stationarity ``P y + q + A^T z = 0``, primal feasibility, dual feasibility ``z >= 0``
    and complementarity ``z * s = 0``, each relative to the data's scale. The slack ``s``
    and ``A^T z`` are formed here (from the rows with ``z != 0``) unless given.
    """
    s = slack(qp, y) if s is None else s
    grad = qp.P @ y + qp.q
    if atz is None:
        held = np.flatnonzero(z)
        atz = row_matrix(qp, held).T @ z[held]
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
    m, r = qp.nodes.num_segments, qp.nodes.order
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
