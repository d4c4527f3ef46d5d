"""The ANCF cable element: shape functions, mass, invariants, derivatives, beam theory, elastica."""
import functools
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sl
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from yarn_env.physics import cable as cb

SCENES = Path(__file__).resolve().parents[2] / "scenes"
G = 9.81


class Yarn:
    """Section and material of a scene's yarn: EA = E pi d^2/4, EI = E pi d^4/64."""

    def __init__(self, L, d, E, rho):
        self.L, self.d, self.E, self.rho = L, d, E, rho
        self.EA = E * np.pi * d**2 / 4
        self.EI = E * np.pi * d**4 / 64

    @classmethod
    def of_scene(cls, name, E=None):
        y = tomllib.loads((SCENES / name).read_text())["yarn"]
        return cls(y["length"], y["diameter"], y["E_L"] if E is None else E, y["linear_density"])


CASE1 = Yarn.of_scene("paper_drop.toml")
CASE2 = Yarn.of_scene("paper_piecing.toml")


# ------------------------------------------------------------------ helpers

def _line(n_el, l, t, origin=(0.0, 0.0, 0.0)):
    """Nodal coordinates (6 (n_el + 1),) of a straight, unstretched cable along unit ``t``."""
    q = np.zeros(6 * (n_el + 1))
    for i in range(n_el + 1):
        q[6 * i:6 * i + 3] = np.asarray(origin) + i * l * np.asarray(t)
        q[6 * i + 3:6 * i + 6] = t
    return q


def _arc(n_el, l, radius, stretch=1.0):
    """Nodal coordinates of a helix-like 3D curve (curvature and torsion), slopes scaled."""
    s = np.arange(n_el + 1) * l
    c = 0.3
    r = np.stack([radius * np.cos(s / radius), radius * np.sin(s / radius), c * s], axis=1)
    rx = np.stack([-np.sin(s / radius), np.cos(s / radius), np.full_like(s, c)], axis=1)
    return np.concatenate([r, stretch * rx / np.sqrt(1 + c * c)], axis=1).reshape(-1)


def _assemble(ke_all):
    n_el = ke_all.shape[0]
    K = np.zeros((6 * n_el + 6, 6 * n_el + 6))
    for e in range(n_el):
        K[6 * e:6 * e + 12, 6 * e:6 * e + 12] += ke_all[e]
    return K


def _mass(n_el, l, rho):
    M = np.zeros((6 * n_el + 6, 6 * n_el + 6))
    m12 = np.kron(cb.mass_matrix_4(l, rho), np.eye(3))
    for e in range(n_el):
        M[6 * e:6 * e + 12, 6 * e:6 * e + 12] += m12
    return M


def _force(q, n_el, qd, EA, EI):
    out = np.zeros_like(q)
    cb.cable_elastic_force(q, n_el, qd.ax, qd.bd, EA, EI, out)
    return out


def _tangent(q, n_el, qd, EA, EI):
    ke = np.zeros((n_el, 12, 12))
    cb.cable_elastic_tangents(q, n_el, qd.ax, qd.bd, EA, EI, ke)
    return _assemble(ke)


def _kv(q, v, n_el, qd, etaA, etaI):
    out = np.zeros_like(q)
    cb.cable_kv_force(q, v, n_el, qd.ax, qd.bd, etaA, etaI, out)
    return out


def _fd_jacobian(f, x, h=1e-6):
    """Central finite differences of ``f`` at ``x``, column by column."""
    cols = []
    for i in range(x.size):
        d = np.zeros_like(x)
        d[i] = h
        cols.append((f(x + d) - f(x - d)) / (2 * h))
    return np.stack(cols, axis=1)


def _deformed(n_el, l, rng):
    """A random, strongly deformed 3D state: a curved, stretched line plus noise."""
    return _arc(n_el, l, 2.0 * l, stretch=1.05) + 0.05 * l * rng.standard_normal(6 * n_el + 6)


def solve_static(yarn, n_el, theta_deg=0.0, axial_points=None, steps=20):
    """Static equilibrium under self weight of a cable clamped at node 0 (position and
    slope), ``theta_deg`` below the horizontal +x, gravity along -z: dense Newton with
    ``steps`` equal load steps, in the x-z plane. Returns q (6 (n_el + 1),)."""
    l = yarn.L / n_el
    qd = cb.CableQuadrature(l) if axial_points is None else cb.CableQuadrature(l, axial_points)
    th = np.radians(theta_deg)
    q = _line(n_el, l, (np.cos(th), 0.0, -np.sin(th)))
    fg = np.zeros_like(q)
    fe = cb.gravity_force(l, yarn.rho, [0.0, 0.0, -G])
    for e in range(n_el):
        fg[6 * e:6 * e + 12] += fe
    free = np.array([6 * i + c for i in range(1, n_el + 1) for c in (0, 2, 3, 5)])
    for lam in np.linspace(1.0 / steps, 1.0, steps):
        for _ in range(30):
            R = lam * fg + _force(q, n_el, qd, yarn.EA, yarn.EI)
            K = _tangent(q, n_el, qd, yarn.EA, yarn.EI)
            dq = sl.solve(K[np.ix_(free, free)], R[free], assume_a="sym")
            q[free] += dq
            if np.max(np.abs(dq)) < 1e-11:
                break
        else:
            raise AssertionError(f"Newton did not converge at load factor {lam}")
    return q


@functools.lru_cache(maxsize=None)
def elastica_tip(yarn, theta_deg=0.0):
    """Tip (x, z) [m] of the inextensible heavy elastica clamped ``theta_deg`` below +x.

    ``EI theta'' = w (L - s) cos(theta)`` (moment balance of the part beyond s, w = rho g),
    ``theta(0) = -theta_deg``, ``theta'(L) = 0``: shooting on ``theta'(0)`` in
    ``[-w L^2 / (2 EI), 0]`` (the root moment is at most that of the horizontal cable);
    of the roots, the one of least potential energy (elastic + gravity).
    """
    w, L, EI = yarn.rho * G, yarn.L, yarn.EI

    def rhs(s, y):
        return [np.cos(y[2]), np.sin(y[2]), y[3], w / EI * (L - s) * np.cos(y[2]),
                0.5 * EI * y[3] ** 2 + w * y[1]]

    def end(k0):
        sol = solve_ivp(rhs, (0.0, L), [0.0, 0.0, -np.radians(theta_deg), k0, 0.0],
                        method="DOP853", rtol=1e-12, atol=1e-14)
        return sol.y[:, -1]

    grid = np.linspace(-w * L**2 / (2 * EI), 0.0, 61)
    f = [end(k)[3] for k in grid]
    roots = [brentq(lambda k: end(k)[3], grid[i], grid[i + 1], xtol=1e-13)
             for i in range(len(grid) - 1) if f[i] * f[i + 1] < 0]
    assert roots, "no elastica solution in the bracket"
    best = min((end(r) for r in roots), key=lambda y: y[4])
    return best[0], best[1]


def tip_error_mm(yarn, n_el, theta_deg=0.0, axial_points=None, ref=None):
    q = solve_static(yarn, n_el, theta_deg, axial_points)
    ref = elastica_tip(yarn, theta_deg) if ref is None else ref
    return 1e3 * np.hypot(q[-6] - ref[0], q[-4] - ref[1])


# ---------------------------------------------------------- constants

L_EL = 0.04


def test_nodal_values_and_partition_of_unity(rng):
    N = cb.shape_functions([0.0, L_EL], L_EL)
    np.testing.assert_allclose(N, [[1, 0, 0, 0], [0, 0, 1, 0]], atol=1e-15)
    sx, _ = cb.shape_derivatives([0.0, L_EL], L_EL)
    np.testing.assert_allclose(sx, [[0, 1, 0, 0], [0, 0, 0, 1]], atol=1e-14)
    x = rng.uniform(0, L_EL, 30)
    N = cb.shape_functions(x, L_EL)
    sx, sxx = cb.shape_derivatives(x, L_EL)
    np.testing.assert_allclose(N[:, 0] + N[:, 2], 1.0, atol=1e-15)
    np.testing.assert_allclose(sx[:, 0] + sx[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(sxx[:, 0] + sxx[:, 2], 0.0, atol=1e-9)


def test_any_cubic_centre_line_is_reproduced(rng):
    """Nodal values [p(0), p'(0), p(l), p'(l)] of a cubic p(x) reproduce p, p', p''."""
    polys = [np.polynomial.Polynomial(rng.standard_normal(4)) for _ in range(3)]

    def p(x, d=0):
        return np.stack([c.deriv(d)(x) for c in polys], axis=-1)

    x = rng.uniform(0, L_EL, 25)
    e = np.stack([p(0.0), p(0.0, 1), p(L_EL), p(L_EL, 1)])
    N = cb.shape_functions(x, L_EL)
    sx, sxx = cb.shape_derivatives(x, L_EL)
    np.testing.assert_allclose(N @ e, p(x), atol=1e-13)
    np.testing.assert_allclose(sx @ e, p(x, 1), atol=1e-11)
    np.testing.assert_allclose(sxx @ e, p(x, 2), atol=1e-9)


def test_derivatives_match_finite_differences(rng):
    x = rng.uniform(0.001, L_EL - 0.001, 5)
    h = 1e-6
    sx, sxx = cb.shape_derivatives(x, L_EL)
    np.testing.assert_allclose(
        sx, (cb.shape_functions(x + h, L_EL) - cb.shape_functions(x - h, L_EL)) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(
        sxx, (cb.shape_derivatives(x + h, L_EL)[0] - cb.shape_derivatives(x - h, L_EL)[0]) / (2 * h),
        rtol=1e-7, atol=1e-4)


def test_quadrature_tables():
    qd = cb.CableQuadrature(L_EL, 2, 4)
    (sxa, wa), (sxb, sxxb, wb) = qd.ax, qd.bd
    assert sxa.shape == (2, 4) and sxb.shape == sxxb.shape == (4, 4) and wb.shape == (4,)
    assert np.isclose(wa.sum(), L_EL) and np.isclose(wb.sum(), L_EL)
    # int_0^l N0'^2 dx = 6 / (5 l): degree 4, exact with 3 or more points
    exact = 6 / (5 * L_EL)
    assert np.isclose(np.sum(wb * sxb[:, 0] ** 2), exact, rtol=1e-13)
    assert not np.isclose(np.sum(wa * sxa[:, 0] ** 2), exact, rtol=1e-3)   # 2 points: reduced
    assert cb.CableQuadrature(L_EL).axial_points == cb.DEFAULT_AXIAL_POINTS
    with pytest.raises(ValueError, match="axial_points = 0"):
        cb.CableQuadrature(L_EL, 0)
    with pytest.raises(ValueError, match="bending_points = 2.5"):
        cb.CableQuadrature(L_EL, 2, 2.5)
    with pytest.raises(ValueError, match="element length"):
        cb.CableQuadrature(-1.0)


def test_mass_matrix_closed_form_spd_and_total_mass():
    lam = CASE1.rho
    m4 = cb.mass_matrix_4(L_EL, lam)
    x, w = np.polynomial.legendre.leggauss(4)           # N^T N is degree 6: 4 points exact
    x, w = 0.5 * L_EL * (x + 1), 0.5 * L_EL * w
    N = cb.shape_functions(x, L_EL)
    np.testing.assert_allclose(m4, lam * np.einsum("g,gi,gj->ij", w, N, N), rtol=1e-12, atol=1e-20)
    M = np.kron(m4, np.eye(3))
    assert np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)
    t = np.array([0.3, -0.5, 0.8])
    u = np.concatenate([t, 0 * t, t, 0 * t])              # a translation by t
    assert np.isclose(u @ M @ u, lam * L_EL * t @ t, rtol=1e-13)


def test_gravity_force_closed_form_matches_quadrature():
    g = np.array([0.0, 1.0, -9.81])
    x, w = np.polynomial.legendre.leggauss(3)
    x, w = 0.5 * L_EL * (x + 1), 0.5 * L_EL * w
    N = cb.shape_functions(x, L_EL)
    numeric = CASE1.rho * np.kron(w @ N, g)
    np.testing.assert_allclose(cb.gravity_force(L_EL, CASE1.rho, g), numeric, rtol=1e-13)
    # the weight of a translating element: its position rows sum to m g
    f = cb.gravity_force(L_EL, CASE1.rho, g).reshape(4, 3)
    np.testing.assert_allclose(f[0] + f[2], CASE1.rho * L_EL * g, rtol=1e-13)


# ------------------------------------------------ invariants and derivatives

ROTATIONS = ([0.0, 0.0, 0.0], [0.3, 1.0, -0.5], [np.pi / 2, 0.0, 0.0], [2.0, -2.5, 1.0])


def _moved(q, R, c):
    """Rigid motion ``r -> R r + c``, ``r_x -> R r_x`` of nodal coordinates."""
    nodes = q.reshape(-1, 2, 3) @ R.T
    nodes[:, 0, :] += c
    return nodes.reshape(-1)


@pytest.mark.parametrize("axial_points", [2, 3])
def test_rigid_motion_of_the_straight_cable_gives_zero_force(axial_points):
    n_el, l = 3, L_EL
    qd = cb.CableQuadrature(l, axial_points)
    q0 = _line(n_el, l, (1.0, 0.0, 0.0))
    for rotvec in ROTATIONS:
        q = _moved(q0, Rotation.from_rotvec(rotvec).as_matrix(), [1.0, -2.0, 0.5])
        Q = _force(q, n_el, qd, CASE1.EA, CASE1.EI)
        # a strain of 1e-13 would give |Q| ~ EA 1e-13 ~ 7e-12 N: round-off only
        assert np.max(np.abs(Q)) < 1e-11
        assert abs(cb.cable_elastic_energy(q, n_el, qd.ax, qd.bd, CASE1.EA, CASE1.EI)) < 1e-22
        # |r'| from positions ~ 2 m times dN/dx ~ 40 /m: round-off ~ 1e-14
        assert np.max(np.abs(cb.cable_axial_strain(q, n_el, qd.ax[0]))) < 1e-13
        # a rigid velocity: spin w about the origin plus a translation
        v = np.cross([0.7, -0.2, 1.1], q.reshape(-1, 3)).reshape(-1) + np.tile(
            [0.2, 0.1, -0.3, 0, 0, 0], n_el + 1)
        assert np.max(np.abs(_kv(q, v, n_el, qd, 2.0, 1e-3))) < 1e-12


def test_rigid_motion_of_a_curved_cable_is_covariant(rng):
    """A bent, stretched cable moved rigidly: same energy, force rotated with it; the
    tangent maps a translation to zero and an infinitesimal rotation w x q to -w x Q."""
    n_el, l = 3, L_EL
    qd = cb.CableQuadrature(l, 2)
    EA, EI = 1.0, 1e-3
    q0 = _deformed(n_el, l, rng)
    U0 = cb.cable_elastic_energy(q0, n_el, qd.ax, qd.bd, EA, EI)
    Q0 = _force(q0, n_el, qd, EA, EI)
    assert U0 > 0 and np.max(np.abs(Q0)) > 1e-3
    for rotvec in ROTATIONS[1:]:
        R = Rotation.from_rotvec(rotvec).as_matrix()
        q = _moved(q0, R, [0.4, 0.1, -1.0])
        assert np.isclose(cb.cable_elastic_energy(q, n_el, qd.ax, qd.bd, EA, EI), U0, rtol=1e-12)
        np.testing.assert_allclose(_force(q, n_el, qd, EA, EI), _moved(Q0, R, 0.0),
                                   atol=1e-12 * np.max(np.abs(Q0)))
    K = _tangent(q0, n_el, qd, EA, EI)
    scale = np.max(np.abs(K))
    for t in np.eye(3):
        assert np.max(np.abs(K @ np.tile(np.r_[t, 0, 0, 0], n_el + 1))) < 1e-12 * scale
        wq = np.cross(t, q0.reshape(-1, 3)).reshape(-1)
        wQ = np.cross(t, Q0.reshape(-1, 3)).reshape(-1)
        np.testing.assert_allclose(K @ wq, -wQ, atol=1e-11 * scale)


@pytest.mark.parametrize("axial_points", [2, 3])
@pytest.mark.parametrize("EA, EI", [(1.0, 0.0), (0.0, 1.0), (CASE1.EA, CASE1.EI)])
def test_elastic_force_and_tangent_against_finite_differences(axial_points, EA, EI, rng):
    """Force = -grad U and tangent = -dQ/dq (both by central differences) at a random state,
    the axial and the bending part each alone and at the Table 1 ratio."""
    n_el, l = 3, L_EL
    qd = cb.CableQuadrature(l, axial_points)
    q = _deformed(n_el, l, rng)
    Q = _force(q, n_el, qd, EA, EI)
    grad = _fd_jacobian(lambda x: np.atleast_1d(
        cb.cable_elastic_energy(x, n_el, qd.ax, qd.bd, EA, EI)), q)[0]
    assert np.max(np.abs(-grad - Q)) < 1e-6 * np.max(np.abs(Q))
    K = _tangent(q, n_el, qd, EA, EI)
    Kfd = -_fd_jacobian(lambda x: _force(x, n_el, qd, EA, EI), q)
    assert np.max(np.abs(K - Kfd)) < 1e-6 * np.max(np.abs(K))
    np.testing.assert_allclose(K, K.T, atol=1e-12 * np.max(np.abs(K)))


def _noise(n_el, l):
    """Amplitude [m] of the nearly straight state's noise, ``delta l^2 / 6``."""
    return cb.curvature_scale(n_el * l) * l * l / 6


def _nearly_straight(n_el, l, rng):
    """A straight line plus noise of ``delta l^2 / 6``: ``|k|`` of the order of the
    curvature scale ``delta = CURVATURE_SMOOTHING / (n_el l)`` at the bending points."""
    return _line(n_el, l, (0.6, 0.0, 0.8)) + _noise(n_el, l) * rng.standard_normal(6 * n_el + 6)


@pytest.mark.parametrize("state", ["deformed", "nearly_straight"])
@pytest.mark.parametrize("etaA, etaI", [(1.0, 0.0), (0.0, 1.0), (2.0, 3e-3)])
def test_kelvin_voigt_jacobians_against_finite_differences(etaA, etaI, state, rng):
    """cq (-dQ/dq) and cv (-dQ/dv) against central differences, bent (|k| >> delta) and
    nearly straight (|k| ~ delta, where W turns fastest: the step changes k by 1e-3
    delta)."""
    n_el, l = 3, L_EL
    qd = cb.CableQuadrature(l, 2)
    q = _deformed(n_el, l, rng) if state == "deformed" else _nearly_straight(n_el, l, rng)
    h = 1e-6 if state == "deformed" else 1e-3 * _noise(n_el, l)
    if state == "nearly_straight":
        k = _strains_at(q, n_el, l, 0.5 * l * (np.polynomial.legendre.leggauss(3)[0] + 1))[1]
        km = np.linalg.norm(k, axis=-1)
        delta = cb.curvature_scale(n_el * l)
        assert 0.05 * delta < np.median(km) < 20 * delta
    v = rng.standard_normal(q.size)
    ke = np.zeros((n_el, 12, 12))
    for cq, cv in ((1.0, 0.0), (0.0, 1.0)):
        cb.cable_kv_tangents(q, v, n_el, qd.ax, qd.bd, etaA, etaI, cq, cv, ke)
        K = _assemble(ke)
        if cq:
            Kfd = -_fd_jacobian(lambda x: _kv(x, v, n_el, qd, etaA, etaI), q, h)
        else:
            Kfd = -_fd_jacobian(lambda x: _kv(q, x, n_el, qd, etaA, etaI), v)
            np.testing.assert_allclose(K, K.T, atol=1e-12 * np.max(np.abs(K)))
        assert np.max(np.abs(K - Kfd)) < 1e-6 * np.max(np.abs(K)), (cq, cv)
    # cq, cv combine linearly
    cb.cable_kv_tangents(q, v, n_el, qd.ax, qd.bd, etaA, etaI, 0.3, 2.0, ke)
    Kc = _assemble(ke)
    parts = []
    for cq, cv in ((1.0, 0.0), (0.0, 1.0)):
        cb.cable_kv_tangents(q, v, n_el, qd.ax, qd.bd, etaA, etaI, cq, cv, ke)
        parts.append(_assemble(ke))
    np.testing.assert_allclose(Kc, 0.3 * parts[0] + 2.0 * parts[1], atol=1e-13 * np.max(np.abs(Kc)))


def _strains_at(q, n_el, l, x):
    """Python reference: eps and k = r' x r'' / |r'|^3 at local points x of every element."""
    sx, sxx = cb.shape_derivatives(x, l)
    e = np.lib.stride_tricks.sliding_window_view(q, 12)[::6].reshape(n_el, 4, 3)
    a, b = np.einsum("pk,ekc->epc", sx, e), np.einsum("pk,ekc->epc", sxx, e)
    s = np.sum(a * a, axis=-1)
    return 0.5 * (s - 1), np.cross(a, b) / s[..., None] ** 1.5


def _gauss_points(l, p):
    x, w = np.polynomial.legendre.leggauss(p)
    return 0.5 * l * (x + 1), 0.5 * l * w


def _damped_rate_squared(k, k_dot, length):
    """``k_dot . W k_dot`` with ``W = (delta^2 I + k k^T) / (|k|^2 + delta^2)``, delta =
    CURVATURE_SMOOTHING / length: the squared rate of ``|k|`` plus the rotation of ``k``
    weighted by ``delta^2 / (|k|^2 + delta^2)``."""
    d2 = cb.curvature_scale(length) ** 2
    s = np.sum(k * k, axis=-1) + d2
    return (np.sum(k * k_dot, axis=-1) ** 2 + d2 * np.sum(k_dot * k_dot, axis=-1)) / s


@pytest.mark.parametrize("state", ["deformed", "nearly_straight"])
def test_kelvin_voigt_power_is_the_strain_rate_dissipation(state, rng):
    """v . Q_kv = -int (etaA eps_dot^2 + etaI k_dot . W k_dot) dx, the rates by differences
    along v; bent, k_dot . W k_dot is kappa_dot^2 (kappa = |k|) to (delta / |k|)^2."""
    n_el, l = 3, L_EL
    qd = cb.CableQuadrature(l, 2, 3)
    etaA, etaI = 2.0, 3e-3
    q = _deformed(n_el, l, rng) if state == "deformed" else _nearly_straight(n_el, l, rng)
    v = rng.standard_normal(q.size)
    h = 1e-6 if state == "deformed" else 1e-3 * _noise(n_el, l)
    (xa, wa), (xb, wb) = _gauss_points(l, 2), _gauss_points(l, 3)
    eps_dot = (_strains_at(q + h * v, n_el, l, xa)[0] - _strains_at(q - h * v, n_el, l, xa)[0]) / (2 * h)
    k = _strains_at(q, n_el, l, xb)[1]
    k_dot = (_strains_at(q + h * v, n_el, l, xb)[1] - _strains_at(q - h * v, n_el, l, xb)[1]) / (2 * h)
    rate2 = _damped_rate_squared(k, k_dot, n_el * l)
    for eA, eI in ((etaA, etaI), (0.0, etaI)):
        power = -(eA * np.sum(wa * eps_dot**2) + eI * np.sum(wb * rate2))
        assert power < 0
        assert np.isclose(v @ _kv(q, v, n_el, qd, eA, eI), power, rtol=1e-6)
    if state == "deformed":
        kappa_dot = np.sum(k * k_dot, axis=-1) / np.linalg.norm(k, axis=-1)
        rel = (cb.curvature_scale(n_el * l) / np.min(np.linalg.norm(k, axis=-1))) ** 2
        np.testing.assert_allclose(rate2, kappa_dot**2, rtol=0,
                                   atol=2 * rel * np.max(np.sum(k_dot**2, axis=-1)))


def _arc_xz(n_el, l, rad):
    """Nodal values of a circular arc of radius ``rad`` in the x-z plane (k along -y)."""
    s = np.arange(n_el + 1) * l
    return np.stack([rad * np.sin(s / rad), 0 * s, rad * (np.cos(s / rad) - 1),
                     np.cos(s / rad), 0 * s, -np.sin(s / rad)], axis=1).reshape(-1)


def test_kelvin_voigt_is_objective(rng):
    """A bent cable moving rigidly (spin about any axis, plus a translation): damping the
    vector rate k_dot = w x k would dissipate etaI int |w x k|^2 dx; here -v . Q is
    etaI int delta^2 |w x k|^2 / (|k|^2 + delta^2) dx, at most (delta / |k|)^2 of
    that (delta = 0.5 / m for the 0.16 m test cable: 2.5e-3 on the arc of radius 0.1 m),
    and exactly zero for a spin about k.
    Planar arc and a 3D curve."""
    n_el, l = 4, L_EL
    qd = cb.CableQuadrature(l, 2, 3)
    xb, wb = _gauss_points(l, 3)
    etaA, etaI = 5.0, 1.0
    d2 = cb.curvature_scale(n_el * l) ** 2
    for q in (_arc_xz(n_el, l, 0.1), _deformed(n_el, l, rng)):
        k = _strains_at(q, n_el, l, xb)[1]
        k2 = np.sum(k * k, axis=-1)
        assert np.all(k2 > 1.0)
        rel = d2 / np.min(k2)
        assert rel < 0.3
        for w in ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.3, -0.8, 0.5]):
            for c in ([0.0, 0.0, 0.0], [0.2, -1.0, 0.4]):
                v = (np.cross(w, q.reshape(-1, 3)).reshape(-1)
                     + np.tile(np.r_[c, 0.0, 0.0, 0.0], n_el + 1))
                k_dot2 = np.sum(np.cross(w, k) ** 2, axis=-1)
                vector_form = etaI * np.sum(wb * k_dot2)
                left = etaI * np.sum(wb * d2 * k_dot2 / (k2 + d2))
                D = -v @ _kv(q, v, n_el, qd, etaA, etaI)
                if np.linalg.norm(np.cross(w, k[0, 0])) > 0.5 * np.linalg.norm(k[0, 0]):
                    assert vector_form > 1.0                     # what the vector form loses
                assert left <= rel * vector_form
                assert np.isclose(D, left, rtol=1e-6, atol=1e-14 * max(vector_form, 1.0))
    # about k itself (the arc's k is along y): nothing at all, force included
    q = _arc_xz(n_el, l, 0.1)
    v = np.cross([0.0, 1.0, 0.0], q.reshape(-1, 3)).reshape(-1)
    assert np.max(np.abs(_kv(q, v, n_el, qd, etaA, etaI))) < 1e-10
    tangents = np.zeros((n_el, 12, 12))
    cb.cable_kv_tangents(q, np.zeros_like(q), n_el, qd.ax, qd.bd, etaA, etaI, 0.0, 1.0, tangents)
    C = _assemble(tangents)
    # the damping matrix maps translations to zero and spins to (delta / |k|)^2 of C
    for w in np.eye(3):
        assert np.max(np.abs(C @ np.tile(np.r_[w, 0, 0, 0], n_el + 1))) < 1e-12 * np.max(np.abs(C))
        spin = np.cross(w, q.reshape(-1, 3)).reshape(-1)
        assert np.max(np.abs(C @ spin)) < 2 * d2 * 0.1**2 * np.max(np.abs(C)) * np.max(np.abs(spin))


def test_kelvin_voigt_of_a_pure_bending_rate_matches_the_vector_form():
    """Where k changes only in magnitude in a fixed plane (an arc in the x-z plane
    closing up), k_dot is along k and W k_dot = k_dot: the force is the vector form's
    -etaI int (dk/dq)^T k_dot dx (the reference by differences of k), and the
    dissipation etaI int kappa_dot^2 dx = etaI int |k_dot|^2 dx. (So a planar motion,
    Case 1, is damped as before.)"""
    n_el, l, rad = 4, L_EL, 0.1
    qd = cb.CableQuadrature(l, 2, 3)
    xb, wb = _gauss_points(l, 3)
    etaI = 1.0
    q = _arc_xz(n_el, l, rad)
    h = 1e-7
    v = (_arc_xz(n_el, l, rad * (1 - h)) - _arc_xz(n_el, l, rad * (1 + h))) / (2 * h)  # closes up
    k = _strains_at(q, n_el, l, xb)[1]
    dkdq = _fd_jacobian(lambda x: _strains_at(x, n_el, l, xb)[1].reshape(-1), q)
    k_dot = (dkdq @ v).reshape(k.shape)
    # the motion: k stays along y and grows
    assert np.max(np.abs(k[..., [0, 2]])) < 1e-9 and np.max(np.abs(k_dot[..., [0, 2]])) < 1e-6
    assert np.all(k[..., 1] * k_dot[..., 1] > 0) and np.min(np.abs(k[..., 1])) > 9.0
    Q_vector = -etaI * dkdq.T @ (np.tile(wb[:, None], (n_el, 1, 3)) * k_dot).reshape(-1)
    Q = _kv(q, v, n_el, qd, 0.0, etaI)
    np.testing.assert_allclose(Q, Q_vector, rtol=0, atol=1e-7 * np.max(np.abs(Q_vector)))
    D_vector = etaI * np.sum(np.tile(wb, (n_el, 1)) * np.sum(k_dot**2, axis=-1))
    assert np.isclose(-v @ Q, D_vector, rtol=1e-7)


def test_kelvin_voigt_of_a_cable_bending_out_of_straight():
    """A straight cable starting to bend (k = 0, k_dot != 0): the damping is the full
    etaI int |k_dot|^2 dx, the rate of |k| as k grows from zero (a smoothed kappa =
    sqrt(|k|^2 + delta^2) would not damp it at all)."""
    n_el, l = 3, L_EL
    qd = cb.CableQuadrature(l, 2, 3)
    xb, wb = _gauss_points(l, 3)
    q = _line(n_el, l, (1.0, 0.0, 0.0))
    rng = np.random.default_rng(3)
    v = rng.standard_normal(q.size)
    k_dot = (_strains_at(q + 1e-7 * v, n_el, l, xb)[1]
             - _strains_at(q - 1e-7 * v, n_el, l, xb)[1]) / 2e-7
    D = np.sum(np.tile(wb, (n_el, 1)) * np.sum(k_dot**2, axis=-1))
    assert D > 1.0
    assert np.isclose(-v @ _kv(q, v, n_el, qd, 0.0, 1.0), D, rtol=1e-7)


def test_axial_strain_kernel():
    n_el, l, lam = 3, L_EL, 1.02
    qd = cb.CableQuadrature(l, 4)
    q = _line(n_el, l, (0.0, 0.6, 0.8))
    q.reshape(-1, 2, 3)[:, :, :] *= lam                # uniform stretch by lam
    eps = cb.cable_axial_strain(q, n_el, qd.ax[0])
    assert eps.shape == (n_el, 4)
    np.testing.assert_allclose(eps, 0.5 * (lam**2 - 1), rtol=1e-12)
    qc = _arc(n_el, l, 0.05, 1.03)
    xa = 0.5 * l * (np.polynomial.legendre.leggauss(4)[0] + 1)
    np.testing.assert_allclose(cb.cable_axial_strain(qc, n_el, qd.ax[0]),
                               _strains_at(qc, n_el, l, xa)[0], rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------ beam theory

def test_cantilever_under_self_weight_small_deflection():
    """Tip deflection q L^4 / (8 EI) (Euler-Bernoulli) for the Case 1 yarn made stiff
    (E = 1e11 Pa: q L^3 / EI = 0.056, tip slope 0.009, so geometric nonlinearity ~ 1e-4)."""
    yarn = Yarn.of_scene("paper_drop.toml", E=1e11)
    w_ref = yarn.rho * G * yarn.L**4 / (8 * yarn.EI)
    for n_el in (2, 8):
        q = solve_static(yarn, n_el, steps=1)
        assert abs(-q[-4] / w_ref - 1) < 5e-3, n_el


def test_first_bending_frequency_converges():
    """First clamped-free frequency vs 1.8751^2 sqrt(EI / (rho_l L^4)) (Euler-Bernoulli),
    Case 1 yarn: from above and at the cubic Hermite rate h^4 (ratio 16 per halving)."""
    y = CASE1
    ref = 1.8751040687**2 * np.sqrt(y.EI / (y.rho * y.L**4))
    errors = []
    for n_el in (2, 4, 8):
        l = y.L / n_el
        q = _line(n_el, l, (1.0, 0.0, 0.0))
        K = _tangent(q, n_el, cb.CableQuadrature(l), y.EA, y.EI)[6:, 6:]
        M = _mass(n_el, l, y.rho)[6:, 6:]
        lam = sl.eigh(K, M, eigvals_only=True)
        assert np.isclose(lam[0], lam[1], rtol=1e-9)       # bending in y and in z
        errors.append(np.sqrt(lam[0]) / ref - 1)
    assert 0 < errors[2] < errors[1] < errors[0] < 1e-3
    assert errors[0] / errors[1] > 10 and errors[1] / errors[2] > 10
    assert errors[2] < 1e-5


@pytest.mark.parametrize("axial_points, zero_modes", [(2, 6), (3, 5), (4, 5)])
def test_zero_energy_modes_of_the_free_straight_cable(axial_points, zero_modes):
    """Free-free and straight: 3 translations and 2 rotations (the spin about the axis moves
    no coordinate). Two axial points add one mode: all slopes stretched, positions fixed,
    whose axial strain vanishes at the two Gauss points; one prescribed slope removes it."""
    y, n_el = CASE1, 4
    l = y.L / n_el
    q = _line(n_el, l, (1.0, 0.0, 0.0))
    K = _tangent(q, n_el, cb.CableQuadrature(l, axial_points), y.EA, y.EI)
    M = _mass(n_el, l, y.rho)
    lam = sl.eigh(K, M, eigvals_only=True)
    omega1 = (1.8751040687 / y.L) ** 2 * np.sqrt(y.EI / y.rho)   # lowest clamped frequency
    assert np.sum(np.abs(lam) < 1e-6 * omega1**2) == zero_modes
    assert np.sum(lam < 0.1 * omega1**2) == zero_modes
    if axial_points == 2:
        mode = np.tile([0, 0, 0, 1.0, 0, 0], n_el + 1)
        assert np.max(np.abs(K @ mode)) < 1e-9 * np.max(np.abs(K))
        assert np.all(np.linalg.eigvalsh(K[6:, 6:]) > 0)          # clamped: no mechanism


# ------------------------------------------------- heavy elastica (large deflection)

def test_elastica_reference_reproduces_the_readme_tip():
    """Shooting on the inextensible elastica: Case 1 (q L^3 / EI = 54.5) tip at
    (0.0742, -0.2920) m from the clamp (docs/accuracy.md, "Beam theory"), to its rounding."""
    assert np.isclose(CASE1.rho * G * CASE1.L**3 / CASE1.EI, 54.5, atol=0.05)
    x, z = elastica_tip(CASE1)
    assert abs(x - 0.0742) < 5e-5 and abs(z + 0.2920) < 5e-5


@pytest.mark.parametrize("yarn, theta_deg", [(CASE1, 0.0), (CASE1, 30.0), (CASE2, 0.0),
                                             (CASE2, 30.0)],
                         ids=["case1-horizontal", "case1-30deg", "case2-horizontal", "case2-30deg"])
def test_heavy_elastica_tip(yarn, theta_deg):
    """Default quadrature, clamp theta below horizontal, own weight: tip within 2 mm of
    the elastica at 8 elements, 1 mm at 16, and converging to it (32 elements: within
    0.02 mm, about the extension q L / EA times L, which the elastica leaves out)."""
    ref = elastica_tip(yarn, theta_deg)
    err = [tip_error_mm(yarn, n, theta_deg, ref=ref) for n in (4, 8, 16, 32)]
    assert err[1] < 2.0 and err[2] < 1.0 and err[3] < 0.02, err
    assert err[0] > err[1] > err[2], err


def _documented_locking_table():
    """Rows ``elements: errors by axial points`` of the table in cable.py's docstring."""
    lines = cb.__doc__.split("tip error [mm]")[1].splitlines()
    header = next(line for line in lines if line.strip().startswith("elements"))
    points = [int(t) for t in header.split("|")[1].split()]
    table = {}
    for line in lines[lines.index(header) + 1:]:
        if "|" not in line:
            if table:
                break
            continue
        left, right = line.split("|")
        table[int(left)] = dict(zip(points, map(float, right.split())))
    return table


def test_membrane_locking_table():
    """Case 1 tip error by elements and axial Gauss points, recomputed: it equals the
    docstring's table, and the default (2 points) is the most accurate on every mesh."""
    ref = elastica_tip(CASE1)
    doc = _documented_locking_table()
    assert set(doc) >= {4, 8, 16} and set(doc[8]) >= {2, 3, 4}
    for n_el in (4, 8, 16):
        err = {p: tip_error_mm(CASE1, n_el, axial_points=p, ref=ref) for p in (2, 3, 4)}
        for p, e in err.items():
            assert abs(e - doc[n_el][p]) < 0.002 + 1e-3 * e, (n_el, p, e, doc[n_el][p])
        assert min(err, key=err.get) == cb.DEFAULT_AXIAL_POINTS
    assert doc[8][2] < 2.0 < doc[8][3]            # locking: 3 points miss the 8-element target
