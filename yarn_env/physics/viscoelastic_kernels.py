"""The cable's elastic and Kelvin-Voigt terms in one pass (numba).

Where a model has both (the cable with the ``"continuum"`` or ``"axial"`` viscosity),
the compiled sums evaluate them together (:func:`yarn_env.physics.fused.register_fusion`):
at each point the strain, the curvature, its Jacobian and their rates are computed once,
the section forces are summed,

    N = EA eps + etaA eps_dot,        m = EI k + etaI W k_dot,

and each element's matrix ``cq K + cv C`` is scattered once. The arithmetic is that of
:func:`~yarn_env.physics.cable_kernels.cable_elastic_force`,
:func:`~yarn_env.physics.cable_kernels.cable_kv_force` and their tangents (same point
kernels); the sums equal the two terms' to round-off, not bit for bit (the additions
come in another order). Conventions of :mod:`yarn_env.physics.cable_kernels`.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .cable_kernels import (_add_hessian, _add_jtj, _axial_geometric, _bend_point, _bend_rate,
                            _bend_weight, _gather, _scatter3, _scatter6, _smoothing)
from .kernels import CACHE, INNER


@njit(**INNER)
def _viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out):
    """Add the elastic and Kelvin-Voigt forces ``Q (n_dof,)`` [N, N m] into ``out``
    (``d2`` as in :func:`~yarn_env.physics.cable_kernels.cable_kv_force`)."""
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
    z = np.empty(3)
    g = np.empty(3)
    P = np.empty((3, 3))
    J = np.empty((3, 6))
    f = np.empty(6)
    for e in range(n_el):
        base = 6 * e
        for p in range(wa.shape[0]):
            sxg = sxa[p]
            _gather(q, base, sxg, a)
            _gather(v, base, sxg, a_dot)
            eps = 0.5 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0)
            epsd = a[0] * a_dot[0] + a[1] * a_dot[1] + a[2] * a_dot[2]
            t = wa[p] * (EA * eps + etaA * epsd)
            for k in range(4):
                tk = t * sxg[k]
                for i in range(3):
                    out[base + 3 * k + i] -= tk * a[i]
        if EI == 0.0 and etaI == 0.0:
            continue
        for p in range(wb.shape[0]):
            sxg = sxb[p]
            sxxg = sxxb[p]
            _gather(q, base, sxg, a)
            _gather(q, base, sxxg, b)
            _bend_point(a, b, c, kap, g, P, J)
            for i in range(3):
                z[i] = EI * kap[i]
            if etaI != 0.0:
                _gather(v, base, sxg, a_dot)
                _gather(v, base, sxxg, b_dot)
                _bend_weight(J, kap, a_dot, b_dot, d2, kd, wk)
                for i in range(3):
                    z[i] += etaI * wk[i]
            for m in range(6):
                f[m] = wb[p] * (J[0, m] * z[0] + J[1, m] * z[1] + J[2, m] * z[2])
            for k in range(4):
                for i in range(3):
                    out[base + 3 * k + i] -= sxg[k] * f[i] + sxxg[k] * f[3 + i]


@njit(**INNER)
def _viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, cq, cv, ke_all, nm):
    """``ke_all (n_el, 12, 12) = cq (-dQ_e/dq_e) + cv (-dQ_e/dv_e)`` of
    :func:`_viscoelastic_force`; the geometric part's axial force ``N`` from ``nm (n_el,
    pa)`` [N] where set (the mixed integration point Newton, as the two terms')."""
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
    z = np.empty(3)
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
        for p in range(wa.shape[0]):
            _gather(q, base, sxa[p], a)
            _gather(v, base, sxa[p], a_dot)
            eps = 0.5 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] - 1.0)
            epsd = a[0] * a_dot[0] + a[1] * a_dot[1] + a[2] * a_dot[2]
            w = wa[p]
            n = w * cq * _axial_geometric(nm, e, p, EA * eps + etaA * epsd)
            for i in range(3):
                for j in range(3):
                    T[i, j] = w * a[i] * (cq * EA * a[j] + etaA * (cq * a_dot[j] + cv * a[j]))
                T[i, i] += n
            _scatter3(T, sxa[p], False, ke)
        if EI == 0.0 and etaI == 0.0:
            continue
        for p in range(wb.shape[0]):
            _gather(q, base, sxb[p], a)
            _gather(q, base, sxxb[p], b)
            phi = _bend_point(a, b, c, kap, g, P, J)
            for i in range(3):
                z[i] = cq * EI * kap[i]
                for m in range(6):
                    K[i, m] = cq * EI * J[i, m]
            if etaI != 0.0:
                _gather(v, base, sxb[p], a_dot)
                _gather(v, base, sxxb[p], b_dot)
                s, kk = _bend_weight(J, kap, a_dot, b_dot, d2, kd, wk)
                _bend_rate(a, b, c, phi, g, P, J, a_dot, b_dot, dJ, kd)
                for m in range(6):
                    jk[m] = J[0, m] * kap[0] + J[1, m] * kap[1] + J[2, m] * kap[2]
                    jkd[m] = J[0, m] * kd[0] + J[1, m] * kd[1] + J[2, m] * kd[2]
                    djk[m] = dJ[0, m] * kap[0] + dJ[1, m] * kap[1] + dJ[2, m] * kap[2]
                # the Kelvin-Voigt rows of cable_kv_tangents
                for i in range(3):
                    z[i] += cq * etaI * wk[i]
                    for m in range(6):
                        K[i, m] += etaI * (cv * (d2 * J[i, m] + kap[i] * jk[m])
                                           + cq * (d2 * dJ[i, m] + kap[i] * djk[m]
                                                   + kk * J[i, m] + kap[i] * jkd[m]
                                                   - 2.0 * wk[i] * jk[m])) / s
            G[:, :] = 0.0
            _add_jtj(J, K, wb[p], G)
            _add_hessian(a, b, c, phi, g, P, z, wb[p], G)
            _scatter6(G, sxb[p], sxxb[p], False, ke)


@njit(cache=CACHE)
def viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out):
    """:func:`_viscoelastic_force` for Python callers."""
    _viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out)


@njit(cache=CACHE)
def viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, cq, cv, ke_all, nm):
    """:func:`_viscoelastic_tangents` for Python callers."""
    _viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, cq, cv, ke_all, nm)
