"""Block-angular Jacobians: common columns shared by every row block, local ones per block.

A multi-segment output-error problem has sensor parameters common to every segment
and initial states that belong to one segment each, so its Jacobian is *block
angular* (Golub & Van Loan, *Matrix Computations*, 4th ed., 2013, sec. 5.6 on
block-angular least squares; the structure of bundle adjustment, Triggs et al.,
*Bundle adjustment - a modern synthesis*, 2000, sec. 6.1)::

    J = [ C_1  L_1            ]      rows of segment 1
        [ C_2       L_2       ]      rows of segment 2
        [ ...            ...  ]
        [ C_K             L_K ]

:class:`BlockAngularJacobian` keeps only the blocks ``X_k = [C_k L_k]`` (``m_k`` x
``n_common + n_local``), so its memory is O(m) instead of O(m K), and solves the damped
normal equations ``(J^T J + diag(d)) dz = -J^T r`` by eliminating each block's local
columns first (the Schur complement on the common ones):

    A_cc = sum_k C_k^T C_k + D_c,   A_kk = L_k^T L_k + D_k,   B_k = C_k^T L_k
    S    = A_cc - sum_k B_k A_kk^-1 B_k^T
    dz_c = S^-1 (-g_c + sum_k B_k A_kk^-1 g_k),   dz_k = A_kk^-1 (-g_k - B_k^T dz_c)

which costs O(K (n_common + n_local)^2 m_k) to form and O(K n_local^3 + n_common^3) per
solve: linear in the number of segments. The per-block Gram matrices are formed once per
linearisation, so each Levenberg-Marquardt trial with another damping costs only the
small solves. The inverses are eigenvalue pseudo-inverses (relative cut-off
``rcond``): the minimum-norm step on a rank-deficient block, as the SVD step gives.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["BlockAngularJacobian", "RCOND"]

#: relative eigenvalue cut-off of the pseudo-inverses (on unit-scaled columns the normal
#: matrix has a unit diagonal, so this keeps about 4 significant digits of a step)
RCOND = 1e-12


class BlockAngularJacobian:
    """A Jacobian with ``n_common`` shared columns and ``n_local`` columns per row block.

    Parameters
    ----------
    n_rows : int
        Rows of the whole Jacobian.
    rows : sequence of slice
        Row range of each block, in order, disjoint.
    blocks : sequence of ndarray (m_k, n_common + n_local)
        Each block's common columns then its own local ones.
    n_common : int

    Attributes
    ----------
    shape : (int, int)
        ``(n_rows, n_common + K n_local)``: columns are the common ones, then block 0's
        locals, block 1's, ...
    """

    def __init__(self, n_rows: int, rows: Sequence[slice], blocks: Sequence[np.ndarray],
                 n_common: int) -> None:
        self.rows = list(rows)
        self.blocks = [np.asarray(b, float) for b in blocks]
        if len(self.rows) != len(self.blocks):
            raise ValueError("one row range per block")
        widths = {b.shape[1] for b in self.blocks}
        if len(widths) > 1:
            raise ValueError("every block has the same number of columns")
        self.n_common = int(n_common)
        self.n_local = (widths.pop() if widths else self.n_common) - self.n_common
        self.shape = (int(n_rows), self.n_common + self.n_local * len(self.blocks))
        self._gram: tuple[np.ndarray, np.ndarray] | None = None

    # --------------------------------------------------------------- columns
    def block_columns(self, k: int) -> np.ndarray:
        """Column indices (into the whole Jacobian) of block ``k``'s columns."""
        nc, nl = self.n_common, self.n_local
        return np.r_[np.arange(nc), nc + nl * k + np.arange(nl)]

    def _split(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(common part, (K, n_local) local parts) of a column-indexed vector."""
        v = np.asarray(v)
        return v[:self.n_common], v[self.n_common:].reshape(len(self.blocks), self.n_local)

    def scale_columns(self, s: np.ndarray) -> "BlockAngularJacobian":
        """``J * s``: column ``j`` times ``s[j]``."""
        sc, sl = self._split(s)
        return BlockAngularJacobian(self.shape[0], self.rows,
                                    [b * np.concatenate([sc, sl[k]])
                                     for k, b in enumerate(self.blocks)], self.n_common)

    def __mul__(self, s: np.ndarray) -> "BlockAngularJacobian":
        s = np.asarray(s, float)
        if s.ndim != 1 or s.size != self.shape[1]:
            raise ValueError("a block-angular Jacobian is multiplied by one factor per column")
        return self.scale_columns(s)

    def scale_rows(self, w: np.ndarray) -> "BlockAngularJacobian":
        """``w[:, None] * J``."""
        w = np.asarray(w, float)
        return BlockAngularJacobian(self.shape[0], self.rows,
                                    [b * w[r, None] for r, b in zip(self.rows, self.blocks)],
                                    self.n_common)

    def take_rows(self, keep: np.ndarray) -> "BlockAngularJacobian":
        """The rows where ``keep`` (bool, n_rows) is True, in order."""
        keep = np.asarray(keep, bool)
        rows, blocks, start = [], [], 0
        for r, b in zip(self.rows, self.blocks):
            k = keep[r]
            n = int(np.count_nonzero(k))
            rows.append(slice(start, start + n))
            blocks.append(b[k])
            start += n
        return BlockAngularJacobian(start, rows, blocks, self.n_common)

    def column_norms(self) -> np.ndarray:
        """Euclidean norm of every column (n,)."""
        sq = np.zeros(self.shape[1])
        for k, b in enumerate(self.blocks):
            sq[self.block_columns(k)] += np.einsum("ij,ij->j", b, b)
        return np.sqrt(sq)

    # --------------------------------------------------------------- products
    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        """``J @ x`` for a vector of n entries."""
        xc, xl = self._split(np.asarray(x, float))
        out = np.zeros(self.shape[0])
        for k, (r, b) in enumerate(zip(self.rows, self.blocks)):
            out[r] = b @ np.concatenate([xc, xl[k]])
        return out

    def rmatvec(self, v: np.ndarray) -> np.ndarray:
        """``J^T @ v`` for a vector of n_rows entries."""
        v = np.asarray(v, float)
        out = np.zeros(self.shape[1])
        for k, (r, b) in enumerate(zip(self.rows, self.blocks)):
            out[self.block_columns(k)] += v[r] @ b
        return out

    @property
    def T(self) -> "_Transposed":
        """The transpose, for ``J.T @ v``."""
        return _Transposed(self)

    def toarray(self) -> np.ndarray:
        """The dense (n_rows, n) matrix."""
        out = np.zeros(self.shape)
        for k, (r, b) in enumerate(zip(self.rows, self.blocks)):
            out[r][:, self.block_columns(k)] = b
        return out

    # --------------------------------------------------------------- solving
    def gram(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-block ``X_k^T X_k`` (K, w, w) and ``X_k`` row count, formed once."""
        if self._gram is None:
            w = self.n_common + self.n_local
            G = np.zeros((len(self.blocks), w, w))
            for k, b in enumerate(self.blocks):
                G[k] = b.T @ b
            self._gram = (G, np.array([b.shape[0] for b in self.blocks]))
        return self._gram

    def normal_matrix(self) -> np.ndarray:
        """The dense ``J^T J`` (n, n); for small problems and tests."""
        G, _ = self.gram()
        A = np.zeros((self.shape[1], self.shape[1]))
        for k in range(len(self.blocks)):
            c = self.block_columns(k)
            A[np.ix_(c, c)] += G[k]
        return A

    def solve(self, r: np.ndarray, *, damping: np.ndarray | None = None,
              free: np.ndarray | None = None, rcond: float = RCOND) -> np.ndarray:
        """The step ``dz`` minimising ``||J dz + r||^2 + dz^T diag(damping) dz``.

        Parameters
        ----------
        r : ndarray (n_rows,)
            Residuals.
        damping : ndarray (n,), optional
            Non-negative diagonal added to ``J^T J`` (Levenberg-Marquardt's
            ``lambda D^T D``); none: the Gauss-Newton step.
        free : ndarray of bool (n,), optional
            Columns that may move; the others get ``dz = 0``.
        rcond : float
            Relative eigenvalue cut-off of the pseudo-inverses.

        Returns
        -------
        ndarray (n,)
        """
        nc, nl, K = self.n_common, self.n_local, len(self.blocks)
        n = self.shape[1]
        G, _ = self.gram()
        g = self.rmatvec(r)
        d = np.zeros(n) if damping is None else np.asarray(damping, float)
        f = np.ones(n, bool) if free is None else np.asarray(free, bool)
        dc_, dl_ = self._split(d)
        fc, fl = self._split(f)
        gc, gl = self._split(np.where(f, g, 0.0))
        A_cc = G[:, :nc, :nc].sum(axis=0) + np.diag(dc_)
        A_cc = _restrict(A_cc, fc)
        B = G[:, :nc, nc:] * fc[None, :, None] * fl[:, None, :]           # (K, nc, nl)
        A_kk = G[:, nc:, nc:] * (fl[:, :, None] & fl[:, None, :])
        A_kk = A_kk + np.einsum("kj,ij->kij", np.where(fl, dl_, 0.0), np.eye(nl))
        A_kk[:, np.arange(nl), np.arange(nl)] += ~fl                        # held: identity
        A_kk_inv = _pinv_stack(A_kk, rcond) * (fl[:, :, None] & fl[:, None, :])
        BA = np.einsum("kcl,klm->kcm", B, A_kk_inv)                          # B_k A_kk^-1
        S = A_cc - np.einsum("kcm,kdm->cd", BA, B)
        rhs = -gc + np.einsum("kcm,km->c", BA, gl)
        dzc = (_pinv_stack(S[None], rcond)[0] @ rhs) * fc
        dzl = -np.einsum("klm,km->kl", A_kk_inv, gl + np.einsum("kcl,c->kl", B, dzc))
        if K == 0:
            return dzc
        return np.concatenate([dzc, (dzl * fl).reshape(-1)])


class _Transposed:
    """``J.T`` of a :class:`BlockAngularJacobian`, for ``J.T @ v``."""

    def __init__(self, J: BlockAngularJacobian) -> None:
        self._J = J

    def __matmul__(self, v: np.ndarray) -> np.ndarray:
        return self._J.rmatvec(v)


def _restrict(A: np.ndarray, free: np.ndarray) -> np.ndarray:
    """``A`` with the rows and columns of held variables replaced by the identity's."""
    out = A * (free[:, None] & free[None, :])
    out[np.flatnonzero(~free), np.flatnonzero(~free)] = 1.0
    return out


def _pinv_stack(A: np.ndarray, rcond: float) -> np.ndarray:
    """Pseudo-inverses of a stack of symmetric positive semi-definite matrices (eigh)."""
    if A.shape[-1] == 0:
        return A.copy()
    w, V = np.linalg.eigh(A)
    top = np.max(np.abs(w), axis=-1, keepdims=True)
    inv = np.where(w > rcond * top, 1.0 / np.where(w > 0, w, 1.0), 0.0)
    return np.einsum("kij,kj,klj->kil", V, inv, V)
