"""Band LU factorization and solve as compiled kernels.

The same algorithm as LAPACK's unblocked ``dgbtf2`` / ``dgbtrs`` (partial
pivoting by rows within the band, fill-in of ``kl`` extra superdiagonals), on a
symmetrically equilibrated copy of the matrix (as
:meth:`yarn_env.banded.BandMatrix.factor`), written so that compiled callers
(the generalized-alpha Newton kernel) factorize without returning to Python.

Layout: the input is LAPACK's general band layout ``ab (2 kl + ku + 1, n)``
with ``A[i, j]`` at ``ab[kl + ku + i - j, j]`` (as everywhere in the package).
The factors are kept transposed, ``lu (n, 2 kl + ku + 1)`` with ``A[i, j]`` at
``lu[j, kl + ku + i - j]``, so that the entries of a column are contiguous.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import CACHE


@njit(cache=CACHE)
def band_lu_factor(ab, kl, ku, lu, piv, s):
    """Factorize ``S A S = P L U`` with ``S = diag(s)``, ``s_i = 1 / sqrt(|A_ii|)``.

    Parameters
    ----------
    ab : (2 kl + ku + 1, n) the matrix in LAPACK band layout (not changed)
    lu : (n, 2 kl + ku + 1) out: the factors (transposed band layout)
    piv : (n,) int64 out: the row exchanged with row ``j`` at step ``j``
    s : (n,) out: the equilibration

    Returns False when a diagonal entry or a pivot is zero or not finite.
    """
    n = ab.shape[1]
    kv = kl + ku
    for j in range(n):
        d = abs(ab[kv, j])
        if not (d > 0.0) or d == np.inf:
            return False
        s[j] = 1.0 / np.sqrt(d)
    for j in range(n):
        row = lu[j]
        for r in range(kl):
            row[r] = 0.0
        lo = max(0, j - ku)
        hi = min(n - 1, j + kl)
        for r in range(kl, kv + kl + 1):
            row[r] = 0.0
        sj = s[j]
        for i in range(lo, hi + 1):
            row[kv + i - j] = ab[kv + i - j, j] * s[i] * sj
    m = np.empty(kl)
    ju = 0
    for j in range(n):
        km = min(kl, n - 1 - j)
        col = lu[j]
        p = 0
        big = abs(col[kv])
        for k in range(1, km + 1):
            a = abs(col[kv + k])
            if a > big:
                big = a
                p = k
        piv[j] = j + p
        if not (big > 0.0) or big == np.inf:
            return False
        ju = max(ju, min(j + ku + p, n - 1))
        if p != 0:
            for c in range(j, ju + 1):
                rc = lu[c]
                t = rc[kv + j + p - c]
                rc[kv + j + p - c] = rc[kv + j - c]
                rc[kv + j - c] = t
        if km > 0:
            inv = 1.0 / col[kv]
            for k in range(1, km + 1):
                col[kv + k] *= inv
                m[k - 1] = col[kv + k]
            for c in range(j + 1, ju + 1):
                rc = lu[c]
                base = kv + j - c + 1
                f = rc[base - 1]
                if f != 0.0:
                    for k in range(km):
                        rc[base + k] -= m[k] * f
    return True


@njit(cache=CACHE)
def band_lu_solve(lu, piv, s, kl, ku, b, x):
    """``x = A^-1 b`` from :func:`band_lu_factor`'s factors (``x`` may be ``b``)."""
    n = lu.shape[0]
    kv = kl + ku
    for i in range(n):
        x[i] = b[i] * s[i]
    for j in range(n - 1):
        p = piv[j]
        if p != j:
            t = x[p]
            x[p] = x[j]
            x[j] = t
        xj = x[j]
        if xj != 0.0:
            col = lu[j]
            for k in range(1, min(kl, n - 1 - j) + 1):
                x[j + k] -= col[kv + k] * xj
    for j in range(n - 1, -1, -1):
        col = lu[j]
        xj = x[j] / col[kv]
        x[j] = xj
        if xj != 0.0:
            for i in range(max(0, j - kv), j):
                x[i] -= col[kv + i - j] * xj
    for i in range(n):
        x[i] *= s[i]


# ----------------------------------------------------------------------------
# block-tridiagonal LU: the Newton matrices of a chain of elements
# ----------------------------------------------------------------------------
#
# An element couples only its two nodes, so on the node-major free coordinates
# every matrix of the model is block tridiagonal with one block per node (at
# most 12 x 12). Block elimination without exchanges between blocks and with
# partial pivoting inside each diagonal block costs about 4 * 12^3 operations
# per node against about 12 * 23 * 35 for the band LU, and it is exact in
# exact arithmetic; it is as stable as the band LU when the Schur complements
# stay well away from singular, which :func:`block_lu_factor` checks (the
# smallest pivot relative to the largest entry of its block). Where that check
# fails the caller falls back to the band LU.

#: smallest pivot, relative to the largest entry of its (equilibrated) block,
#: that :func:`block_lu_factor` accepts
BLOCK_PIVOT_MIN = 1e-8


def node_blocks(free_index, n_nodes):
    """Offsets ``bo (n_blocks + 1,)`` of the nodes' free coordinates (nodes without any
    are left out): block ``b`` is ``[bo[b], bo[b + 1])``."""
    counts = [(free_index[12 * i: 12 * i + 12] >= 0).sum() for i in range(n_nodes)]
    bo = [0]
    for c in counts:
        if c:
            bo.append(bo[-1] + int(c))
    return np.array(bo, dtype=np.int64)


@njit(cache=CACHE)
def _dense_lu(D, m, piv):
    """In-place LU with partial pivoting of ``D[:m, :m]`` (``piv``: the row exchanged
    with row ``j`` at step ``j``); returns the smallest |pivot|
    relative to the largest |entry| before elimination (0: singular or not finite)."""
    big = 0.0
    for i in range(m):
        for j in range(m):
            a = abs(D[i, j])
            if not (a <= big):
                if a != a or a == np.inf:
                    return 0.0
                big = a
    if big == 0.0:
        return 0.0
    small = np.inf
    for j in range(m):
        p = j
        pv = abs(D[j, j])
        for i in range(j + 1, m):
            a = abs(D[i, j])
            if a > pv:
                pv = a
                p = i
        piv[j] = p
        if not (pv > 0.0) or pv == np.inf:
            return 0.0
        if pv < small:
            small = pv
        if p != j:
            for c in range(m):
                t = D[j, c]
                D[j, c] = D[p, c]
                D[p, c] = t
        inv = 1.0 / D[j, j]
        for i in range(j + 1, m):
            D[i, j] *= inv
        for i in range(j + 1, m):
            f = D[i, j]
            if f != 0.0:
                for c in range(j + 1, m):
                    D[i, c] -= f * D[j, c]
    return small / big


@njit(cache=CACHE)
def _dense_lu_solve(D, m, piv, b):
    """``b = D^-1 b`` in place from :func:`_dense_lu`'s factors."""
    for j in range(m):
        p = piv[j]
        if p != j:
            t = b[p]
            b[p] = b[j]
            b[j] = t
    for i in range(m):
        s = b[i]
        for j in range(i):
            s -= D[i, j] * b[j]
        b[i] = s
    for i in range(m - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, m):
            s -= D[i, j] * b[j]
        b[i] = s / D[i, i]


@njit(cache=CACHE)
def _dense_lu_solve_rows(D, m, piv, B, nc):
    """``B[:m, :nc] = D^-1 B`` in place (all columns at once, by rows)."""
    for j in range(m):
        p = piv[j]
        if p != j:
            for c in range(nc):
                t = B[p, c]
                B[p, c] = B[j, c]
                B[j, c] = t
    for i in range(1, m):
        for j in range(i):
            f = D[i, j]
            for c in range(nc):
                B[i, c] -= f * B[j, c]
    for i in range(m - 1, -1, -1):
        for j in range(i + 1, m):
            f = D[i, j]
            for c in range(nc):
                B[i, c] -= f * B[j, c]
        inv = 1.0 / D[i, i]
        for c in range(nc):
            B[i, c] *= inv


@njit(cache=CACHE)
def block_lu_factor(ab, kl, ku, bo, Dlu, Dpiv, G, Lb, s):
    """Factorize the block-tridiagonal ``S A S`` (``S = diag(s)``, ``s_i = 1/sqrt|A_ii|``).

    Parameters
    ----------
    ab : (2 kl + ku + 1, n) the matrix in LAPACK band layout (not changed)
    bo : (n_blocks + 1,) block offsets (:func:`node_blocks`)
    Dlu : (n_blocks, 12, 12) out: LU of the diagonal Schur complements
    Dpiv : (n_blocks, 12) int64 out: their row exchanges
    G : (n_blocks, 12, 12) out: ``D_b^-1 U_b`` (``U_b`` the block right of ``D_b``)
    Lb : (n_blocks, 12, 12) out: the scaled blocks below the diagonal
    s : (n,) out: the equilibration

    Returns the smallest relative pivot (:func:`_dense_lu`), 0 if the matrix is
    singular or not finite; below :data:`BLOCK_PIVOT_MIN` the factors are not
    to be trusted.
    """
    n = ab.shape[1]
    kv = kl + ku
    for j in range(n):
        d = abs(ab[kv, j])
        if not (d > 0.0) or d == np.inf:
            return 0.0
        s[j] = 1.0 / np.sqrt(d)
    nb = bo.shape[0] - 1
    worst = np.inf
    for b in range(nb):
        o, m = bo[b], bo[b + 1] - bo[b]
        D = Dlu[b]
        for i in range(m):
            for j in range(m):
                D[i, j] = ab[kv + i - j, o + j] * s[o + i] * s[o + j]
        if b > 0:
            op, mp = bo[b - 1], bo[b] - bo[b - 1]
            L = Lb[b - 1]
            Gp = G[b - 1]
            for i in range(m):
                for k in range(mp):
                    L[i, k] = ab[kv + (o + i) - (op + k), op + k] * s[o + i] * s[op + k]
            for i in range(m):
                for k in range(mp):
                    f = L[i, k]
                    for j in range(m):
                        D[i, j] -= f * Gp[k, j]
        rel = _dense_lu(D, m, Dpiv[b])
        if rel < worst:
            worst = rel
        if rel == 0.0:
            return 0.0
        if b + 1 < nb:
            on, mn = bo[b + 1], bo[b + 2] - bo[b + 1]
            Gb = G[b]
            for i in range(m):
                for j in range(mn):
                    Gb[i, j] = ab[kv + (o + i) - (on + j), on + j] * s[o + i] * s[on + j]
            _dense_lu_solve_rows(D, m, Dpiv[b], Gb, mn)
    return worst


@njit(cache=CACHE)
def block_lu_solve(bo, Dlu, Dpiv, G, Lb, s, b, x):
    """``x = A^-1 b`` from :func:`block_lu_factor`'s factors (``x`` may be ``b``)."""
    n = s.shape[0]
    for i in range(n):
        x[i] = b[i] * s[i]
    nb = bo.shape[0] - 1
    for k in range(nb):
        o, m = bo[k], bo[k + 1] - bo[k]
        y = x[o:o + m]
        if k > 0:
            op, mp = bo[k - 1], bo[k] - bo[k - 1]
            L = Lb[k - 1]
            for i in range(m):
                t = 0.0
                for j in range(mp):
                    t += L[i, j] * x[op + j]
                y[i] -= t
        _dense_lu_solve(Dlu[k], m, Dpiv[k], y)
    for k in range(nb - 2, -1, -1):
        o, m = bo[k], bo[k + 1] - bo[k]
        on, mn = bo[k + 1], bo[k + 2] - bo[k + 1]
        Gk = G[k]
        for i in range(m):
            t = 0.0
            for j in range(mn):
                t += Gk[i, j] * x[on + j]
            x[o + i] -= t
    for i in range(n):
        x[i] *= s[i]


# ----------------------------------------------------------------------------
# the factorization a Newton iteration keeps: block LU, band LU where it must
# ----------------------------------------------------------------------------

class Factors:
    """Work arrays of :func:`factor` / :func:`solve` for a matrix on ``free_index``.

    ``arrays`` is the tuple the kernels take: ``(bo, Dlu, Dpiv, G, Lb, lu, piv, s,
    mode)``, ``mode[0]`` 1 after a block LU, 2 after a band LU, 0 when none holds.
    """

    def __init__(self, free_index, n_nodes, kl, ku):
        bo = node_blocks(free_index, n_nodes)
        nb = bo.size - 1
        n = int(bo[-1])
        self.arrays = (bo, np.zeros((nb, 12, 12)), np.zeros((nb, 12), dtype=np.int64),
                       np.zeros((nb, 12, 12)), np.zeros((nb, 12, 12)),
                       np.zeros((n, 2 * kl + ku + 1)), np.zeros(n, dtype=np.int64), np.ones(n),
                       np.zeros(1, dtype=np.int64))


@njit(cache=CACHE)
def factor(ab, kl, ku, fac):
    """Factorize ``ab`` (LAPACK band layout) into ``fac`` (:class:`Factors`): the block
    LU, or the band LU when a block pivot is below :data:`BLOCK_PIVOT_MIN`.
    Returns False when the matrix is singular or not finite."""
    bo, Dlu, Dpiv, G, Lb, lu, piv, s, mode = fac
    mode[0] = 0
    if block_lu_factor(ab, kl, ku, bo, Dlu, Dpiv, G, Lb, s) >= BLOCK_PIVOT_MIN:
        mode[0] = 1
        return True
    if band_lu_factor(ab, kl, ku, lu, piv, s):
        mode[0] = 2
        return True
    return False


@njit(cache=CACHE)
def solve(fac, kl, ku, b, x):
    """``x = A^-1 b`` with the factors of :func:`factor` (``x`` may be ``b``)."""
    bo, Dlu, Dpiv, G, Lb, lu, piv, s, mode = fac
    if mode[0] == 1:
        block_lu_solve(bo, Dlu, Dpiv, G, Lb, s, b, x)
    else:
        band_lu_solve(lu, piv, s, kl, ku, b, x)
