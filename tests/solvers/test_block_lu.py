"""The compiled block-tridiagonal LU (yarn_env.linalg.block_lu) against dense solves."""
import numpy as np
import pytest

from yarn_env.linalg.banded import BandMatrix
from yarn_env.linalg.block_lu import (FIXED_BLOCK, FIXED_LAYOUT, Factors, block_lu_factor,
                                      block_lu_solve, factor, node_blocks, solve)


def _band(A, half):
    n = A.shape[0]
    B = BandMatrix(np.arange(n), half)
    for j in range(n):
        for i in range(max(0, j - half), min(n, j + half + 1)):
            B.ab[B.off + i - j, j] = A[i, j]
    return B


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
    fac = Factors(fi, n_nodes).arrays
    assert factor(B.ab, B.kl, B.ku, fac)
    assert np.array_equal(B.ab, _band(A, B.kl).ab)  # the input is not changed
    b = rng.normal(size=n)
    x = np.empty(n)
    solve(fac, b, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=0, atol=1e-11)
    solve(fac, b, b)  # in place
    np.testing.assert_allclose(b, x, rtol=0, atol=0)


def test_fixed_block_size_is_the_general_elimination_bit_for_bit():
    """Blocks of the cable's 6 coordinates: :func:`factor` and :func:`solve` take the path
    with the block size compiled as a constant; it gives the factors and the solution of the
    general path exactly (the same operations in the same order), and solves the matrix."""
    rng = np.random.default_rng(11)
    n_nodes = 9
    fi = np.arange(6 * n_nodes, dtype=np.int64)
    A, bo = _chain_matrix(rng, fi, n_nodes, diag=rng.uniform(1e-3, 3.0, 6 * n_nodes) + 3.0)
    B = _band(A, half=11)
    fast = Factors(fi, n_nodes).arrays
    assert fast[1].shape[1] == FIXED_BLOCK and np.all(np.diff(bo) == FIXED_BLOCK)
    assert fast[6].dtype == FIXED_LAYOUT
    general = tuple(a.copy() for a in fast[:6])
    assert factor(B.ab, B.kl, B.ku, fast)
    assert block_lu_factor(B.ab, B.kl, B.ku, *general, 0) >= 1e-8
    for a, g in zip(fast, general):
        assert np.array_equal(a, g)
    b = rng.normal(size=A.shape[0])
    x, y = np.empty_like(b), np.empty_like(b)
    solve(fast, b, x)
    block_lu_solve(*general, b, y, 0)
    assert np.array_equal(x, y)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=0, atol=1e-11)


def test_singular_block_is_refused():
    """A singular first diagonal block in a regular matrix: block elimination breaks down
    and says so (the generalized-alpha step is then halved)."""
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
    assert not factor(B.ab, 23, 23, Factors(fi, 3).arrays)


@pytest.mark.parametrize("bad", [0.0, np.nan, np.inf])
def test_zero_or_non_finite_entries_are_refused(bad):
    fi = _free_index(3, [])
    A, _ = _chain_matrix(np.random.default_rng(0), fi, 3, diag=6.0)
    A[4, 4] = bad
    assert not factor(_band(A, 23).ab, 23, 23, Factors(fi, 3).arrays)
    A[4, 4] = 6.0
    A[4, 5] = bad if bad != 0.0 else A[4, 5]
    assert factor(_band(A, 23).ab, 23, 23, Factors(fi, 3).arrays) == (bad == 0.0)


def test_newton_matrix_of_a_whipping_yarn():
    """The block LU solves the Newton matrix of Case 2 at dt = 2 ms as accurately as LAPACK."""
    from yarn_env.solvers import GeneralizedAlpha
    from yarn_env.physics.model import build_model
    from yarn_env.scene import load_scene
    from yarn_env.runtime.simulate import drive_to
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
    fac = Factors(m.free_index, m.n_nodes, m.block_offsets).arrays
    assert factor(band.ab, band.kl, band.ku, fac)
    A = band.to_dense()
    b = np.random.default_rng(0).normal(size=band.n)
    x = np.empty(band.n)
    solve(fac, b, x)
    assert band.factor()
    ref = band.solve(b)
    res = lambda y: np.max(np.abs(A @ y - b))
    assert res(x) <= 10 * res(ref) + 1e-12


def test_nonzeros_matvec_is_the_band_matvec_bit_for_bit():
    """The mass's nonzeros (``BandMatrix.nonzeros``, the residual's ``M_ff x``) give the band
    product to the last bit, with its zeros left out (the cable mass at 8 elements: 222 of 972
    band entries, x, y and z uncoupled)."""
    from yarn_env.physics.kernels import band_matvec, csr_matvec
    from yarn_env.physics.model import build_model
    from yarn_env.scene import load_scene
    from yarn_env.scene.bundled import bundled_scene

    mass = build_model(load_scene(bundled_scene("paper_piecing"))).mass
    indptr, indices, values = csr = mass.nonzeros()
    dense = mass.to_dense()
    assert values.size == np.count_nonzero(dense) < dense.size
    assert np.array_equal(dense[np.repeat(np.arange(mass.n), np.diff(indptr)), indices], values)
    rng = np.random.default_rng(2)
    for scale in (1.0, 1e6, 1e-9):
        x = rng.normal(size=mass.n) * scale
        out_band, out_csr = np.empty(mass.n), np.empty(mass.n)
        band_matvec(mass.ab, mass.off, x, out_band)
        csr_matvec(csr, x, out_csr)
        assert np.array_equal(out_band, out_csr)
        np.testing.assert_allclose(out_csr, dense @ x, rtol=1e-12, atol=0)
