"""Minimising out the unknowns of a QP that none of its inequality rows involves.

For ``min x^T P x / 2 + g^T x`` with P positive definite and rows that involve only the
unknowns ``C``, the other unknowns ``U`` have the closed-form minimiser
``x_U = -P_UU^-1 (g_U + P_UC x_C)``; what is left is a QP in ``x_C`` alone, with the Schur
complement ``S = P_CC - P_CU P_UU^-1 P_UC`` as its matrix. For the corridor QP, P is a
chain over the nodes (block-banded), and eliminating a run of nodes of a chain couples
only the two nodes at its ends, so S stays sparse. The same optimum, in fewer unknowns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__: list[str] = []  # nothing here is user API (the names stay importable)

#: SuperLU in the given order without pivoting (for positive definite matrices), with
#: small supernodes and panels (the matrices are narrow-banded: twice as fast here).
NATURAL_LU = {
    "permc_spec": "NATURAL",
    "diag_pivot_thresh": 0.0,
    "relax": 1,
    "panel_size": 1,
    "options": {"SymmetricMode": True},
}


@dataclass(frozen=True)
class Elimination:
    """The unknowns ``U`` that no row of a round involves, minimised out exactly.

    With ``x_C`` given, ``x_U = -P_UU^-1 (g_U + P_UC x_C)``, and the cost in ``x_C`` is
    ``x_C^T S x_C / 2 + (g_C - P_CU P_UU^-1 g_U)^T x_C`` with the Schur complement
    ``S = P_CC - P_CU P_UU^-1 P_UC``. It stays block-banded: eliminating a run of nodes of
    the chain couples only the two nodes at its ends.
    """

    kept: np.ndarray
    out: np.ndarray
    schur_upper: Any  # csc, upper triangle of S
    lu_out: Any  # SuperLU of P_UU
    coupling: Any  # csc P_UC

    def gradient(self, grad: np.ndarray) -> np.ndarray:
        """The linear term of the cost in ``x_C`` from the gradient ``g`` over all unknowns."""
        return grad[self.kept] - self.coupling.T @ self.lu_out.solve(grad[self.out])

    def full(self, x: np.ndarray, grad: np.ndarray) -> np.ndarray:
        """The minimising step over every unknown for the step ``x`` over the kept ones."""
        step = np.empty(self.kept.size + self.out.size)
        step[self.kept] = x
        step[self.out] = -self.lu_out.solve(grad[self.out] + self.coupling @ x)
        return step


def upper(m):
    """The upper triangle of a csc matrix with sorted indices, as csc."""
    from scipy.sparse import csc_matrix

    column = np.repeat(np.arange(m.shape[1]), np.diff(m.indptr))
    keep = m.indices <= column
    indptr = np.zeros(m.shape[1] + 1, np.int64)
    np.cumsum(np.bincount(column[keep], minlength=m.shape[1]), out=indptr[1:])
    return csc_matrix((m.data[keep], m.indices[keep], indptr), shape=m.shape)


def eliminate(P, used: np.ndarray) -> Elimination | None:
    """The elimination of the unknowns not ``used`` (bool) from ``min x^T P x / 2 + g^T x``.

    ``S`` comes from one LU factorisation of P with the eliminated unknowns first, in their
    own order and without pivoting (P is positive definite): ``P_CU P_UU^-1 P_UC = L_CU
    U_UC``. None where SuperLU pivots anyway or finds a zero pivot (nothing eliminated).
    """
    from scipy.sparse.linalg import splu

    kept, out = np.flatnonzero(used), np.flatnonzero(~used)
    order, n = np.concatenate([out, kept]), out.size
    perm = P[order][:, order].tocsc()
    try:
        lu = splu(perm, **NATURAL_LU)
        lu_out = splu(perm[:n, :n], **NATURAL_LU)
    except RuntimeError:  # pragma: no cover - an exactly singular pivot
        return None
    identity = np.arange(order.size)
    if np.any(lu.perm_r != identity) or np.any(lu.perm_c != identity):
        return None  # pragma: no cover - SuperLU kept the diagonal order in every case seen
    schur = perm[n:, n:] - lu.L[n:, :n] @ lu.U[:n, n:]
    schur = schur.tocsc()
    schur.sort_indices()
    return Elimination(kept, out, upper(schur), lu_out, perm[:n, n:].tocsc())
