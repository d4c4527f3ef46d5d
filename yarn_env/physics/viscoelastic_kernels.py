"""The cable's elastic and Kelvin-Voigt terms in one pass (numba).

Where a model has both (the cable with the ``"continuum"`` or ``"axial"`` viscosity),
the compiled sums evaluate them together (:func:`yarn_env.physics.fused.register_fusion`):
at each point the strain, the curvature, its Jacobian and their rates are computed once,
the section forces are summed,

    N = EA eps + etaA eps_dot,        m = EI k + etaI W k_dot,

and each element's matrix ``cq K + cv C`` is scattered once. The arithmetic is that of
:func:`~yarn_env.physics.cable_kernels.cable_elastic_force`,
:func:`~yarn_env.physics.cable_kernels.cable_kv_force` and their tangents (same point
kernels, :mod:`~yarn_env.physics.cable_point_kernels`); the sums equal the two terms' to
round-off, not bit for bit (the additions come in another order). Conventions of
:mod:`yarn_env.physics.cable_kernels`.
"""
from __future__ import annotations

from numba import njit

from .cable_kernels import _axial_geometric, _smoothing
from .cable_point_kernels import (_add_columns, _bend_geometry, _bend_weight, _curvature_rate,
                                  _dot3, _gather3, _hessian_terms, _jacobian_rate, _jt,
                                  _kv_columns, _lincomb3, _matrix_blocks, _outer_diag,
                                  _scale3, _scale_columns, _scatter3, _scatter6,
                                  _scatter_axial_force, _scatter_bend_force)
from .kernels import CACHE, INNER


@njit(**INNER)
def _viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out):
    """Add the elastic and Kelvin-Voigt forces ``Q (n_dof,)`` [N, N m] into ``out``
    (``d2`` as in :func:`~yarn_env.physics.cable_kernels.cable_kv_force`)."""
    sxa, wa = ax
    sxb, sxxb, wb = bd
    if d2 < 0.0:
        d2 = _smoothing(wb, n_el)
    for e in range(n_el):
        base = 6 * e
        for p in range(wa.shape[0]):
            a = _gather3(q, base, sxa[p])
            eps = 0.5 * (_dot3(a, a) - 1.0)
            epsd = _dot3(a, _gather3(v, base, sxa[p]))
            _scatter_axial_force(out, base, sxa[p], wa[p] * (EA * eps + etaA * epsd), a)
        if EI == 0.0 and etaI == 0.0:
            continue
        for p in range(wb.shape[0]):
            sxg = sxb[p]
            sxxg = sxxb[p]
            phi, c, kap, g, P, J = _bend_geometry(_gather3(q, base, sxg), _gather3(q, base, sxxg))
            z = _scale3(kap, EI)
            if etaI != 0.0:
                kd = _curvature_rate(J, _gather3(v, base, sxg), _gather3(v, base, sxxg))
                z = _lincomb3(z, 1.0, _bend_weight(kap, kd, d2)[2], etaI)
            _scatter_bend_force(out, base, sxg, sxxg, _jt(J, z, wb[p]))


@njit(**INNER)
def _viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, cq, cv, ke_all, nm):
    """``ke_all (n_el, 12, 12) = cq (-dQ_e/dq_e) + cv (-dQ_e/dv_e)`` of
    :func:`_viscoelastic_force`; the geometric part's axial force ``N`` from ``nm (n_el,
    pa)`` [N] where set (the mixed integration point Newton, as the two terms')."""
    sxa, wa = ax
    sxb, sxxb, wb = bd
    if d2 < 0.0:
        d2 = _smoothing(wb, n_el)
    cqEA = cq * EA
    cqEI = cq * EI
    for e in range(n_el):
        base = 6 * e
        ke = ke_all[e]
        ke[:, :] = 0.0
        for p in range(wa.shape[0]):
            a = _gather3(q, base, sxa[p])
            a_dot = _gather3(v, base, sxa[p])
            eps = 0.5 * (_dot3(a, a) - 1.0)
            n = wa[p] * cq * _axial_geometric(nm, e, p, EA * eps + etaA * _dot3(a, a_dot))
            # d(eps)/dq (cq EA a + etaA (cq a_dot + cv a))^T + N d2(eps)/dq2
            r = _lincomb3(a, cqEA, _lincomb3(a_dot, cq, a, cv), etaA)
            _scatter3(_outer_diag(_scale3(a, wa[p]), r, n), sxa[p], False, ke)
        if EI == 0.0 and etaI == 0.0:
            continue
        for p in range(wb.shape[0]):
            sxg = sxb[p]
            sxxg = sxxb[p]
            a = _gather3(q, base, sxg)
            b = _gather3(q, base, sxxg)
            phi, c, kap, g, P, J = _bend_geometry(a, b)
            z = _scale3(kap, cqEI)
            K = _scale_columns(J, cqEI)
            if etaI != 0.0:
                a_dot = _gather3(v, base, sxg)
                b_dot = _gather3(v, base, sxxg)
                kd = _curvature_rate(J, a_dot, b_dot)
                s, kk, wk = _bend_weight(kap, kd, d2)
                dJ = _jacobian_rate(a, b, c, phi, g, P, a_dot, b_dot)
                z = _lincomb3(z, 1.0, wk, cq * etaI)
                K = _add_columns(K, _kv_columns(J, dJ, kap, kd, wk, kk, d2, cq, cv, etaI, s))
            G = _matrix_blocks(J, K, wb[p], phi, g, P, _hessian_terms(a, b, c, z), wb[p])
            _scatter6(G, sxg, sxxg, False, ke)


@njit(cache=CACHE)
def viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out):
    """:func:`_viscoelastic_force` for Python callers."""
    _viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out)


@njit(cache=CACHE)
def viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, cq, cv, ke_all, nm):
    """:func:`_viscoelastic_tangents` for Python callers."""
    _viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, cq, cv, ke_all, nm)
