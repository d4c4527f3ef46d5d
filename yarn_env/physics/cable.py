"""The gradient-deficient ANCF cable element (Gerstmayr & Shabana 2006).

A cable node carries the position ``r`` and the slope ``r_x`` (6 coordinates);
element ``e`` owns ``q[6 e : 6 e + 12] = [r_i, r_x_i, r_j, r_x_j]`` (blocks
``e_0..e_3`` of 3) and its centre line is ``r(x) = sum_k N_k(x) e_k`` with the
Hermite cubics of ``xi = x / l``::

    N0 = 1 - 3 xi^2 + 2 xi^3      N1 = l (xi - 2 xi^2 + xi^3)
    N2 = 3 xi^2 - 2 xi^3          N3 = l (-xi^2 + xi^3)

Strains: the axial Green strain ``eps = (r'.r' - 1) / 2`` and the curvature
vector ``k = r' x r'' / |r'|^3`` (its length is Gerstmayr & Shabana's
curvature; the vector is smooth at zero curvature). Elastic energy::

    U = sum_e int_0^l [EA/2 eps^2 + EI/2 |k|^2] dx          [J]

This module holds the element's constants (shape functions, closed-form mass
matrix and gravity load, quadrature tables) and compiled kernels (numba) on
plain arrays: the elastic force, its exact tangent and energy, Kelvin-Voigt
damping of ``eps`` and ``k`` with its exact Jacobians, and the axial strain.
Conventions as in :mod:`yarn_env.kernels`: forces are *added* into ``out`` as
generalized forces ``Q`` of ``M q'' = sum Q``; element matrices are written
into ``ke_all (n_el, 12, 12)`` as ``-dQ_e/dq_e`` (a stiffness) or ``-dQ_e/dv_e``
(a damping), coordinates in the order ``[r_i, r_x_i, r_j, r_x_j]``. The
functions with a leading underscore have no Python entry point (compiled
callers only); the public ones are thin wrappers of them.

Membrane locking and the axial quadrature
------------------------------------------
With a cubic centre line, ``r'.r'`` is a quartic along the element and cannot
stay 1 when the element bends: integrated exactly, the axial energy stiffens
bending in large deflection (membrane locking). Integrating the axial term
with fewer Gauss points than the bending term is the known remedy. Measured
on the heavy elastica of Case 1 (``scenes/paper_drop.toml``: ``q L^3 / EI =
54.5``, clamped horizontally; inextensible elastica tip (0.0742, -0.2920) m),
tip error [mm] by elements (rows) and axial Gauss points (columns), 3 bending
points (``tests/test_cable.py::test_membrane_locking_table`` recomputes it)::

LOCKING_TABLE

DEFAULT_AXIAL_POINTS_REASON
"""
from __future__ import annotations

import numpy as np
from numba import njit

from yarn_env.kernels import CACHE, INNER

NODE_DOF = 6          #: r, r_x
ELEMENT_DOF = 12      #: two nodes
#: Gauss points of the axial term (chosen by the locking measurement above)
DEFAULT_AXIAL_POINTS = 3
#: Gauss points of the bending term
DEFAULT_BENDING_POINTS = 3


# ---------------------------------------------------------------- constants

def shape_functions(x, l):
    """Hermite shape functions ``N0..N3`` at points along the element.

    Parameters
    ----------
    x : array_like (p,) [m]
        Positions along the undeformed element, ``0 <= x <= l``.
    l : float
        Undeformed element length [m].

    Returns
    -------
    N : ndarray (p, 4) [-, m, -, m]
    """
    xi = np.atleast_1d(np.asarray(x, dtype=float)) / l
    x2, x3 = xi * xi, xi * xi * xi
    return np.stack([1 - 3 * x2 + 2 * x3, l * (xi - 2 * x2 + x3),
                     3 * x2 - 2 * x3, l * (x3 - x2)], axis=1)


def shape_derivatives(x, l):
    """First and second derivatives of the shape functions in ``x``.

    Parameters
    ----------
    x : array_like (p,) [m]
        Positions along the undeformed element.
    l : float
        Undeformed element length [m].

    Returns
    -------
    sx : ndarray (p, 4) ``dN/dx`` [1/m, -, 1/m, -]
    sxx : ndarray (p, 4) ``d2N/dx2`` [1/m^2, 1/m, 1/m^2, 1/m]
    """
    xi = np.atleast_1d(np.asarray(x, dtype=float)) / l
    x2 = xi * xi
    sx = np.stack([(-6 * xi + 6 * x2) / l, 1 - 4 * xi + 3 * x2,
                   (6 * xi - 6 * x2) / l, 3 * x2 - 2 * xi], axis=1)
    sxx = np.stack([(-6 + 12 * xi) / l**2, (-4 + 6 * xi) / l,
                    (6 - 12 * xi) / l**2, (6 * xi - 2) / l], axis=1)
    return sx, sxx


def mass_matrix_4(l, linear_density):
    """Consistent mass ``int rho_l N^T N dx`` in closed form.

    Parameters
    ----------
    l : float
        Element length [m].
    linear_density : float
        Mass per length ``rho_l`` [kg/m].

    Returns
    -------
    m4 : ndarray (4, 4) [kg, kg m, kg m^2]
        The element's 12 x 12 mass matrix is ``np.kron(m4, np.eye(3))``.
    """
    return linear_density * l / 420.0 * np.array([
        [156.0, 22.0 * l, 54.0, -13.0 * l],
        [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
        [54.0, 13.0 * l, 156.0, -22.0 * l],
        [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l]])


def gravity_force(l, linear_density, g):
    """Element load ``int rho_l N_k g dx`` of a uniform field, in closed form.

    Parameters
    ----------
    l : float
        Element length [m].
    linear_density : float
        Mass per length [kg/m].
    g : array_like (3,) [m/s^2]
        Acceleration of gravity.

    Returns
    -------
    f : ndarray (12,) [N, N m]  in the order ``[r_i, r_x_i, r_j, r_x_j]``.
    """
    n = np.array([l / 2.0, l * l / 12.0, l / 2.0, -l * l / 12.0])
    return linear_density * np.kron(n, np.asarray(g, dtype=float))


class CableQuadrature:
    """Gauss-Legendre tables of the axial and the bending term of one element.

    Parameters
    ----------
    l : float
        Element length [m], > 0.
    axial_points, bending_points : int
        Gauss points of the axial and the bending integral, 1..10.

    Attributes
    ----------
    ax : tuple ``(sx (pa, 4), w (pa,))``
        ``dN/dx`` at the axial points and their weights [m] (``sum w = l``).
    bd : tuple ``(sx (pb, 4), sxx (pb, 4), w (pb,))``
        ``dN/dx``, ``d2N/dx2`` at the bending points and their weights [m].
    """

    def __init__(self, l, axial_points=DEFAULT_AXIAL_POINTS,
                 bending_points=DEFAULT_BENDING_POINTS):
        if not (np.isfinite(l) and l > 0):
            raise ValueError(f"l = {l!r}: the element length must be a finite number > 0 [m]")
        for name, p in (("axial_points", axial_points), ("bending_points", bending_points)):
            if not (isinstance(p, (int, np.integer)) and 1 <= p <= 10):
                raise ValueError(f"{name} = {p!r}: must be an integer from 1 to 10")
        self.l = float(l)
        self.axial_points = int(axial_points)
        self.bending_points = int(bending_points)
        xa, wa = self._gauss(self.axial_points)
        xb, wb = self._gauss(self.bending_points)
        self.ax = (np.ascontiguousarray(shape_derivatives(xa, self.l)[0]), wa)
        sxb, sxxb = shape_derivatives(xb, self.l)
        self.bd = (np.ascontiguousarray(sxb), np.ascontiguousarray(sxxb), wb)

    def _gauss(self, p):
        t, w = np.polynomial.legendre.leggauss(p)
        return 0.5 * self.l * (t + 1.0), 0.5 * self.l * w

    def __repr__(self):
        return (f"CableQuadrature(l={self.l!r}, axial_points={self.axial_points}, "
                f"bending_points={self.bending_points})")


# ---------------------------------------------------------- point kernels

@njit(**INNER)
def _gather(q, base, s, out):
    """``out (3,) = sum_k s[k] e_k`` for the element at ``base``."""
    for a in range(3):
        out[a] = (s[0] * q[base + a] + s[1] * q[base + 3 + a]
                  + s[2] * q[base + 6 + a] + s[3] * q[base + 9 + a])


@njit(**INNER)
def _cross(u, v, out):
    out[0] = u[1] * v[2] - u[2] * v[1]
    out[1] = u[2] * v[0] - u[0] * v[2]
    out[2] = u[0] * v[1] - u[1] * v[0]


@njit(**INNER)
def _bend_point(a, b, c, kap, g, P, J):
    """Curvature at a point from ``a = r'``, ``b = r''`` (3,).

    Writes ``c = a x b``, ``kap = c phi`` with ``phi = |a|^-3``, ``g = dphi/da``,
    ``P (3, 3) = d2phi/da2`` and ``J (3, 6) = dk/d(a, b)``; returns ``phi``.
    """
    s = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    phi = 1.0 / (s * np.sqrt(s))
    _cross(a, b, c)
    t = -3.0 * phi / s
    u = 15.0 * phi / (s * s)
    for i in range(3):
        kap[i] = c[i] * phi
        g[i] = t * a[i]
        for m in range(3):
            P[i, m] = u * a[i] * a[m]
        P[i, i] += t
    # dc/da = -[b]x, dc/db = [a]x
    J[0, 0] = 0.0
    J[0, 1] = phi * b[2]
    J[0, 2] = -phi * b[1]
    J[1, 0] = -phi * b[2]
    J[1, 1] = 0.0
    J[1, 2] = phi * b[0]
    J[2, 0] = phi * b[1]
    J[2, 1] = -phi * b[0]
    J[2, 2] = 0.0
    J[0, 3] = 0.0
    J[0, 4] = -phi * a[2]
    J[0, 5] = phi * a[1]
    J[1, 3] = phi * a[2]
    J[1, 4] = 0.0
    J[1, 5] = -phi * a[0]
    J[2, 3] = -phi * a[1]
    J[2, 4] = phi * a[0]
    J[2, 5] = 0.0
    for i in range(3):
        for m in range(3):
            J[i, m] += c[i] * g[m]
    return phi


@njit(**INNER)
def _add_hessian(a, b, c, phi, g, P, z, scale, G):
    """``G (6, 6) += scale sum_i z_i d2k_i/d(a, b)^2`` (the ``bb`` block is zero)."""
    ua0 = b[1] * z[2] - b[2] * z[1]          # b x z
    ua1 = b[2] * z[0] - b[0] * z[2]
    ua2 = b[0] * z[1] - b[1] * z[0]
    ub0 = z[1] * a[2] - z[2] * a[1]          # z x a
    ub1 = z[2] * a[0] - z[0] * a[2]
    ub2 = z[0] * a[1] - z[1] * a[0]
    zc = z[0] * c[0] + z[1] * c[1] + z[2] * c[2]
    ua = (ua0, ua1, ua2)
    ub = (ub0, ub1, ub2)
    # -phi [z]x: the part of the ab block from d2c/dadb
    zx = ((0.0, z[2], -z[1]), (-z[2], 0.0, z[0]), (z[1], -z[0], 0.0))
    for m in range(3):
        for n in range(3):
            G[m, n] += scale * (ua[m] * g[n] + g[m] * ua[n] + zc * P[m, n])
            h = scale * (g[m] * ub[n] + phi * zx[m][n])
            G[m, 3 + n] += h
            G[3 + n, m] += h


@njit(**INNER)
def _add_jtj(J, K, scale, G):
    """``G (6, 6) += scale J^T K`` for ``J, K (3, 6)``."""
    for m in range(6):
        for n in range(6):
            G[m, n] += scale * (J[0, m] * K[0, n] + J[1, m] * K[1, n] + J[2, m] * K[2, n])


@njit(**INNER)
def _scatter6(G, sxg, sxxg, ke):
    """``ke (12, 12) += sum_{p,q} d_p[k] d_q[m] G[3p:, 3q:]`` with ``d = (sx, sxx)``:
    a matrix in ``(r', r'')`` mapped to the element's coordinates."""
    for k in range(4):
        for m in range(4):
            c00 = sxg[k] * sxg[m]
            c01 = sxg[k] * sxxg[m]
            c10 = sxxg[k] * sxg[m]
            c11 = sxxg[k] * sxxg[m]
            for i in range(3):
                for j in range(3):
                    ke[3 * k + i, 3 * m + j] += (c00 * G[i, j] + c01 * G[i, 3 + j]
                                                 + c10 * G[3 + i, j] + c11 * G[3 + i, 3 + j])


@njit(**INNER)
def _scatter3(T, sxg, ke):
    """``ke (12, 12) += sx[k] sx[m] T (3, 3)`` in every block ``(k, m)``."""
    for k in range(4):
        for m in range(4):
            ckm = sxg[k] * sxg[m]
            for i in range(3):
                for j in range(3):
                    ke[3 * k + i, 3 * m + j] += ckm * T[i, j]


# -------------------------------------------------------- element kernels

@njit(**INNER)
def _cable_elastic_energy(q, n_el, ax, bd, EA, EI):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    a = np.empty(3)
    b = np.empty(3)
    c = np.empty(3)
    U = 0.0
    for e in range(n_el):
        base = 6 * e
        for p in range(wa.shape[0]):
            _gather(q, base, sxa[p], a)
            eps = 0.5 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0)
            U += 0.5 * EA * wa[p] * eps * eps
        for p in range(wb.shape[0]):
            _gather(q, base, sxb[p], a)
            _gather(q, base, sxxb[p], b)
            _cross(a, b, c)
            s = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
            U += 0.5 * EI * wb[p] * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) / (s * s * s)
    return U


@njit(**INNER)
def _cable_elastic_force(q, n_el, ax, bd, EA, EI, out):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    a = np.empty(3)
    b = np.empty(3)
    c = np.empty(3)
    kap = np.empty(3)
    g = np.empty(3)
    P = np.empty((3, 3))
    J = np.empty((3, 6))
    f = np.empty(6)
    for e in range(n_el):
        base = 6 * e
        for p in range(wa.shape[0]):
            sxg = sxa[p]
            _gather(q, base, sxg, a)
            eps = 0.5 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0)
            t = EA * wa[p] * eps
            for k in range(4):
                tk = t * sxg[k]
                for i in range(3):
                    out[base + 3 * k + i] -= tk * a[i]
        if EI == 0.0:
            continue
        for p in range(wb.shape[0]):
            sxg = sxb[p]
            sxxg = sxxb[p]
            _gather(q, base, sxg, a)
            _gather(q, base, sxxg, b)
            _bend_point(a, b, c, kap, g, P, J)
            t = EI * wb[p]
            for m in range(6):
                f[m] = t * (J[0, m] * kap[0] + J[1, m] * kap[1] + J[2, m] * kap[2])
            for k in range(4):
                for i in range(3):
                    out[base + 3 * k + i] -= sxg[k] * f[i] + sxxg[k] * f[3 + i]


@njit(**INNER)
def _cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    a = np.empty(3)
    b = np.empty(3)
    c = np.empty(3)
    kap = np.empty(3)
    g = np.empty(3)
    P = np.empty((3, 3))
    J = np.empty((3, 6))
    G = np.empty((6, 6))
    T = np.empty((3, 3))
    for e in range(n_el):
        base = 6 * e
        ke = ke_all[e]
        ke[:, :] = 0.0
        for p in range(wa.shape[0]):
            _gather(q, base, sxa[p], a)
            eps = 0.5 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0)
            t = EA * wa[p]
            for i in range(3):
                for j in range(3):
                    T[i, j] = t * a[i] * a[j]
                T[i, i] += t * eps
            _scatter3(T, sxa[p], ke)
        if EI == 0.0:
            continue
        for p in range(wb.shape[0]):
            _gather(q, base, sxb[p], a)
            _gather(q, base, sxxb[p], b)
            phi = _bend_point(a, b, c, kap, g, P, J)
            G[:, :] = 0.0
            _add_jtj(J, J, 1.0, G)
            _add_hessian(a, b, c, phi, g, P, kap, 1.0, G)
            t = EI * wb[p]
            for m in range(6):
                for n in range(6):
                    G[m, n] *= t
            _scatter6(G, sxb[p], sxxb[p], ke)


@njit(**INNER)
def _bend_rate(a, b, c, phi, g, P, J, ad, bd_, dJ, kd):
    """Rates at a bending point: ``kd (3,) = dk/dt`` and ``dJ (3, 6) = dJ/dt`` for
    ``(a, b)`` moving at ``(ad, bd_) = (r'_dot, r''_dot)``."""
    gad = g[0] * ad[0] + g[1] * ad[1] + g[2] * ad[2]
    cd0 = ad[1] * b[2] - ad[2] * b[1] + a[1] * bd_[2] - a[2] * bd_[1]
    cd1 = ad[2] * b[0] - ad[0] * b[2] + a[2] * bd_[0] - a[0] * bd_[2]
    cd2 = ad[0] * b[1] - ad[1] * b[0] + a[0] * bd_[1] - a[1] * bd_[0]
    cd = (cd0, cd1, cd2)
    for i in range(3):
        kd[i] = 0.0
        for m in range(3):
            kd[i] += J[i, m] * ad[m] + J[i, 3 + m] * bd_[m]
    # d(-[b]x phi)/dt and d([a]x phi)/dt
    dJ[0, 0] = 0.0
    dJ[0, 1] = phi * bd_[2] + gad * b[2]
    dJ[0, 2] = -phi * bd_[1] - gad * b[1]
    dJ[1, 0] = -phi * bd_[2] - gad * b[2]
    dJ[1, 1] = 0.0
    dJ[1, 2] = phi * bd_[0] + gad * b[0]
    dJ[2, 0] = phi * bd_[1] + gad * b[1]
    dJ[2, 1] = -phi * bd_[0] - gad * b[0]
    dJ[2, 2] = 0.0
    dJ[0, 3] = 0.0
    dJ[0, 4] = -phi * ad[2] - gad * a[2]
    dJ[0, 5] = phi * ad[1] + gad * a[1]
    dJ[1, 3] = phi * ad[2] + gad * a[2]
    dJ[1, 4] = 0.0
    dJ[1, 5] = -phi * ad[0] - gad * a[0]
    dJ[2, 3] = -phi * ad[1] - gad * a[1]
    dJ[2, 4] = phi * ad[0] + gad * a[0]
    dJ[2, 5] = 0.0
    # d(c g^T)/dt = c_dot g^T + c (P a_dot)^T
    for m in range(3):
        pm = P[m, 0] * ad[0] + P[m, 1] * ad[1] + P[m, 2] * ad[2]
        for i in range(3):
            dJ[i, m] += cd[i] * g[m] + c[i] * pm


@njit(**INNER)
def _cable_kv_force(q, v, n_el, ax, bd, etaA, etaI, out):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    a = np.empty(3)
    b = np.empty(3)
    ad = np.empty(3)
    bd_ = np.empty(3)
    c = np.empty(3)
    kap = np.empty(3)
    kd = np.empty(3)
    g = np.empty(3)
    P = np.empty((3, 3))
    J = np.empty((3, 6))
    f = np.empty(6)
    for e in range(n_el):
        base = 6 * e
        if etaA != 0.0:
            for p in range(wa.shape[0]):
                sxg = sxa[p]
                _gather(q, base, sxg, a)
                _gather(v, base, sxg, ad)
                t = etaA * wa[p] * (a[0] * ad[0] + a[1] * ad[1] + a[2] * ad[2])
                for k in range(4):
                    tk = t * sxg[k]
                    for i in range(3):
                        out[base + 3 * k + i] -= tk * a[i]
        if etaI != 0.0:
            for p in range(wb.shape[0]):
                sxg = sxb[p]
                sxxg = sxxb[p]
                _gather(q, base, sxg, a)
                _gather(q, base, sxxg, b)
                _gather(v, base, sxg, ad)
                _gather(v, base, sxxg, bd_)
                _bend_point(a, b, c, kap, g, P, J)
                for i in range(3):
                    kd[i] = 0.0
                    for m in range(3):
                        kd[i] += J[i, m] * ad[m] + J[i, 3 + m] * bd_[m]
                t = etaI * wb[p]
                for m in range(6):
                    f[m] = t * (J[0, m] * kd[0] + J[1, m] * kd[1] + J[2, m] * kd[2])
                for k in range(4):
                    for i in range(3):
                        out[base + 3 * k + i] -= sxg[k] * f[i] + sxxg[k] * f[3 + i]


@njit(**INNER)
def _cable_kv_tangents(q, v, n_el, ax, bd, etaA, etaI, cq, cv, ke_all):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    a = np.empty(3)
    b = np.empty(3)
    ad = np.empty(3)
    bd_ = np.empty(3)
    c = np.empty(3)
    kap = np.empty(3)
    kd = np.empty(3)
    g = np.empty(3)
    P = np.empty((3, 3))
    J = np.empty((3, 6))
    dJ = np.empty((3, 6))
    G = np.empty((6, 6))
    T = np.empty((3, 3))
    for e in range(n_el):
        base = 6 * e
        ke = ke_all[e]
        ke[:, :] = 0.0
        if etaA != 0.0:
            for p in range(wa.shape[0]):
                _gather(q, base, sxa[p], a)
                _gather(v, base, sxa[p], ad)
                epsd = a[0] * ad[0] + a[1] * ad[1] + a[2] * ad[2]
                t = etaA * wa[p]
                for i in range(3):
                    for j in range(3):
                        T[i, j] = t * a[i] * (cq * ad[j] + cv * a[j])
                    T[i, i] += t * cq * epsd
                _scatter3(T, sxa[p], ke)
        if etaI != 0.0:
            for p in range(wb.shape[0]):
                _gather(q, base, sxb[p], a)
                _gather(q, base, sxxb[p], b)
                _gather(v, base, sxb[p], ad)
                _gather(v, base, sxxb[p], bd_)
                phi = _bend_point(a, b, c, kap, g, P, J)
                _bend_rate(a, b, c, phi, g, P, J, ad, bd_, dJ, kd)
                t = etaI * wb[p]
                G[:, :] = 0.0
                _add_jtj(J, J, t * cv, G)
                _add_jtj(J, dJ, t * cq, G)
                _add_hessian(a, b, c, phi, g, P, kd, t * cq, G)
                _scatter6(G, sxb[p], sxxb[p], ke)


@njit(**INNER)
def _cable_axial_strain(q, n_el, sx, out):
    a = np.empty(3)
    for e in range(n_el):
        for p in range(sx.shape[0]):
            _gather(q, 6 * e, sx[p], a)
            out[e, p] = 0.5 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0)


# ------------------------------------------------- entry points for Python

@njit(cache=CACHE)
def cable_elastic_energy(q, n_el, ax, bd, EA, EI):
    """Elastic energy ``U`` [J] of ``n_el`` elements.

    ``q (n_dof,)`` [m, -]; ``ax``, ``bd``: :class:`CableQuadrature` tables;
    ``EA`` [N], ``EI`` [N m^2].
    """
    return _cable_elastic_energy(q, n_el, ax, bd, EA, EI)


@njit(cache=CACHE)
def cable_elastic_force(q, n_el, ax, bd, EA, EI, out):
    """``out (n_dof,) += Q = -dU/dq`` [N, N m]."""
    _cable_elastic_force(q, n_el, ax, bd, EA, EI, out)


@njit(cache=CACHE)
def cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all):
    """``ke_all (n_el, 12, 12) = -dQ_e/de`` [N/m, N, N m]: the exact, symmetric
    second derivative of ``U`` (material and geometric parts)."""
    _cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all)


@njit(cache=CACHE)
def cable_kv_force(q, v, n_el, ax, bd, etaA, etaI, out):
    """Kelvin-Voigt damping of the strains, added into ``out (n_dof,)`` [N, N m]::

        Q = -int [etaA eps_dot deps/dq + etaI (dk/dq)^T k_dot] dx

    ``v (n_dof,)`` [m/s, 1/s]; ``etaA`` [N s], ``etaI`` [N m^2 s]; a zero
    coefficient skips its loop.
    """
    _cable_kv_force(q, v, n_el, ax, bd, etaA, etaI, out)


@njit(cache=CACHE)
def cable_kv_tangents(q, v, n_el, ax, bd, etaA, etaI, cq, cv, ke_all):
    """``ke_all (n_el, 12, 12) = cq (-dQ_e/dq_e) + cv (-dQ_e/dv_e)`` of
    :func:`cable_kv_force`, exact (the ``dq`` part holds the second derivatives
    of ``eps`` and ``k`` contracted with the rates; it is not symmetric)."""
    _cable_kv_tangents(q, v, n_el, ax, bd, etaA, etaI, cq, cv, ke_all)


@njit(cache=CACHE)
def cable_axial_strain(q, n_el, sx):
    """Centre-line Green strain ``eps (n_el, p)`` [-] at the points of ``sx (p, 4)``."""
    out = np.empty((n_el, sx.shape[0]))
    _cable_axial_strain(q, n_el, sx, out)
    return out
