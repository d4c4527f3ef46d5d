"""Elastic tangent stiffness from precomputed element invariants (compiled).

With a linear law on the Green-Lagrange strain the elastic energy of an
element is a polynomial in the dot products of its 8 coordinate blocks
(Garcia-Vallejo, Mayo, Escalona & Dominguez 2004). At a point the strain is

    gamma_m = sum_kl A^m_kl G_kl - delta_m,      G_kl = e_k . e_l  (8 x 8),

with ``A^0 = s_x s_x^T / 2``, ``A^3 = sym(s_x s_y^T)`` etc. from the shape
derivatives at the point and ``delta = [1/2, 1/2, 1/2, 0, 0, 0]``. Summed
over the integration points,

    U   = 1/2 G : C2 : G - c1 : G + c0,
    C2  = sum_g w_g sum_mn A^m D_mn A^n          (8, 8, 8, 8) [Pa m^3 ...]
    c1  = sum_g w_g sum_mn A^m D_mn delta_n      (8, 8)

so that, with ``Phi = dU/dG`` (8 x 8, symmetric)::

    Q_k           = -2 sum_l Phi_kl e_l
    K_(k a),(l b) = 2 Phi_kl delta_ab + 4 sum_ps e_pa C2[k, p, l, s] e_sb

``Phi = C2 : G - c1`` would be exact too, but it subtracts terms of the size
of the stiffness to get the stress and loses the soft section modes of a thin
yarn to round-off; ``Phi_kl = 1/2 sum_g w_g s_k^T S_g s_l`` is therefore
summed from the second Piola-Kirchhoff stress ``S`` at the points, and only
the material part of the tangent (no cancellation) uses ``C2``.

These are the same integrals as the point-by-point kernels of
:mod:`yarn_env.physics.kernels` (the tensors are built with the same quadrature), at a
fraction of the work: the material tangent costs 36 blocks of ``E^T T E``
(8 x 3 ``E``) instead of a ``B^T D B`` per point, and every integration set
(the volume and the ECM axis set) folds into one tensor.

Positions enter relative to the element's first node (the energy is
translation invariant), which keeps the products ``G_kl`` of the size of the
element and free of the cancellation a far-away yarn would cause.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import OUTER, INNER, _point_stress, scatter_band



def strain_forms(sx: np.ndarray, sy: np.ndarray, sz: np.ndarray) -> np.ndarray:
    """``A (n_gp, 6, 8, 8)``: Voigt strain ``gamma_m = A^m : G - delta_m`` at each point."""
    n = sx.shape[0]
    A = np.empty((n, 6, 8, 8))
    sym = lambda a, b: 0.5 * (np.einsum("gk,gl->gkl", a, b) + np.einsum("gk,gl->gkl", b, a))
    A[:, 0] = 0.5 * np.einsum("gk,gl->gkl", sx, sx)
    A[:, 1] = 0.5 * np.einsum("gk,gl->gkl", sy, sy)
    A[:, 2] = 0.5 * np.einsum("gk,gl->gkl", sz, sz)
    A[:, 3] = sym(sx, sy)
    A[:, 4] = sym(sx, sz)
    A[:, 5] = sym(sy, sz)
    return A


class ElasticInvariants:
    """The element tensor ``C2 (8, 8, 8, 8)`` of a sum of integration sets, and their points.

    Parameters
    ----------
    sets : sequence of (QuadratureSet, D (6, 6) [Pa])
        The same sets the point-by-point kernels integrate.

    Attributes
    ----------
    C2 : (8, 8, 8, 8) [Pa m^3 / m^4 ...]
        ``sum_g w_g sum_mn A^m D_mn A^n`` over the points of all sets.
    sx, sy, sz : (n, 8); w : (n,); D : (n, 6, 6)
        The points of all sets together, each with its law (for ``Phi``).
    """

    def __init__(self, sets):
        C2 = np.zeros((8, 8, 8, 8))
        for qs, D in sets:
            A = strain_forms(qs.sx, qs.sy, qs.sz)
            DA = np.einsum("mn,gnps->gmps", D, A)
            C2 += np.einsum("g,gmkl,gmps->klps", qs.w, A, DA)
        self.C2 = np.ascontiguousarray(C2)
        cat = lambda name: np.ascontiguousarray(np.concatenate([getattr(qs, name) for qs, _ in sets]))
        self.sx, self.sy, self.sz, self.w = cat("sx"), cat("sy"), cat("sz"), cat("w")
        self.D = np.ascontiguousarray(np.concatenate(
            [np.broadcast_to(D, (qs.w.size, 6, 6)) for qs, D in sets]))


@njit(**INNER)
def _invariant_tangents(q, n_el, C2, sx, sy, sz, w, D, ke_all):
    """Exact tangent stiffness ``d^2 U / de^2`` of every element into ``ke_all (n_el, 24, 24)``."""
    E = np.empty((8, 3))
    Phi = np.empty((8, 8))
    Y = np.empty((8, 3))
    J = np.empty((3, 3))
    gam = np.empty(6)
    sig = np.empty(6)
    for e in range(n_el):
        base = 12 * e
        ke = ke_all[e]
        # element blocks E (8, 3) with positions relative to the first node
        for k in range(8):
            for a in range(3):
                E[k, a] = q[base + 3 * k + a]
        for a in range(3):
            E[4, a] -= E[0, a]
            E[0, a] = 0.0
        # Phi (8, 8) = dU/dG = 1/2 sum_g w_g s_k^T S_g s_l
        for k in range(8):
            for l in range(8):
                Phi[k, l] = 0.0
        for g in range(w.shape[0]):
            sxg = sx[g]
            syg = sy[g]
            szg = sz[g]
            _point_stress(q, base, sxg, syg, szg, D[g], J, gam, sig)
            c = 0.5 * w[g]
            for m in range(6):
                sig[m] = c * sig[m]
            for k in range(8):
                t0 = sig[0] * sxg[k] + sig[3] * syg[k] + sig[4] * szg[k]
                t1 = sig[3] * sxg[k] + sig[1] * syg[k] + sig[5] * szg[k]
                t2 = sig[4] * sxg[k] + sig[5] * syg[k] + sig[2] * szg[k]
                for l in range(k, 8):
                    Phi[k, l] += t0 * sxg[l] + t1 * syg[l] + t2 * szg[l]
        for k in range(8):
            for l in range(k + 1, 8):
                Phi[l, k] = Phi[k, l]
        for k in range(8):
            for l in range(k, 8):
                # Y = T_kl E with T_kl[p, s] = C2[k, p, l, s]
                for p in range(8):
                    T = C2[k, p, l]
                    y0 = 0.0
                    y1 = 0.0
                    y2 = 0.0
                    for s in range(8):
                        t = T[s]
                        y0 += t * E[s, 0]
                        y1 += t * E[s, 1]
                        y2 += t * E[s, 2]
                    Y[p, 0] = y0
                    Y[p, 1] = y1
                    Y[p, 2] = y2
                for a in range(3):
                    for b in range(3):
                        s = 0.0
                        for p in range(8):
                            s += E[p, a] * Y[p, b]
                        s *= 4.0
                        if a == b:
                            s += 2.0 * Phi[k, l]
                        ke[3 * k + a, 3 * l + b] = s
                        ke[3 * l + b, 3 * k + a] = s


@njit(**OUTER)
def invariant_tangents(q, n_el, C2, sx, sy, sz, w, D, ke_all):
    """:func:`_invariant_tangents` for Python callers."""
    _invariant_tangents(q, n_el, C2, sx, sy, sz, w, D, ke_all)


@njit(**OUTER)
def invariant_assemble(q, n_el, C2, sx, sy, sz, w, D, free_index, scale, ab, off, ke_all):
    """Add ``scale`` times the elastic tangent of every element into band ``ab``."""
    _invariant_tangents(q, n_el, C2, sx, sy, sz, w, D, ke_all)
    for e in range(n_el):
        scatter_band(ke_all[e], free_index, 12 * e, scale, ab, off)
