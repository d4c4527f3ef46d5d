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


# ----------------------------------------------------------------------------
# block-tridiagonal LU
# ----------------------------------------------------------------------------

from yarn_env.band_lu import Factors, block_lu_factor, factor, node_blocks, solve  # noqa: E402


def _chain_matrix(rng, free_index, n_nodes, diag):
    """A random matrix with the model's coupling: node blocks, neighbours only."""
    bo = node_blocks(free_index, n_nodes)
    n = int(bo[-1])
    A = np.zeros((n, n))
    for b in range(bo.size - 1):
        for c in range(max(0, b - 1), min(bo.size - 1, b + 2)):
            A[bo[b]:bo[b + 1], bo[c]:bo[c + 1]] = rng.normal(size=(bo[b + 1] - bo[b],
                                                                    bo[c + 1] - bo[c]))
    A[np.diag_indices(n)] += diag
    return A, bo


def _free_index(n_nodes, prescribed):
    fi = -np.ones(12 * n_nodes, dtype=np.int64)
    keep = np.setdiff1d(np.arange(12 * n_nodes), prescribed)
    fi[keep] = np.arange(keep.size)
    return fi


@pytest.mark.parametrize("n_nodes, prescribed", [
    (2, []), (9, list(range(3))), (9, list(range(96, 108))), (17, list(range(12)) + [200])])
def test_block_lu_solves_chain_matrices(n_nodes, prescribed):
    """Node blocks of 12, 9, 11 or no free coordinates; diagonal entries from 1e-3 to 3
    (row exchanges inside the blocks)."""
    rng = np.random.default_rng(n_nodes + len(prescribed))
    fi = _free_index(n_nodes, prescribed)
    n = int((fi >= 0).sum())
    A, bo = _chain_matrix(rng, fi, n_nodes, diag=rng.uniform(1e-3, 3.0, n) + 6.0)
    B = _band(A, half=23 if n > 23 else n - 1)
    fac = Factors(fi, n_nodes, B.kl, B.ku).arrays
    assert factor(B.ab, B.kl, B.ku, fac) and fac[-1][0] == 1   # the block LU held
    b = rng.normal(size=n)
    x = np.empty(n)
    solve(fac, B.kl, B.ku, b, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=0, atol=1e-11)


def test_singular_block_falls_back_to_the_band_lu():
    """A singular first diagonal block in a regular matrix: block elimination breaks down,
    the band LU (row exchanges across blocks) solves it."""
    rng = np.random.default_rng(5)
    fi = _free_index(3, [])
    A, bo = _chain_matrix(rng, fi, 3, diag=0.0)
    u, sv, vt = np.linalg.svd(A[:12, :12])
    sv[-1] = 0.0
    A[:12, :12] = (u * sv) @ vt    # rank 11
    A[np.arange(12, 36), np.arange(12, 36)] += 8.0
    assert np.linalg.cond(A) < 1e8
    B = _band(A, 23)
    Dlu, Dp, G, L = (np.zeros((3, 12, 12)), np.zeros((3, 12), dtype=np.int64),
                     np.zeros((3, 12, 12)), np.zeros((3, 12, 12)))
    assert block_lu_factor(B.ab, 23, 23, bo, Dlu, Dp, G, L, np.zeros(36)) < 1e-8
    fac = Factors(fi, 3, 23, 23).arrays
    assert factor(B.ab, 23, 23, fac) and fac[-1][0] == 2
    b = rng.normal(size=36)
    x = np.empty(36)
    solve(fac, 23, 23, b, x)
    np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-8)


def test_newton_matrix_of_a_whipping_yarn():
    """The block LU solves the Newton matrix of Case 2 at dt = 2 ms as accurately as LAPACK."""
    from yarn_env.integrators import GeneralizedAlpha
    from yarn_env.model import build_model
    from yarn_env.scene import load_scene
    from yarn_env.simulate import drive_to
    sc = load_scene("scenes/paper_piecing.toml", ["solver.dt=2e-3"])
    m = build_model(sc)
    integ = GeneralizedAlpha(dt=2e-3, rho_inf=0.5)
    state = m.initial_state()
    integ.prepare(m, state)
    drive_to(m, integ, sc, state, 0.1)
    band = m.new_band()
    h = 2e-3
    bp = integ.beta * (1 - integ.alpha_f) / (1 - integ.alpha_m)
    gp = integ.gamma * (1 - integ.alpha_f) / (1 - integ.alpha_m)
    m.newton_matrix(band, state.q, state.v, state.t, 1.0, h * h * bp, h * gp)
    fac = Factors(m.free_index, m.n_nodes, band.kl, band.ku).arrays
    assert factor(band.ab, band.kl, band.ku, fac) and fac[-1][0] == 1
    A = band.to_dense()
    b = np.random.default_rng(0).normal(size=band.n)
    x = np.empty(band.n)
    solve(fac, band.kl, band.ku, b, x)
    assert band.factor()
    ref = band.solve(b)
    res = lambda y: np.max(np.abs(A @ y - b))
    assert res(x) <= 10 * res(ref) + 1e-12
