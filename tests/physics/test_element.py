"""The element's constants: shape functions, quadrature, mass matrix, gravity."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from yarn_env.physics.element import (QuadratureSet, disk_rule, gauss_lobatto_01,
                                      gravity_shape_integral, mass_matrix_8, shape_derivatives,
                                      shape_functions)

L_EL, D = 0.04, 0.00092


def test_nodal_values():
    S = shape_functions([0.0, L_EL], 0.0, 0.0, L_EL)
    np.testing.assert_allclose(S[0], [1, 0, 0, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(S[1], [0, 0, 0, 0, 1, 0, 0, 0], atol=1e-15)
    Sx, Sy, Sz = shape_derivatives(np.array([0.0, L_EL]), 0.0, 0.0, L_EL)
    # r_x at node A is e_2, at node B e_6; r_y at A is e_3, ...
    np.testing.assert_allclose(Sx[0], [0, 1, 0, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(Sx[1], [0, 0, 0, 0, 0, 1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(Sy[0], [0, 0, 1, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(Sz[1], [0, 0, 0, 0, 0, 0, 0, 1], atol=1e-15)


def test_rigid_motion_reproduced(rng):
    """S e reproduces any rigid placement of the straight element exactly."""
    R = Rotation.from_rotvec([0.7, -1.2, 2.0]).as_matrix()
    c = np.array([0.3, -0.1, 2.0])
    e = np.concatenate([c, R[:, 0], R[:, 1], R[:, 2], c + L_EL * R[:, 0], R[:, 0], R[:, 1], R[:, 2]])
    x = rng.uniform(0, L_EL, 20)
    y, z = rng.uniform(-D / 2, D / 2, (2, 20))
    S = shape_functions(x, y, z, L_EL)
    r = np.einsum("pk,kc->pc", S, e.reshape(8, 3))
    expected = c + np.stack([x, y, z], axis=1) @ R.T
    np.testing.assert_allclose(r, expected, atol=1e-14)


def test_derivatives_match_finite_differences(rng):
    x, y, z = rng.uniform(0, L_EL), rng.uniform(-D, D), rng.uniform(-D, D)
    h = 1e-7
    Sx, Sy, Sz = shape_derivatives(x, y, z, L_EL)
    for d, S_d in ((np.array([h, 0, 0]), Sx), (np.array([0, h, 0]), Sy), (np.array([0, 0, h]), Sz)):
        fd = (shape_functions(x + d[0], y + d[1], z + d[2], L_EL)
              - shape_functions(x - d[0], y - d[1], z - d[2], L_EL)) / (2 * h)
        np.testing.assert_allclose(S_d, fd, atol=1e-7)


def test_disk_rule_exact_to_degree_5():
    """Radon's rule against the exact moments of the disk, int y^a z^b dA."""
    R = 0.7
    y, z, w = disk_rule(R)
    from math import gamma, pi

    def exact(a, b):
        if a % 2 or b % 2:
            return 0.0
        # int_0^R r^(a+b+1) dr * int_0^2pi cos^a sin^b
        ang = 2 * gamma((a + 1) / 2) * gamma((b + 1) / 2) / gamma((a + b + 2) / 2)
        return R ** (a + b + 2) / (a + b + 2) * ang

    for a in range(6):
        for b in range(6 - a):
            assert np.isclose(np.sum(w * y**a * z**b), exact(a, b), rtol=1e-13, atol=1e-15), (a, b)
    assert np.isclose(w.sum(), pi * R**2)


def test_mass_matrix_closed_form_matches_quadrature():
    lam = 6.142e-4
    m8 = mass_matrix_8(L_EL, lam, D)
    qs = QuadratureSet.build(L_EL, D / 2, 5, "disk")   # S^T S is degree 6 in x: 5 points exact
    rho = lam / (np.pi * D**2 / 4)
    numeric = rho * np.einsum("g,gi,gj->ij", qs.w, qs.S, qs.S)
    np.testing.assert_allclose(m8, numeric, rtol=1e-12, atol=1e-22)
    assert np.allclose(m8, m8.T)
    assert np.all(np.linalg.eigvalsh(m8) > 0)


def test_mass_matrix_total_mass():
    """A unit translation carries the element's mass lambda l (Table 1 linear density)."""
    lam = 6.142e-4
    M = np.kron(mass_matrix_8(L_EL, lam, D), np.eye(3))
    u = np.zeros(24)
    u[[0, 12]] = 1.0      # translate node positions along x; gradients unchanged
    assert np.isclose(u @ M @ u, lam * L_EL, rtol=1e-14)


def test_gravity_integral():
    lam = 6.142e-4
    s = gravity_shape_integral(L_EL, lam)
    qs = QuadratureSet.build(L_EL, D / 2, 4, "disk")
    rho = lam / (np.pi * D**2 / 4)
    np.testing.assert_allclose(s, rho * qs.w @ qs.S, rtol=1e-12, atol=1e-20)
    assert np.isclose(s[0] + s[4], lam * L_EL)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_gauss_lobatto_rule(n):
    """Both ends among the points; exact for x^k up to degree 2 n - 3, not beyond."""
    x, w = gauss_lobatto_01(n)
    assert x[0] == 0.0 and x[-1] == 1.0 and np.all(np.diff(x) > 0) and np.all(w > 0)
    for k in range(2 * n - 2):
        assert w @ x**k == pytest.approx(1.0 / (k + 1), abs=1e-14)
    assert abs(w @ x ** (2 * n - 2) - 1.0 / (2 * n - 1)) > 1e-6
