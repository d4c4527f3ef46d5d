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
