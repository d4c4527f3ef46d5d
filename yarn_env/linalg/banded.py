"""Band matrices on the free coordinates, factorized with LAPACK's ``gbtrf``.

The ANCF mesh couples only the coordinates of each element (24 for the beam, 12 for the cable), so every
matrix of the model (mass, stiffness, damping, Newton matrix) is banded with a
half bandwidth of at most 23 coordinates. Storage follows LAPACK's general band
layout with room for the fill-in of partial pivoting: ``A[i, j]`` sits at
``ab[kl + ku + i - j, j]`` in an array of shape ``(2 kl + ku + 1, n)``.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from ..physics import kernels


class BandMatrix:
    """A square band matrix over the free coordinates.

    Parameters
    ----------
    free_index : (n_dof,) int
        Free-coordinate index of each full coordinate, ``-1`` if prescribed.
    half : int
        Half bandwidth ``kl = ku``.
    """

    def __init__(self, free_index: np.ndarray, half: int):
        self.free_index = np.ascontiguousarray(free_index, dtype=np.int64)
        self.n = int(np.count_nonzero(self.free_index >= 0))
        self.kl = self.ku = int(half)
        self.off = self.kl + self.ku
        self.ab = np.zeros((2 * self.kl + self.ku + 1, self.n))
        self._work = np.zeros((2 * self.kl + self.ku + 1, self.n), order="F")
        self._s = np.empty(self.n)
        self._lu = None
        self._piv = None

    def zero(self) -> None:
        self.ab[:] = 0.0

    def copy_scaled_from(self, other: "BandMatrix", scale: float) -> None:
        """``self = scale * other`` (same layout)."""
        np.multiply(other.ab, scale, out=self.ab)

    def add_sparse(self, A) -> None:
        """Add the free-free entries of a full ``(n_dof, n_dof)`` scipy sparse matrix."""
        coo = A.tocoo()
        i, j = self.free_index[coo.row], self.free_index[coo.col]
        keep = (i >= 0) & (j >= 0)
        i, j = i[keep], j[keep]
        if np.any(np.abs(i - j) > self.kl):
            raise ValueError("the matrix has entries outside the band")
        np.add.at(self.ab, (self.off + i - j, j), coo.data[keep])

    def to_dense(self) -> np.ndarray:
        """Dense ``(n, n)`` copy (for tests and small problems)."""
        A = np.zeros((self.n, self.n))
        for j in range(self.n):
            lo, hi = max(0, j - self.ku), min(self.n, j + self.kl + 1)
            for i in range(lo, hi):
                A[i, j] = self.ab[self.off + i - j, j]
        return A

    def nonzeros(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nonzero entries by rows, ``(indptr (n + 1,), indices (nnz,), values (nnz,))``
        int64, int64, float64 (CSR, columns ascending): for :func:`~yarn_env.physics.kernels.csr_matvec`
        on a matrix that no longer changes (the mass). A copy: later changes of ``ab`` are not in it."""
        A = self.to_dense()
        nz = A != 0.0
        indptr = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(nz.sum(axis=1), out=indptr[1:])
        return indptr, np.nonzero(nz)[1].astype(np.int64), A[nz]

    def matvec(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(self.n) if out is None else out
        kernels.band_matvec(self.ab, self.off, x, out)
        return out

    def factor(self) -> bool:
        """LU-factorize a copy (with symmetric diagonal equilibration); False if singular.

        The Newton matrices of a slender yarn mix entries that differ by many
        orders of magnitude (stiff stretching, soft torsion of the section);
        scaling rows and columns by ``1 / sqrt(|A_ii|)`` before the pivoted LU
        keeps the soft directions from drowning in round-off.
        """
        s = self._s
        scaled = self._work
        if not kernels.band_equilibrate(self.ab, self.off, self.kl, s, scaled):
            self._lu = None
            return False
        lu, piv, info = lapack.dgbtrf(scaled, self.kl, self.ku, overwrite_ab=1)
        if info != 0:
            self._lu = None
            return False
        self._lu, self._piv, self._scale = lu, piv, s
        return True

    @property
    def factored(self) -> bool:
        return self._lu is not None

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve ``A x = b`` with the last factorization."""
        x, info = lapack.dgbtrs(self._lu, self.kl, self.ku, b * self._scale, self._piv)
        if info != 0:  # pragma: no cover - LAPACK argument error
            raise RuntimeError(f"dgbtrs failed with info={info}")
        return x * self._scale


def half_bandwidth(free_index: np.ndarray, n_el: int) -> int:
    """Largest ``|i - j|`` between free coordinates that share an element (node-major
    coordinates, the same number per node)."""
    h = 0
    dpn = free_index.size // (n_el + 1)
    for e in range(n_el):
        idx = free_index[dpn * e: dpn * e + 2 * dpn]
        idx = idx[idx >= 0]
        if idx.size:
            h = max(h, int(idx.max() - idx.min()))
    return h
