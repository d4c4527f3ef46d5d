"""The compiled band LU (yarn_env.band_lu) against dense LAPACK solves."""
import numpy as np
import pytest

from yarn_env.band_lu import band_lu_factor, band_lu_solve
from yarn_env.banded import BandMatrix


def _band(A, half):
    n = A.shape[0]
    B = BandMatrix(np.arange(n), half)
    for j in range(n):
        for i in range(max(0, j - half), min(n, j + half + 1)):
            B.ab[B.off + i - j, j] = A[i, j]
    return B


def _random_band(rng, n, half, diag):
    i, j = np.indices((n, n))
    A = np.where(np.abs(i - j) <= half, rng.normal(size=(n, n)), 0.0)
    A[np.diag_indices(n)] = diag
    return A


def _factor(B):
    n = B.n
    lu = np.zeros((n, B.ab.shape[0]))
    piv = np.zeros(n, dtype=np.int64)
    s = np.zeros(n)
    ok = band_lu_factor(B.ab, B.kl, B.ku, lu, piv, s)
    return ok, lu, piv, s


@pytest.mark.parametrize("n, half", [(1, 0), (5, 2), (40, 3), (96, 23), (30, 29)])
def test_solve_matches_dense(n, half):
    rng = np.random.default_rng(n + half)
    # small diagonal entries: the LU must exchange rows to stay accurate
    A = _random_band(rng, n, half, diag=rng.uniform(1e-3, 1e-2, n) * rng.choice([-1, 1], n))
    B = _band(A, half)
    ok, lu, piv, s = _factor(B)
    assert ok
    if n > 1 and half > 0:
        assert np.any(piv != np.arange(n))  # pivoting happened
    b = rng.normal(size=n)
    x = np.empty(n)
    band_lu_solve(lu, piv, s, B.kl, B.ku, b, x)
    ref = np.linalg.solve(A, b)
    assert np.max(np.abs(x - ref)) <= 1e-10 * np.max(np.abs(ref)) * np.linalg.cond(A) ** 0.5
    # the same as LAPACK's band LU used by BandMatrix
    assert B.factor()
    np.testing.assert_allclose(x, B.solve(b), rtol=0, atol=1e-9 * np.max(np.abs(ref)))
    assert np.array_equal(B.ab, _band(A, half).ab)  # the input is not changed


def test_solve_in_place():
    rng = np.random.default_rng(3)
    A = _random_band(rng, 20, 4, diag=5.0)
    B = _band(A, 4)
    ok, lu, piv, s = _factor(B)
    b = rng.normal(size=20)
    ref = np.linalg.solve(A, b)
    band_lu_solve(lu, piv, s, 4, 4, b, b)
    np.testing.assert_allclose(b, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("bad", [0.0, np.nan, np.inf])
def test_zero_or_non_finite_diagonal_is_refused(bad):
    A = _random_band(np.random.default_rng(0), 10, 2, diag=4.0)
    A[4, 4] = bad
    assert not _factor(_band(A, 2))[0]


def test_singular_matrix_is_refused():
    """Two equal rows: a zero pivot appears and the factorization reports it."""
    A = _random_band(np.random.default_rng(1), 8, 1, diag=3.0)
    A[5, 4:7] = A[4, 4:7] = [1.0, 1.0, 0.0]
    A[4, 3] = A[5, 3] = 0.0
    A[4, 6] = 0.0
    assert not _factor(_band(A, 2))[0]
