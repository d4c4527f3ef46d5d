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
coordinates through ``dy/de_k = (sx[k] I, sxx[k] I)``. The point quantities are
those of :mod:`yarn_env.physics.cable_point_kernels` (in scalars). The functions with a
leading underscore have no Python entry point (compiled callers only; see
:data:`yarn_env.physics.kernels.INNER`); the public ones are thin wrappers of them.

The elastic and Kelvin-Voigt terms share one pass over the points
(:func:`_viscoelastic_force`, :func:`_viscoelastic_tangents`): at each point the strain,
the curvature, its Jacobian and their rates are computed once, the section forces are
summed,

    N = EA eps + etaA eps_dot,        m = EI k + etaI W k_dot,

and each element's matrix ``cq K + cv C`` is written once. Where a model has both (the
cable with the ``"continuum"`` or ``"axial"`` viscosity) the compiled sums call it with all
four coefficients (:func:`yarn_env.physics.fused.register_fusion`); the Kelvin-Voigt term
alone (:func:`cable_kv_force`, :func:`cable_kv_tangents`) is the pass with ``EA = EI = 0``,
the elastic tangent (:func:`cable_elastic_tangents`) the pass with ``etaA = etaI = 0``
(symmetric: the upper blocks mirrored). The joint sums equal the two terms' to round-off,
not bit for bit (the additions come in another order).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .cable_point_kernels import (_add_columns, _bend_geometry, _bend_weight, _cross3,
                                  _curvature_rate, _dot3, _gather3, _hessian_terms,
                                  _jacobian_rate, _jt, _kv_columns, _lincomb3, _matrix_blocks,
                                  _outer_diag, _scale3, _scale_columns, _scatter3, _scatter6,
                                  _scatter_axial_force, _scatter_bend_force)
from .kernels import OUTER, INNER


# -------------------------------------------------------- element kernels

@njit(**INNER)
def _mirror(ke):
    """Fill the blocks ``k > m`` of a symmetric ``ke (12, 12)`` from ``k < m``."""
    for k in range(1, 4):
        for m in range(k):
            for i in range(3):
                for j in range(3):
                    ke[3 * k + i, 3 * m + j] = ke[3 * m + j, 3 * k + i]


@njit(**INNER)
def _cable_elastic_energy(q, n_el, ax, bd, EA, EI):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    U = 0.0
    for e in range(n_el):
        base = 6 * e
        for p in range(wa.shape[0]):
            a = _gather3(q, base, sxa[p])
            eps = 0.5 * (_dot3(a, a) - 1.0)
            U += 0.5 * EA * wa[p] * eps * eps
        for p in range(wb.shape[0]):
            a = _gather3(q, base, sxb[p])
            c = _cross3(a, _gather3(q, base, sxxb[p]))
            s = _dot3(a, a)
            U += 0.5 * EI * wb[p] * _dot3(c, c) / (s * s * s)
    return U


@njit(**INNER)
def _cable_elastic_force(q, n_el, ax, bd, EA, EI, out):
    sxa, wa = ax
    sxb, sxxb, wb = bd
    for e in range(n_el):
        base = 6 * e
        for p in range(wa.shape[0]):
            a = _gather3(q, base, sxa[p])
            eps = 0.5 * (_dot3(a, a) - 1.0)
            _scatter_axial_force(out, base, sxa[p], EA * wa[p] * eps, a)
        if EI == 0.0:
            continue
        for p in range(wb.shape[0]):
            sxg = sxb[p]
            sxxg = sxxb[p]
            phi, c, kap, g, P, J = _bend_geometry(_gather3(q, base, sxg), _gather3(q, base, sxxg))
            _scatter_bend_force(out, base, sxg, sxxg, _jt(J, kap, EI * wb[p]))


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
    for e in range(n_el):
        base = 6 * e
        for p in range(sx.shape[0]):
            if mode == 0:
                nm[e, p] = np.nan
                continue
            sxg = sx[p]
            a = _gather3(q, base, sxg)
            ad = _gather3(v, base, sxg)
            n = cE * 0.5 * (_dot3(a, a) - 1.0) + cV * _dot3(a, ad)
            if mode == 2:
                for k in range(4):
                    for i in range(3):
                        f = free_index[base + 3 * k + i]
                        if f >= 0:
                            d = -sxg[k] * dx[f]
                            n += (cq * d) * (cE * a[i] + cV * ad[i]) + cV * (cv * d) * a[i]
            nm[e, p] = n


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
def _viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out):
    """Add the elastic and Kelvin-Voigt forces ``Q (n_dof,)`` [N, N m] into ``out``
    (``d2`` as in :func:`cable_kv_force`; a zero coefficient pair skips its loop's
    terms: ``EI = etaI = 0`` the bending points)."""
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
    pa)`` [N] where set (the mixed integration point Newton, as the two terms'). With
    ``etaA = etaI = 0`` (the elastic term alone) the matrix is symmetric: only the blocks
    ``k <= m`` are computed, the others mirrored."""
    sxa, wa = ax
    sxb, sxxb, wb = bd
    if d2 < 0.0:
        d2 = _smoothing(wb, n_el)
    cqEA = cq * EA
    cqEI = cq * EI
    sym = etaA == 0.0 and etaI == 0.0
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
            _scatter3(_outer_diag(_scale3(a, wa[p]), r, n), sxa[p], sym, ke)
        for p in range(wb.shape[0] if EI != 0.0 or etaI != 0.0 else 0):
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
            _scatter6(G, sxg, sxxg, sym, ke)
        if sym:
            _mirror(ke)


@njit(**INNER)
def _cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all, nm):
    _viscoelastic_tangents(q, q, n_el, ax, bd, EA, EI, 0.0, 0.0, 1.0, 1.0, 0.0, ke_all, nm)


@njit(**INNER)
def _cable_axial_strain(q, n_el, sx, out):
    for e in range(n_el):
        for p in range(sx.shape[0]):
            a = _gather3(q, 6 * e, sx[p])
            out[e, p] = 0.5 * (_dot3(a, a) - 1.0)


# ------------------------------------------------- entry points for Python

#: ``nm`` of the public tangent kernels when none is given: the exact tangent
_EXACT = np.full((0, 0), np.nan)


@njit(**OUTER)
def cable_elastic_energy(q, n_el, ax, bd, EA, EI):
    """Elastic energy ``U`` [J] of ``n_el`` elements.

    ``q (n_dof,)`` [m, -]; ``ax``, ``bd``: :class:`CableQuadrature` tables;
    ``EA`` [N], ``EI`` [N m^2].
    """
    return _cable_elastic_energy(q, n_el, ax, bd, EA, EI)


@njit(**OUTER)
def cable_elastic_force(q, n_el, ax, bd, EA, EI, out):
    """``out (n_dof,) += Q = -dU/dq`` [N, N m]."""
    _cable_elastic_force(q, n_el, ax, bd, EA, EI, out)


@njit(**OUTER)
def _elastic_tangents_entry(q, n_el, ax, bd, EA, EI, ke_all, nm):
    _cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all, nm)


def cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke_all, nm=None):
    """``ke_all (n_el, 12, 12) = -dQ_e/de`` [N/m, N, N m]: the exact, symmetric
    second derivative of ``U`` (material and geometric parts); with ``nm (n_el, pa)``
    [N] given, its geometric part takes those axial forces where they are set
    (:func:`cable_axial_iterate`)."""
    _elastic_tangents_entry(q, n_el, ax, bd, EA, EI, ke_all, _EXACT if nm is None else nm)


@njit(**OUTER)
def viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out):
    """:func:`_viscoelastic_force` for Python callers."""
    _viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, out)


@njit(**OUTER)
def viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, cq, cv, ke_all, nm):
    """:func:`_viscoelastic_tangents` for Python callers."""
    _viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, d2, cq, cv, ke_all, nm)


@njit(**OUTER)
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
    anywhere. ``v (n_dof,)`` [m/s, 1/s]; ``etaA`` [N s], ``etaI`` [N m^2 s]; with
    ``etaI = 0`` the bending loop is skipped. :func:`_viscoelastic_force` with ``EA = EI = 0``.
    """
    _viscoelastic_force(q, v, n_el, ax, bd, 0.0, 0.0, etaA, etaI, d2, out)


@njit(**OUTER)
def _kv_tangents_entry(q, v, n_el, ax, bd, etaA, etaI, cq, cv, ke_all, d2, nm):
    _viscoelastic_tangents(q, v, n_el, ax, bd, 0.0, 0.0, etaA, etaI, d2, cq, cv, ke_all, nm)


def cable_kv_tangents(q, v, n_el, ax, bd, etaA, etaI, cq, cv, ke_all, d2=-1.0, nm=None):
    """``ke_all (n_el, 12, 12) = cq (-dQ_e/dq_e) + cv (-dQ_e/dv_e)`` of
    :func:`cable_kv_force`, exact (the ``dq`` part holds the second derivatives
    of ``eps`` and ``k`` contracted with the rates; it is not symmetric); ``nm`` as in
    :func:`~yarn_env.physics.cable_kernels.cable_elastic_tangents`, the viscous axial forces ``etaA eps_dot``."""
    _kv_tangents_entry(q, v, n_el, ax, bd, etaA, etaI, float(cq), float(cv), ke_all, float(d2),
                       _EXACT if nm is None else nm)


@njit(**OUTER)
def cable_axial_iterate(q, v, dx, free_index, cq, cv, n_el, sx, cE, cV, mode, nm):
    """:func:`_cable_axial_iterate` for Python callers."""
    _cable_axial_iterate(q, v, dx, free_index, cq, cv, n_el, sx, cE, cV, mode, nm)


@njit(**OUTER)
def cable_axial_strain(q, n_el, sx):
    """Centre-line Green strain ``eps (n_el, p)`` [-] at the points of ``sx (p, 4)``."""
    out = np.empty((n_el, sx.shape[0]))
    _cable_axial_strain(q, n_el, sx, out)
    return out
