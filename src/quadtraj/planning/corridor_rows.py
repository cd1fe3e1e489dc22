"""The corridor QP's inequality rows: exact control-point maps, kept dense, made sparse on demand.

Every inequality of :func:`quadtraj.plan_in_corridors` bounds one Bernstein control point
of one segment: ``faces[f] . (control point p of segment seg[f]) <= rhs[f]``. The control
points are linear in the segment's Hermite data (its derivatives ``0 .. r-1`` at both
ends, scaled to normalised time), through rows computed in exact rationals
(:func:`control_point_rows`) and rounded once.

A block of rows is stored dense: the faces, the segments' Hermite scaling and the control
point rows. All rows of a problem (tens of thousands) can then be evaluated at a point by a
few array products, and a sparse matrix is built only for the rows a solve needs (a few
hundred), instead of forming every row and dropping most of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cache

import numpy as np

__all__: list[str] = []  # nothing here is user API (the names stay importable)


# ---------------------------------------------------------------------- exact rows
def _bernstein_from_hermite(r: int) -> list[list[Fraction]]:
    """(2r, 2r): Bernstein coefficients of a segment from ``h = [p^(i)(0)] + [p^(i)(1)]``."""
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
    """Rows mapping a segment's Hermite data to control points of its k-th s-derivative.

    Parameters
    ----------
    r : int
        Order (segments of degree ``2r - 1``).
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


def segment_columns(segments: np.ndarray, r: int) -> np.ndarray:
    """Node-data indices (len, 3, 2, r) of the Hermite data of the given segments.

    Node data are ordered ``d[(j * 3 + axis) * r + k]`` (node j, derivative k).
    """
    node = segments[:, None, None, None] + np.arange(2)[None, None, :, None]
    return (node * 3 + np.arange(3)[None, :, None, None]) * r + np.arange(r)


# ---------------------------------------------------------------------- dense blocks
@dataclass(frozen=True)
class FaceBlock:
    """Rows ``faces[f] . (cp[p] applied to segment segments[f]'s Hermite data) <= rhs[f]``.

    Row ``f * P + p`` of the block. ``cp`` (P, 2r) maps scaled Hermite data to control
    points, ``faces`` (F, 3), ``segments`` (F,), ``factors`` (F, 2r) the Hermite scaling
    of each face's segment at its two ends (times any derivative scale). ``gather``
    (F, 3, 2r) holds the node-data index of each face's Hermite datum per axis. The
    (face, axis) pairs with a non-zero normal, in order, carry ``pair_gather`` (K, 2r),
    ``pair_weights`` (K, 2r: the normal times the scaling) and ``pair_starts`` (F,, the
    first pair of each face): a box's face involves one axis, so K = F.
    """

    cp: np.ndarray
    faces: np.ndarray
    segments: np.ndarray
    factors: np.ndarray
    gather: np.ndarray
    pair_gather: np.ndarray
    pair_weights: np.ndarray
    pair_starts: np.ndarray

    @classmethod
    def of(cls, cp, faces, segments, factors) -> FaceBlock:
        """The block of ``faces`` (F, 3) on ``segments`` (F,) with ``factors`` (F, 2, r);
        every face has a non-zero normal."""
        f, r = faces.shape[0], factors.shape[2]
        factors = factors.reshape(f, 2 * r)
        gather = segment_columns(segments, r).reshape(f, 3, 2 * r)
        face, axis = np.nonzero(faces)
        weights = faces[face, axis][:, None] * factors[face]
        starts = np.searchsorted(face, np.arange(f))
        return cls(cp, faces, segments, factors, gather, gather[face, axis], weights, starts)

    @property
    def size(self) -> int:
        return self.faces.shape[0] * self.cp.shape[0]

    def values(self, d: np.ndarray) -> np.ndarray:
        """Every row's left-hand side at node data ``d`` (flat, node-data order): (size,)."""
        nh = np.add.reduceat(d[self.pair_gather] * self.pair_weights, self.pair_starts, axis=0)
        return (nh @ self.cp.T).ravel()

    def entries(self, ids: np.ndarray):
        """Non-zero entries ``(position in ids, node-data column, value)`` of rows ``ids``."""
        f, p = np.divmod(ids, self.cp.shape[0])
        row, axis = np.nonzero(self.faces[f])  # only the axes a face involves
        face = f[row]
        vals = self.faces[face, axis][:, None] * self.cp[p[row]] * self.factors[face]
        cols = self.gather[face, axis]
        keep = vals != 0.0  # control points that depend on one end's data only
        return np.broadcast_to(row[:, None], vals.shape)[keep], cols[keep], vals[keep]


@dataclass
class RowBlocks:
    """Inequality rows ``A_nd d <= b`` in node-data space, collected as dense blocks.

    ``rhs`` and ``group`` (one entry per row, ``group`` indexing ``names``) are filled
    block by block; row ids run over the blocks in order.
    """

    order: int
    blocks: list[FaceBlock] = field(default_factory=list)
    starts: list[int] = field(default_factory=list)
    rhs: list = field(default_factory=list)
    group: list = field(default_factory=list)
    names: list = field(default_factory=list)
    count: int = 0

    def add_faces(self, cp, faces, rhs, segments, factors, names, codes) -> None:
        """``faces[f] . (control point p of segment segments[f]) <= rhs[f]`` for every p.

        ``cp`` (P, 2r) maps Hermite data to control points, ``factors`` (F, 2, r) is the
        Hermite scaling of each face's segment (times any derivative scale); face f
        belongs to the constraint group ``names[codes[f]]``.
        """
        block = FaceBlock.of(
            np.asarray(cp), np.asarray(faces, float), np.asarray(segments), np.asarray(factors)
        )
        npts = block.cp.shape[0]
        self.blocks.append(block)
        self.starts.append(self.count)
        self.rhs.append(np.repeat(rhs, npts))
        self.group.append(np.repeat(len(self.names) + np.asarray(codes), npts))
        self.names.extend(names)
        self.count += block.size

    def add_node_faces(self, node: int, faces: np.ndarray, rhs: np.ndarray, name: str) -> None:
        """``faces[f] . x(t_node) <= rhs[f]`` on a node's position (an interior node)."""
        r, nf = self.order, faces.shape[0]
        start = np.zeros((1, 2 * r))
        start[0, 0] = 1.0  # the position at the start of the segment beginning at the node
        self.add_faces(
            start, faces, rhs, np.full(nf, node), np.ones((nf, 2, r)), [name], np.zeros(nf, int)
        )

    def values(self, d: np.ndarray) -> np.ndarray:
        """``A_nd d`` for every row, ``d`` the flat node data."""
        if not self.blocks:
            return np.zeros(0)
        return np.concatenate([b.values(d) for b in self.blocks])

    def entries(self, ids: np.ndarray):
        """Non-zero entries ``(position in ids, node-data column, value)`` of rows ``ids``."""
        out: list[tuple] = []
        for block, start in zip(self.blocks, self.starts, strict=True):
            at = np.flatnonzero((ids >= start) & (ids < start + block.size))
            if at.size:
                pos, cols, vals = block.entries(ids[at] - start)
                out.append((at[pos], cols, vals))
        if not out:
            return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
        return tuple(np.concatenate(parts) for parts in zip(*out, strict=True))
