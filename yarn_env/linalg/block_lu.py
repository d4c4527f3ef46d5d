"""Block-tridiagonal LU of the Newton matrices, as compiled kernels.

An element couples only its two nodes, so on the node-major free coordinates
every matrix of the model is block tridiagonal with one block per node (at
most 12 x 12 for the beam element, 6 x 6 for the cable). Block elimination, with partial pivoting inside each diagonal
block and none between blocks, costs about ``4 * 12^3`` operations per node
against about ``12 * 23 * 35`` for LAPACK's band LU (``dgbtrf``), and it is
exact in exact arithmetic. Without exchanges between blocks it is as stable as
the band LU only while the Schur complements stay well away from singular:
:func:`block_lu_factor` reports the smallest pivot relative to the largest entry
of its block, and :func:`factor` refuses a factorization below
:data:`BLOCK_PIVOT_MIN`. The generalized-alpha step then fails and is halved; a
shorter step weights the (positive definite) mass matrix more. Measured on the
Newton matrices of Case 2 under random gripper actions the smallest relative
pivot was 5e-6.

The matrix comes in LAPACK's general band layout ``ab (2 kl + ku + 1, n)``
with ``A[i, j]`` at ``ab[kl + ku + i - j, j]`` (as everywhere in the package),
and is equilibrated symmetrically first, as
:meth:`yarn_env.linalg.banded.BandMatrix.factor` does.
"""
from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.extending import overload

from ..physics.kernels import OUTER


#: smallest pivot, relative to the largest entry of its (equilibrated) block,
#: that :func:`factor` accepts
BLOCK_PIVOT_MIN = 1e-8
#: the block size compiled as a constant (the cable element's 6 coordinates per node): where
#: every block has it, :func:`factor` and :func:`solve` pass it as ``mb``, the loops over a
#: block have a known trip count and the compiler unrolls them (the same operations in the
#: same order: the same factors, bit for bit, in about 60 % of the time)
FIXED_BLOCK = 6
#: the rod element's block (6 centre-line coordinates and a director of 3), compiled as a
#: constant the same way
ROD_BLOCK = 9
#: the dtype of the :class:`Factors` layout marker: every block of :data:`FIXED_BLOCK`
#: coordinates, every block of :data:`ROD_BLOCK`, or any sizes. The layout is part of the
#: tuple's type, so a kernel is compiled for the one its model has (an unrolled path costs a
#: few seconds of compilation)
FIXED_LAYOUT, ROD_LAYOUT, GENERAL_LAYOUT = np.uint8, np.uint16, np.int8


def node_blocks(free_index, n_nodes):
    """Offsets ``bo (n_blocks + 1,)`` of the nodes' free coordinates (nodes without any
    are left out): block ``b`` is ``[bo[b], bo[b + 1])``."""
    dpn = free_index.size // n_nodes
    counts = [(free_index[dpn * i: dpn * i + dpn] >= 0).sum() for i in range(n_nodes)]
    bo = [0]
    for c in counts:
        if c:
            bo.append(bo[-1] + int(c))
    return np.array(bo, dtype=np.int64)


@njit(**OUTER, inline="always")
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


@njit(**OUTER, inline="always")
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


@njit(**OUTER, inline="always")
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


@njit(**OUTER, inline="always")
def _size(bo, b, mb):
    """The size of block ``b``: ``mb`` where it is given (a constant), else from ``bo``."""
    return mb if mb else bo[b + 1] - bo[b]


def _block_size(layout):
    """``mb`` of :func:`block_lu_factor` for a :class:`Factors` layout marker (compiled code
    only: :data:`FIXED_BLOCK`, :data:`ROD_BLOCK` or 0, a constant at compile time)."""
    raise NotImplementedError


@overload(_block_size, inline="always")
def _block_size_impl(layout):
    if not isinstance(layout, types.Array):
        return None
    if layout.dtype == types.uint8:
        return lambda layout: FIXED_BLOCK
    if layout.dtype == types.uint16:
        return lambda layout: ROD_BLOCK
    return lambda layout: 0


@njit(**OUTER, inline="always")
def block_lu_factor(ab, kl, ku, bo, Dlu, Dpiv, G, Lb, s, mb=0):
    """Factorize the block-tridiagonal ``S A S`` (``S = diag(s)``, ``s_i = 1/sqrt|A_ii|``).

    Parameters
    ----------
    ab : (2 kl + ku + 1, n) the matrix in LAPACK band layout (not changed)
    bo : (n_blocks + 1,) block offsets (:func:`node_blocks`)
    Dlu : (n_blocks, m, m) out: LU of the diagonal Schur complements (``m`` the
        largest block: the node's coordinates, 12 for the beam, 6 for the cable)
    Dpiv : (n_blocks, m) int64 out: their row exchanges
    G : (n_blocks, m, m) out: ``D_b^-1 U_b`` (``U_b`` the block right of ``D_b``)
    Lb : (n_blocks, m, m) out: the scaled blocks below the diagonal
    s : (n,) out: the equilibration
    mb : int
        0, or the size of every block (:data:`FIXED_BLOCK`, from the :class:`Factors`
        layout marker)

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
        o, m = bo[b], _size(bo, b, mb)
        D = Dlu[b]
        for i in range(m):
            for j in range(m):
                D[i, j] = ab[kv + i - j, o + j] * s[o + i] * s[o + j]
        if b > 0:
            op, mp = bo[b - 1], _size(bo, b - 1, mb)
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
            on, mn = bo[b + 1], _size(bo, b + 1, mb)
            Gb = G[b]
            for i in range(m):
                for j in range(mn):
                    Gb[i, j] = ab[kv + (o + i) - (on + j), on + j] * s[o + i] * s[on + j]
            _dense_lu_solve_rows(D, m, Dpiv[b], Gb, mn)
    return worst


@njit(**OUTER, inline="always")
def block_lu_solve(bo, Dlu, Dpiv, G, Lb, s, b, x, mb=0):
    """``x = A^-1 b`` from :func:`block_lu_factor`'s factors (``x`` may be ``b``; ``mb``
    as there)."""
    n = s.shape[0]
    for i in range(n):
        x[i] = b[i] * s[i]
    nb = bo.shape[0] - 1
    for k in range(nb):
        o, m = bo[k], _size(bo, k, mb)
        y = x[o:o + m]
        if k > 0:
            op, mp = bo[k - 1], _size(bo, k - 1, mb)
            L = Lb[k - 1]
            for i in range(m):
                t = 0.0
                for j in range(mp):
                    t += L[i, j] * x[op + j]
                y[i] -= t
        _dense_lu_solve(Dlu[k], m, Dpiv[k], y)
    for k in range(nb - 2, -1, -1):
        o, m = bo[k], _size(bo, k, mb)
        on, mn = bo[k + 1], _size(bo, k + 1, mb)
        Gk = G[k]
        for i in range(m):
            t = 0.0
            for j in range(mn):
                t += Gk[i, j] * x[on + j]
            x[o + i] -= t
    for i in range(n):
        x[i] *= s[i]


class Factors:
    """Work arrays of :func:`factor` / :func:`solve` for a matrix on ``free_index``
    (node-major blocks, or the block offsets ``bo`` of a model with extra coordinates,
    :attr:`~yarn_env.physics.model.Model.block_offsets`).

    ``arrays`` is the tuple the kernels take: ``(bo, Dlu, Dpiv, G, Lb, s)`` of
    :func:`block_lu_factor` and the layout marker ``(0,)``, of dtype :data:`FIXED_LAYOUT`
    where every block has :data:`FIXED_BLOCK` coordinates, :data:`ROD_LAYOUT` where every
    block has :data:`ROD_BLOCK`, else :data:`GENERAL_LAYOUT`.
    """

    def __init__(self, free_index, n_nodes, bo=None):
        bo = node_blocks(free_index, n_nodes) if bo is None else np.asarray(bo, dtype=np.int64)
        nb = bo.size - 1
        sizes = np.diff(bo)
        m = int(sizes.max())
        layout = (FIXED_LAYOUT if np.all(sizes == FIXED_BLOCK) else
                  ROD_LAYOUT if np.all(sizes == ROD_BLOCK) else GENERAL_LAYOUT)
        self.arrays = (bo, np.zeros((nb, m, m)), np.zeros((nb, m), dtype=np.int64),
                       np.zeros((nb, m, m)), np.zeros((nb, m, m)), np.ones(int(bo[-1])),
                       np.zeros(0, dtype=layout))


@njit(**OUTER)
def factor(ab, kl, ku, fac):
    """Factorize ``ab`` into ``fac`` (:class:`Factors`); False when the matrix is singular,
    not finite, or a block pivot is below :data:`BLOCK_PIVOT_MIN`."""
    bo, Dlu, Dpiv, G, Lb, s, layout = fac
    mb = _block_size(layout)
    return block_lu_factor(ab, kl, ku, bo, Dlu, Dpiv, G, Lb, s, mb) >= BLOCK_PIVOT_MIN


@njit(**OUTER)
def solve(fac, b, x):
    """``x = A^-1 b`` with the factors of :func:`factor` (``x`` may be ``b``)."""
    bo, Dlu, Dpiv, G, Lb, s, layout = fac
    mb = _block_size(layout)
    block_lu_solve(bo, Dlu, Dpiv, G, Lb, s, b, x, mb)
