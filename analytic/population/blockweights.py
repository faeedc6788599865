"""Eigenvalue weights of the line blocks, with bounded memory.

Within a block of lines the mean square of one output is ``x^H G x`` (:mod:`.distribution`).
Small blocks (a few variables each) are padded into one stack and solved together.  A large
real block (gears on one shaft chain all their residues into one block: 171 lines, two
meshes and 200 variables on the two-stage reducer) is where the time goes, and three exact
reductions apply to it:

* **The common null space.**  A real combination ``x`` of the block's variables that no line
  sees (``coef @ x = 0`` for every line and mesh) is in the null space of ``G`` at every
  speed and for every output.  It is found once, from the singular values of the real and
  imaginary parts of ``coef`` stacked (a singular value below ``max(shape) eps`` times the
  largest is a round-off zero), and the block is written in an orthonormal basis of the
  rest: ``G`` keeps its non-zero eigenvalues and shrinks (200 to 176 variables on the
  reducer, 0.68x the cost of each eigenproblem).  The basis keeps every variable that the
  null space does not touch as it is, so the coefficients stay sparse.
* **The Gram from the lines' products.**  With ``b_l = sum_m H_lm c_lm`` (``c_lm`` the row of
  line ``l`` and mesh ``m``), ``G = 1/2 Re sum_l conj(b_l) b_l^T`` is linear in the products
  ``h_lmm' = conj(H_lm) H_lm'``: a fixed sparse matrix (one entry per pair of variables that
  one line couples) maps them to the lower triangle of ``G``.  A line couples a few
  variables only, so this costs a few thousand operations per output and speed instead of
  the dense product ``R^T R`` (20 million on the reducer), and the ``(speeds, outputs,
  lines, variables)`` array of the dense route (280 MB for 32 speeds) is never formed.
* **Groups capped by their lines.**  Variables that exactly the same ``|L|`` lines see, and
  no other line, give the real response matrix columns that are non-zero in those lines'
  ``2 |L|`` rows only: at every speed and output the group contributes rank ``2 |L|`` at
  most.  Where a group has more variables than that, each case is solved in an
  orthonormal basis of the span of its lines' responses on the group (a QR of ``2 |L|``
  columns), which holds every non-zero eigenvalue; the rest are exact zeros.  On the
  reducer five lines see four variables of their own each: 176 to 166 (``eigvalsh`` of
  166 costs 0.92x that of 176 at this size, where it grows nearly as ``n^2``).
* **Memory by size.**  The Gram matrices are formed and solved a batch of cases at a time,
  the batch sized to :data:`WORK_BYTES`, so the memory does not depend on the number of
  speeds or outputs.

The eigenvalues are LAPACK's of the same matrix in another orthonormal basis: equal to the
dense route's to round-off (``~1e-16`` of the largest weight, which the test of this module
checks case by case).  They are the floor of the run-up's time: 4800 of them (300 speeds,
16 outputs) are 0.7 of the reducer's run-up (``benchmarks/bench_runup.py --baselines
floor``).  A route with the top ``k`` eigenvalues exact and the rest bounded does not meet
the quantiles' 1e-9: the reducer's weights decay slowly, and past the 40th the rest of the
form has an SD up to 1.8e-2 of its mean (median 6.7e-3), past the 120th still up to 1.8e-3
(median 2.4e-4).  Replacing that rest by its mean moves a percentile by the order of its
relative variance, up to ~3e-6 at ``k = 120``, and a rigorous bracket is wider still.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.excitation.production import LineBlock

__all__ = ["WORK_BYTES", "LARGE_BLOCK", "GramMap", "stacked_weights"]

#: working memory of one batch of a block's matrices [bytes]
WORK_BYTES: int = 16 * 2 ** 20
#: blocks with more random variables than this are not padded into the common stack
LARGE_BLOCK: int = 32


def _stack(blocks: list[LineBlock]) -> tuple[NDArray, NDArray, NDArray]:
    nl = max(b.coef.shape[0] for b in blocks)
    nv = max(b.coef.shape[2] for b in blocks)
    nm = blocks[0].coef.shape[1]
    coef = np.zeros((len(blocks), nl, nm, nv), complex)
    idx = np.zeros((len(blocks), nl), np.int64)
    cj = np.zeros((len(blocks), nl), bool)
    for i, b in enumerate(blocks):
        n, _, v = b.coef.shape
        coef[i, :n, :, :v] = b.coef
        idx[i, :n] = b.line_index
        cj[i, :n] = b.conj
    return coef, idx, cj


def stacked_weights(H: NDArray, blocks: list[LineBlock], circular: bool) -> NDArray:
    """Eigenvalue weights (S, nout, nb * nv) of ``blocks`` stacked together (dense ``G``).

    ``H`` has shape (S, nline, nmesh, nout).  The speeds go through in batches whose
    response array ``B`` stays within :data:`WORK_BYTES`; each speed is solved alone, so
    the batching does not change the numbers.
    """
    coef, idx, cj = _stack(blocks)
    S, n_out = H.shape[0], H.shape[-1]
    per_speed = 16 * n_out * coef.shape[0] * coef.shape[1] * coef.shape[3] * 3
    step = max(1, WORK_BYTES // max(per_speed, 1))
    out = np.empty((S, n_out, coef.shape[0] * coef.shape[3]))
    for lo in range(0, S, step):
        Hb = H[lo:lo + step, idx]                                       # (s, nb, nl, nm, d)
        Hb = np.where(cj[None, :, :, None, None], np.conj(Hb), Hb)
        B = np.einsum("sblmd,blmv->sdblv", Hb, coef)
        if circular:
            G = 0.5 * (np.conj(np.swapaxes(B, -1, -2)) @ B)
            mu = np.linalg.eigvalsh(G) / 2.0
        else:   # Re(B^H B) = Br^T Br + Bi^T Bi: one real product instead of a complex one
            R = np.concatenate([B.real, B.imag], axis=-2)
            mu = np.linalg.eigvalsh(0.5 * (np.swapaxes(R, -1, -2) @ R))
        out[lo:lo + step] = np.maximum(mu, 0.0).reshape(Hb.shape[0], n_out, -1)
    return out


def _range_basis(coef: NDArray) -> NDArray:
    """Orthonormal basis (nv, r) of the real variables that some line sees.

    Variables untouched by the common null space keep their unit vectors; only those it
    touches are combined.  Falls back to the dense basis of right singular vectors when
    the null space is not confined to a subset of the variables.
    """
    nv = coef.shape[2]
    rc = np.concatenate([coef.real, coef.imag], axis=0).reshape(-1, nv)
    _, s, vt = np.linalg.svd(rc, full_matrices=False)     # vt: (nv, nv) as rows >= nv
    if vt.shape[0] < nv:
        vt = np.linalg.svd(rc, full_matrices=True)[2]
    tol = max(rc.shape) * np.finfo(float).eps * (s[0] if s.size else 0.0)
    r = int(np.count_nonzero(s > tol))
    null = vt[r:].T                                                        # (nv, nv - r)
    if null.shape[1] == 0:
        return np.eye(nv)
    touched = np.linalg.norm(null, axis=1) > 1e-12
    nt = int(touched.sum())
    u, _, _ = np.linalg.svd(null[touched], full_matrices=True)            # (nt, nt)
    q = np.zeros((nv, r))
    keep = np.flatnonzero(~touched)
    q[keep, np.arange(keep.size)] = 1.0
    q[np.flatnonzero(touched), keep.size:] = u[:, null.shape[1]:]
    # the sparse basis must span what the lines see, to round-off; else use the dense one
    if nt - null.shape[1] != r - keep.size or np.linalg.norm(rc - (rc @ q) @ q.T) > 10 * tol:
        return vt[:r].T.copy()
    return q


def _compressible_groups(seen: NDArray) -> tuple[NDArray, list[tuple[NDArray, NDArray]]]:
    """Variables that keep their place, and the groups whose rank is capped by their lines.

    ``seen`` (nl, r) says which line sees which variable.  Variables seen by exactly the
    same set of lines ``L`` form a group; the group's columns of the real response matrix
    are non-zero only in those lines' ``2 |L|`` rows, so the group has rank ``2 |L|`` at
    most.  Returns the variables outside every group with more than ``2 |L|`` members, and
    each such group as (its variables, its lines).
    """
    keys: dict[bytes, list[int]] = {}
    for v in range(seen.shape[1]):
        keys.setdefault(np.packbits(seen[:, v]).tobytes(), []).append(v)
    groups, grouped = [], set()
    for members in keys.values():
        lines = np.flatnonzero(seen[:, members[0]])
        if len(members) > 2 * lines.size:
            groups.append((np.array(members), lines))
            grouped.update(members)
    keep = np.array([v for v in range(seen.shape[1]) if v not in grouped], np.int64)
    return keep, groups


@dataclasses.dataclass(frozen=True, eq=False)
class GramMap:
    """The sparse map from line products to the reduced Gram matrix of one real block.

    Attributes
    ----------
    line_index : ndarray of int, shape (nl,)
        The block's lines (rows of the model's line list).
    conj : ndarray of bool, shape (nl,)
        Rows that take the conjugate response.
    n_mesh : int
    rank : int
        Size of the Gram matrix (the variables that some line sees).
    lower : tuple of ndarray
        Row and column indices of the lower-triangle entries that some line reaches.
    matrix : scipy.sparse.csr_matrix, shape (n_entries, 2 nl nmesh^2)
        Entry ``e`` of the lower triangle is ``matrix[e] @ [Re h, Im h]`` with ``h[l, m,
        m'] = conj(H_lm) H_lm'`` (C order).
    n_keep : int
        The Gram matrix's first ``n_keep`` variables are solved as they are; the rest come
        in the groups of :attr:`groups`, in order.
    groups : tuple of (ndarray of int, ndarray of complex)
        Each capped group (variables seen by the same ``|L|`` lines only, more than ``2
        |L|`` of them): its lines (rows of the block) and their coefficients on the group's
        variables, shape (``|L|``, nmesh, ``|V|``).
    """

    line_index: NDArray[np.int64]
    conj: NDArray[np.bool_]
    n_mesh: int
    rank: int
    lower: tuple[NDArray[np.int64], NDArray[np.int64]]
    matrix: object
    n_keep: int = 0
    groups: tuple[tuple[NDArray[np.int64], NDArray[np.complex128]], ...] = ()

    @property
    def size(self) -> int:
        """Size of the matrices that are solved: :attr:`rank` less what the groups drop."""
        return self.n_keep + sum(2 * lines.size for lines, _ in self.groups)

    @classmethod
    def of(cls, block: LineBlock, *, compress: bool = True) -> "GramMap":
        """The map of a real ``block``.

        With ``compress``, the groups of variables whose rank their lines cap
        (:func:`_compressible_groups`) are placed last and each case is solved in the span
        of its lines' responses there (:meth:`weights`); without it every case is solved
        at :attr:`rank` (the weights dropped by the groups are exact zeros).
        """
        from scipy import sparse

        coef = block.coef
        nl, nm, _ = coef.shape
        cq = coef @ _range_basis(coef)                                     # (nl, nm, r)
        keep, groups = _compressible_groups(np.any(cq != 0, axis=1))
        if not compress:
            keep, groups = np.arange(cq.shape[2]), []
        order = np.concatenate([keep] + [v for v, _ in groups]).astype(np.int64)
        cq = cq[:, :, order]
        r = cq.shape[2]
        seen = np.any(cq != 0, axis=1)                                     # (nl, r)
        keys, cols, vals = [], [], []
        n_h = nl * nm * nm
        for line in range(nl):
            sv = np.flatnonzero(seen[line])
            vv, ww = np.meshgrid(sv, sv, indexing="ij")
            low = vv >= ww
            vv, ww = vv[low], ww[low]
            for m in range(nm):
                for mp in range(nm):
                    k = 0.5 * np.conj(cq[line, m, vv]) * cq[line, mp, ww]
                    f = (line * nm + m) * nm + mp
                    keys += [vv * r + ww] * 2
                    cols += [np.full(k.size, f), np.full(k.size, n_h + f)]
                    vals += [k.real, -k.imag]
        key = np.concatenate(keys)
        uniq, row = np.unique(key, return_inverse=True)
        matrix = sparse.csr_matrix((np.concatenate(vals), (row, np.concatenate(cols))),
                                   shape=(uniq.size, 2 * n_h))
        matrix.eliminate_zeros()
        stops = keep.size + np.cumsum([v.size for v, _ in groups]).astype(int)
        starts = np.r_[keep.size, stops[:-1]].astype(int) if groups else []
        packed = tuple((lines, cq[lines][:, :, a:b].copy())
                       for (_, lines), a, b in zip(groups, starts, stops))
        return cls(block.line_index, block.conj, nm, r, (uniq // r, uniq % r), matrix,
                   int(keep.size), packed)

    def _cases(self, H: NDArray) -> NDArray:
        """The block's responses, one row per case (speed, output): (S nout, nl, nmesh)."""
        S, n_out = H.shape[0], H.shape[-1]
        Hb = H[:, self.line_index]                                          # (S, nl, nm, d)
        Hb = np.where(self.conj[None, :, None, None], np.conj(Hb), Hb)
        return np.ascontiguousarray(np.moveaxis(Hb, -1, 1)).reshape(S * n_out, -1, self.n_mesh)

    def _gram(self, hb: NDArray) -> NDArray:
        """Gram matrices (lower triangle) of the cases ``hb`` (nb, nl, nmesh)."""
        h = (np.conj(hb)[:, :, :, None] * hb[:, :, None, :]).reshape(hb.shape[0], -1)
        feats = np.concatenate([h.real, h.imag], axis=1)
        entries = np.asarray(self.matrix @ feats.T)                        # (n_entries, nb)
        G = np.zeros((hb.shape[0], self.rank, self.rank))
        G[:, self.lower[0], self.lower[1]] = entries.T
        return G

    def _compressed(self, G: NDArray, hb: NDArray) -> NDArray:
        """The Gram matrices ``G`` (lower triangle) in a per-case basis of :attr:`size`.

        A group's variables ``V`` are seen by its lines ``L`` only, so a vector ``x`` on
        ``V`` with ``b_l(V) . x = 0`` for every ``l`` in ``L`` (``b_l`` the line's response
        coefficients) has ``G x = 0``: ``G`` lives in the span of ``Re b_l(V)``, ``Im
        b_l(V)`` there.  An orthonormal basis ``Q`` of that span (``2 |L|`` columns of a QR,
        a superset where the responses are dependent) replaces ``V``: ``Q^T G Q`` keeps every
        non-zero eigenvalue of ``G``.
        """
        if not self.groups:
            return G
        nb, k, n = G.shape[0], self.n_keep, self.size
        Q = np.zeros((nb, self.rank - k, n - k))
        r0 = c0 = 0
        for lines, c in self.groups:
            b = np.einsum("clm,lmv->cvl", hb[:, lines], c)                  # (nb, |V|, |L|)
            q = np.linalg.qr(np.concatenate([b.real, b.imag], axis=-1))[0]
            Q[:, r0:r0 + q.shape[1], c0:c0 + q.shape[2]] = q
            r0, c0 = r0 + q.shape[1], c0 + q.shape[2]
        low = G[:, k:, k:]
        gvv = low + np.swapaxes(np.tril(low, -1), -1, -2)                 # full symmetric
        qt = np.swapaxes(Q, -1, -2)
        gvk = qt @ G[:, k:, :k]
        G[:, k:n, k:n] = qt @ gvv @ Q      # in place: the group rows are read above
        G[:, k:n, :k] = gvk
        return G[:, :n, :n]

    def gram_matrices(self, H: NDArray) -> NDArray:
        """The Gram matrices of every case, (S nout, rank, rank), lower triangle only (for
        tests and benchmarks: :meth:`weights` never holds them all)."""
        return self._gram(self._cases(H))

    def solved_matrices(self, H: NDArray) -> NDArray:
        """The matrices that :meth:`weights` solves, (S nout, size, size), lower triangle."""
        hb = self._cases(H)
        return self._compressed(self._gram(hb), hb)

    def weights(self, H: NDArray) -> NDArray:
        """Eigenvalue weights (S, nout, size) of the block for ``H`` (S, nline, nmesh, nout).

        The weights that the groups drop are exact zeros.  The cases (speed, output) go
        through in batches whose matrices and products stay within :data:`WORK_BYTES`;
        each case is solved alone.
        """
        S, n_out = H.shape[0], H.shape[-1]
        cases = self._cases(H)
        r, n_h = self.rank, self.matrix.shape[1]
        per_case = 8 * (r * r + 2 * self.size ** 2 + self.matrix.shape[0] + 2 * n_h)
        step = max(1, WORK_BYTES // per_case)
        out = np.empty((S * n_out, self.size))
        for lo in range(0, S * n_out, step):
            hb = cases[lo:lo + step]
            out[lo:lo + step] = np.linalg.eigvalsh(self._compressed(self._gram(hb), hb),
                                                   UPLO="L")
        return np.maximum(out, 0.0).reshape(S, n_out, self.size)
