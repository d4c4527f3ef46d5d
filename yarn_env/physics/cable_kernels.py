"""Compiled kernels of the ANCF cable element (:mod:`yarn_env.physics.cable`).

Conventions as in :mod:`yarn_env.physics.kernels`: element ``e`` owns
``q[6 e : 6 e + 12] = [r_i, r_x_i, r_j, r_x_j]``; quadrature tables come as the
tuples ``ax = (sx (pa, 4), w (pa,))`` and ``bd = (sx (pb, 4), sxx (pb, 4),
w (pb,))`` of :class:`~yarn_env.physics.cable.CableQuadrature`; forces are
*added* into ``out (n_dof,)`` as generalized forces ``Q`` of ``M q'' = sum Q``;
element matrices are written into ``ke_all (n_el, 12, 12)`` as ``-dQ_e/dq_e``
(a stiffness) or ``-dQ_e/dv_e`` (a damping).

At a point, with ``a = r'`` and ``b = r''`` (3,), everything is computed in the
six coordinates ``y = (a, b)``: ``eps = (a.a - 1) / 2``, ``k = (a x b) phi`` with
``phi = |a|^-3``, its Jacobian ``J = dk/dy (3, 6)`` and ``sum_i z_i d2k_i/dy2``
for a given ``z (3,)``; a 6 x 6 matrix in ``y`` maps to the element's 12
coordinates through ``dy/de_k = (sx[k] I, sxx[k] I)``. The loops are written
out on small work arrays allocated once per call. The functions with a
leading underscore have no Python entry point (compiled callers only; see
:data:`yarn_env.physics.kernels.INNER`); the public ones are thin wrappers of them.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import CACHE, INNER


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
def _scatter6(G, sxg, sxxg, upper, ke):
    """``ke (12, 12) += sum_{p,q} d_p[k] d_q[m] G[3p:, 3q:]`` with ``d = (sx, sxx)``:
    a matrix in ``(r', r'')`` mapped to the element's coordinates (only the
    blocks ``k <= m`` if ``upper``: see :func:`_mirror`)."""
    for k in range(4):
        for m in range(k if upper else 0, 4):
            c00 = sxg[k] * sxg[m]
            c01 = sxg[k] * sxxg[m]
            c10 = sxxg[k] * sxg[m]
            c11 = sxxg[k] * sxxg[m]
            for i in range(3):
                for j in range(3):
                    ke[3 * k + i, 3 * m + j] += (c00 * G[i, j] + c01 * G[i, 3 + j]
                                                 + c10 * G[3 + i, j] + c11 * G[3 + i, 3 + j])


@njit(**INNER)
def _scatter3(T, sxg, upper, ke):
    """``ke (12, 12) += sx[k] sx[m] T (3, 3)`` in every block ``(k, m)`` (only
    ``k <= m`` if ``upper``)."""
    for k in range(4):
        for m in range(k if upper else 0, 4):
            ckm = sxg[k] * sxg[m]
            for i in range(3):
                for j in range(3):
                    ke[3 * k + i, 3 * m + j] += ckm * T[i, j]


@njit(**INNER)
def _mirror(ke):
    """Fill the blocks ``k > m`` of a symmetric ``ke (12, 12)`` from ``k < m``."""
    for k in range(1, 4):
        for m in range(k):
            for i in range(3):
                for j in range(3):
                    ke[3 * k + i, 3 * m + j] = ke[3 * m + j, 3 * k + i]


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
def _axial_geometric(nm, e, p, exact):
    """The axial force [N] at axial point ``p`` of element ``e`` that a Newton matrix's
    geometric part uses: ``nm[e, p]`` where it is set (finite; see
    :func:`_cable_axial_iterate`), else ``exact``, the force at the matrix's own state."""
    if nm.shape[0] > 0:
        n = nm[e, p]
        if n == n:
            return n
    return exact


@njit(**INNER)
def _cable_axial_iterate(q, v, dx, free_index, cq, cv, n_el, sx, cE, cV, mode, nm):
    """Set the Newton iteration's axial forces ``nm (n_el, p)`` [N] (mixed integration
    point Newton, see :mod:`yarn_env.solvers.ga_kernel`) of the force
    ``N = cE eps + cV eps_dot`` at the points of ``sx (p, 4)``.

    ``mode`` 0: unset (NaN: the Newton matrix uses the force at its own state); 1: ``N``
    at ``(q, v)``; 2: ``N`` at ``(q, v)`` linearized along the correction ``dx (n_free,)``
    that the iteration is about to apply (``q -= cq dx``, ``v -= cv dx`` on the free
    coordinates, ``free_index (n_dof,)`` their positions, -1 if prescribed):
    ``N + cE a.da + cV (a_dot.da + a.da_dot)``.
    """
    a = np.empty(3)
    ad = np.empty(3)
    for e in range(n_el):
        base = 6 * e
        for p in range(sx.shape[0]):
            if mode == 0:
                nm[e, p] = np.nan
                continue
            sxg = sx[p]
            _gather(q, base, sxg, a)
            _gather(v, base, sxg, ad)
            n = (cE * 0.5 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0)
                 + cV * (a[0] * ad[0] + a[1] * ad[1] + a[2] * ad[2]))
            if mode == 2:
                for k in range(4):
                    for i in range(3):
                        f = free_index[base + 3 * k + i]
                        if f >= 0:
                            d = -sxg[k] * dx[f]
                            n += (cq * d) * (cE * a[i] + cV * ad[i]) + cV * (cv * d) * a[i]
            nm[e, p] = n


@njit(**INNER)
def _cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all, nm):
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
            n = wa[p] * _axial_geometric(nm, e, p, EA * eps)
            for i in range(3):
                for j in range(3):
                    T[i, j] = t * a[i] * a[j]
                T[i, i] += n
            _scatter3(T, sxa[p], True, ke)
        for p in range(wb.shape[0] if EI != 0.0 else 0):
            _gather(q, base, sxb[p], a)
            _gather(q, base, sxxb[p], b)
            phi = _bend_point(a, b, c, kap, g, P, J)
            t = EI * wb[p]
            G[:, :] = 0.0
            _add_jtj(J, J, t, G)
            _add_hessian(a, b, c, phi, g, P, kap, t, G)
            _scatter6(G, sxb[p], sxxb[p], True, ke)
        _mirror(ke)


@njit(**INNER)
def _bend_rate(a, b, c, phi, g, P, J, a_dot, b_dot, dJ, kd):
    """Rates at a bending point: ``kd (3,) = dk/dt`` and ``dJ (3, 6) = dJ/dt`` for
    ``(a, b)`` moving at ``(a_dot, b_dot) = (r'_dot, r''_dot)``."""
    gad = g[0] * a_dot[0] + g[1] * a_dot[1] + g[2] * a_dot[2]
    cd0 = a_dot[1] * b[2] - a_dot[2] * b[1] + a[1] * b_dot[2] - a[2] * b_dot[1]
    cd1 = a_dot[2] * b[0] - a_dot[0] * b[2] + a[2] * b_dot[0] - a[0] * b_dot[2]
    cd2 = a_dot[0] * b[1] - a_dot[1] * b[0] + a[0] * b_dot[1] - a[1] * b_dot[0]
    cd = (cd0, cd1, cd2)
    for i in range(3):
        kd[i] = 0.0
        for m in range(3):
            kd[i] += J[i, m] * a_dot[m] + J[i, 3 + m] * b_dot[m]
    # d(-[b]x phi)/dt and d([a]x phi)/dt
    dJ[0, 0] = 0.0
    dJ[0, 1] = phi * b_dot[2] + gad * b[2]
    dJ[0, 2] = -phi * b_dot[1] - gad * b[1]
    dJ[1, 0] = -phi * b_dot[2] - gad * b[2]
    dJ[1, 1] = 0.0
    dJ[1, 2] = phi * b_dot[0] + gad * b[0]
    dJ[2, 0] = phi * b_dot[1] + gad * b[1]
    dJ[2, 1] = -phi * b_dot[0] - gad * b[0]
    dJ[2, 2] = 0.0
    dJ[0, 3] = 0.0
    dJ[0, 4] = -phi * a_dot[2] - gad * a[2]
    dJ[0, 5] = phi * a_dot[1] + gad * a[1]
    dJ[1, 3] = phi * a_dot[2] + gad * a[2]
    dJ[1, 4] = 0.0
    dJ[1, 5] = -phi * a_dot[0] - gad * a[0]
    dJ[2, 3] = -phi * a_dot[1] - gad * a[1]
    dJ[2, 4] = phi * a_dot[0] + gad * a[0]
    dJ[2, 5] = 0.0
    # d(c g^T)/dt = c_dot g^T + c (P a_dot)^T
    for m in range(3):
        pm = P[m, 0] * a_dot[0] + P[m, 1] * a_dot[1] + P[m, 2] * a_dot[2]
        for i in range(3):
            dJ[i, m] += cd[i] * g[m] + c[i] * pm


#: Curvature scale of the Kelvin-Voigt bending term, relative to the yarn:
#: ``delta = CURVATURE_SMOOTHING / L`` [1/m] (``L = n_el l`` the yarn's length), a
#: property of the yarn, not of the mesh (0.25 1/m, a 4 m radius, for the 0.32 m paper
#: yarns). The rotation of ``k`` is damped only where ``|k|`` is below about
#: ``delta``: see :func:`cable_kv_force` and :mod:`yarn_env.physics.cable`.
CURVATURE_SMOOTHING = 0.08


def curvature_scale(length: float) -> float:
    """``delta`` [1/m] of the Kelvin-Voigt bending term for a yarn of ``length`` [m]."""
    return CURVATURE_SMOOTHING / length


#: ``delta^2`` [1/m^2] that makes ``W`` the identity to round-off: the Kelvin-Voigt
#: bending term then damps the vector rate ``k_dot`` (the ``"vector"`` reading, see
#: :class:`~yarn_env.physics.terms.cable.CableKelvinVoigtTerm`)
VECTOR_FORM = 1e200


@njit(**INNER)
def _smoothing(wb, n_el):
    """``delta^2`` [1/m^2] of a yarn of ``n_el`` elements with bending weights ``wb``
    (``sum wb = l``, the yarn's length ``n_el l``)."""
    l = 0.0
    for p in range(wb.shape[0]):
        l += wb[p]
    d = CURVATURE_SMOOTHING / (n_el * l)
    return d * d


@njit(**INNER)
def _bend_weight(J, kap, a_dot, b_dot, d2, kd, wk):
    """The damped curvature rate at a bending point: writes ``kd (3,) = k_dot`` and
    ``wk (3,) = W k_dot`` with ``W = (delta^2 I + k k^T) / s``; returns
    ``(s, k . k_dot)`` with ``s = |k|^2 + delta^2``."""
    s = kap[0] * kap[0] + kap[1] * kap[1] + kap[2] * kap[2] + d2
    kk = 0.0
    for i in range(3):
        kd[i] = 0.0
        for m in range(3):
            kd[i] += J[i, m] * a_dot[m] + J[i, 3 + m] * b_dot[m]
        kk += kap[i] * kd[i]
    for i in range(3):
        wk[i] = (d2 * kd[i] + kap[i] * kk) / s
    return s, kk


@njit(**INNER)
def _cable_kv_force(q, v, n_el, ax, bd, etaA, etaI, d2, out):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    if d2 < 0.0:
        d2 = _smoothing(wb, n_el)
    a = np.empty(3)
    b = np.empty(3)
    a_dot = np.empty(3)
    b_dot = np.empty(3)
    c = np.empty(3)
    kap = np.empty(3)
    kd = np.empty(3)
    wk = np.empty(3)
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
                _gather(v, base, sxg, a_dot)
                t = etaA * wa[p] * (a[0] * a_dot[0] + a[1] * a_dot[1] + a[2] * a_dot[2])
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
                _gather(v, base, sxg, a_dot)
                _gather(v, base, sxxg, b_dot)
                _bend_point(a, b, c, kap, g, P, J)
                _bend_weight(J, kap, a_dot, b_dot, d2, kd, wk)
                t = etaI * wb[p]
                for m in range(6):
                    f[m] = t * (J[0, m] * wk[0] + J[1, m] * wk[1] + J[2, m] * wk[2])
                for k in range(4):
                    for i in range(3):
                        out[base + 3 * k + i] -= sxg[k] * f[i] + sxxg[k] * f[3 + i]


@njit(**INNER)
def _cable_kv_tangents(q, v, n_el, ax, bd, etaA, etaI, d2, cq, cv, ke_all, nm):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    if d2 < 0.0:
        d2 = _smoothing(wb, n_el)
    a = np.empty(3)
    b = np.empty(3)
    a_dot = np.empty(3)
    b_dot = np.empty(3)
    c = np.empty(3)
    kap = np.empty(3)
    kd = np.empty(3)
    wk = np.empty(3)
    g = np.empty(3)
    P = np.empty((3, 3))
    J = np.empty((3, 6))
    dJ = np.empty((3, 6))
    K = np.empty((3, 6))
    jk = np.empty(6)
    jkd = np.empty(6)
    djk = np.empty(6)
    G = np.empty((6, 6))
    T = np.empty((3, 3))
    for e in range(n_el):
        base = 6 * e
        ke = ke_all[e]
        ke[:, :] = 0.0
        if etaA != 0.0:
            for p in range(wa.shape[0]):
                _gather(q, base, sxa[p], a)
                _gather(v, base, sxa[p], a_dot)
                epsd = a[0] * a_dot[0] + a[1] * a_dot[1] + a[2] * a_dot[2]
                t = etaA * wa[p]
                n = wa[p] * cq * _axial_geometric(nm, e, p, etaA * epsd)
                for i in range(3):
                    for j in range(3):
                        T[i, j] = t * a[i] * (cq * a_dot[j] + cv * a[j])
                    T[i, i] += n
                _scatter3(T, sxa[p], False, ke)
        if etaI != 0.0:
            for p in range(wb.shape[0]):
                _gather(q, base, sxb[p], a)
                _gather(q, base, sxxb[p], b)
                _gather(v, base, sxb[p], a_dot)
                _gather(v, base, sxxb[p], b_dot)
                phi = _bend_point(a, b, c, kap, g, P, J)
                s, kk = _bend_weight(J, kap, a_dot, b_dot, d2, kd, wk)
                _bend_rate(a, b, c, phi, g, P, J, a_dot, b_dot, dJ, kd)
                for m in range(6):
                    jk[m] = J[0, m] * kap[0] + J[1, m] * kap[1] + J[2, m] * kap[2]
                    jkd[m] = J[0, m] * kd[0] + J[1, m] * kd[1] + J[2, m] * kd[2]
                    djk[m] = dJ[0, m] * kap[0] + dJ[1, m] * kap[1] + dJ[2, m] * kap[2]
                # f = J^T W k_dot:  -dQ/dv = J^T W J;  -dQ/dq = sum_i (W k_dot)_i
                # d2k_i/dy2 + J^T (W dJ + (dW/dy) k_dot), the last two rows K below
                for i in range(3):
                    for m in range(6):
                        K[i, m] = (cv * (d2 * J[i, m] + kap[i] * jk[m])
                                   + cq * (d2 * dJ[i, m] + kap[i] * djk[m] + kk * J[i, m]
                                           + kap[i] * jkd[m] - 2.0 * wk[i] * jk[m])) / s
                t = etaI * wb[p]
                G[:, :] = 0.0
                _add_jtj(J, K, t, G)
                _add_hessian(a, b, c, phi, g, P, wk, t * cq, G)
                _scatter6(G, sxb[p], sxxb[p], False, ke)


@njit(**INNER)
def _cable_axial_strain(q, n_el, sx, out):
    a = np.empty(3)
    for e in range(n_el):
        for p in range(sx.shape[0]):
            _gather(q, 6 * e, sx[p], a)
            out[e, p] = 0.5 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0)


# ------------------------------------------------- entry points for Python

#: ``nm`` of the public tangent kernels when none is given: the exact tangent
_EXACT = np.full((0, 0), np.nan)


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
def _elastic_tangents_entry(q, n_el, ax, bd, EA, EI, ke_all, nm):
    _cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all, nm)


def cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all, nm=None):
    """``ke_all (n_el, 12, 12) = -dQ_e/de`` [N/m, N, N m]: the exact, symmetric
    second derivative of ``U`` (material and geometric parts); with ``nm (n_el, pa)``
    [N] given, its geometric part takes those axial forces where they are set
    (:func:`cable_axial_iterate`)."""
    _elastic_tangents_entry(q, n_el, ax, bd, EA, EI, ke_all, _EXACT if nm is None else nm)


@njit(cache=CACHE)
def cable_kv_force(q, v, n_el, ax, bd, etaA, etaI, out, d2=-1.0):
    """Kelvin-Voigt damping of the strains, added into ``out (n_dof,)`` [N, N m]::

        Q = -int [etaA eps_dot deps/dq + etaI (dk/dq)^T W k_dot] dx,
        W = (delta^2 I + k k^T) / (|k|^2 + delta^2)

    with ``delta^2 = d2`` [1/m^2] (negative: ``curvature_scale(L)^2``, the objective
    default; :data:`VECTOR_FORM`: ``W = I``). Power ``-v . Q = int (etaA eps_dot^2
    + etaI k_dot . W k_dot) dx``, where ``k_dot . W k_dot = kappa_dot^2 + delta^2
    |k_dot_perp|^2 / (|k|^2 + delta^2)``: the rate of the scalar curvature ``kappa = |k|``
    in full, and the rotation of ``k`` (``k_dot_perp``, the part normal to ``k``) only
    where ``|k| < delta``. A rigid spin ``w`` (``k_dot = w x k``) dissipates
    ``etaI delta^2 |w x k|^2 / (|k|^2 + delta^2)``: nothing to the order
    ``(delta / |k|)^2`` where the cable is bent, and no more than ``etaI delta^2 |w|^2``
    anywhere. ``v (n_dof,)`` [m/s, 1/s]; ``etaA`` [N s], ``etaI`` [N m^2 s]; a zero
    coefficient skips its loop.
    """
    _cable_kv_force(q, v, n_el, ax, bd, etaA, etaI, d2, out)


@njit(cache=CACHE)
def _kv_tangents_entry(q, v, n_el, ax, bd, etaA, etaI, cq, cv, ke_all, d2, nm):
    _cable_kv_tangents(q, v, n_el, ax, bd, etaA, etaI, d2, cq, cv, ke_all, nm)


def cable_kv_tangents(q, v, n_el, ax, bd, etaA, etaI, cq, cv, ke_all, d2=-1.0, nm=None):
    """``ke_all (n_el, 12, 12) = cq (-dQ_e/dq_e) + cv (-dQ_e/dv_e)`` of
    :func:`cable_kv_force`, exact (the ``dq`` part holds the second derivatives
    of ``eps`` and ``k`` contracted with the rates; it is not symmetric); ``nm`` as in
    :func:`cable_elastic_tangents`, the viscous axial forces ``etaA eps_dot``."""
    _kv_tangents_entry(q, v, n_el, ax, bd, etaA, etaI, float(cq), float(cv), ke_all, float(d2),
                       _EXACT if nm is None else nm)


@njit(cache=CACHE)
def cable_axial_iterate(q, v, dx, free_index, cq, cv, n_el, sx, cE, cV, mode, nm):
    """:func:`_cable_axial_iterate` for Python callers."""
    _cable_axial_iterate(q, v, dx, free_index, cq, cv, n_el, sx, cE, cV, mode, nm)


@njit(cache=CACHE)
def cable_axial_strain(q, n_el, sx):
    """Centre-line Green strain ``eps (n_el, p)`` [-] at the points of ``sx (p, 4)``."""
    out = np.empty((n_el, sx.shape[0]))
    _cable_axial_strain(q, n_el, sx, out)
    return out
