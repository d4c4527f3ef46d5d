"""The model's force terms evaluated in one compiled call.

A :class:`~yarn_env.physics.model.Model` sums its terms in Python: one kernel call
per term and per evaluation. An implicit step evaluates the force two or
three times and the Newton matrix once, so for a small mesh the calls, not the
arithmetic, cost most of the time. :class:`FusedTerms` packs the data of the
standard terms (elastic, gravity, Kelvin-Voigt, relaxation, drag) into plain
arrays and evaluates their sum, the generalized-alpha residual and the Newton
matrix each in one compiled call. It is built only when every term of the
model is one of those; a term it does not know leaves the model on the
term-by-term path.

An absent effect is None in the packed data (and the drag model not in use
None in the drag's part): the kernels are compiled for the effects present
only and hold no code of the others. :func:`fused_force`,
:func:`fused_newton_matrix` and :func:`fused_residual` take the packed data;
compiled callers inline them. They unpack it and call :func:`terms_force` and
:func:`terms_newton_matrix`, which get the parts as arguments: the
compiler removes the branch of a part that is None.

Kernels and conventions are those of :mod:`yarn_env.physics.kernels`,
:mod:`yarn_env.physics.invariant_kernels` and :mod:`yarn_env.physics.drag_kernels`; the
results are identical to the term-by-term sums (same kernels, same order).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import drag_kernels as dk
from . import kernels as kn
from .invariant_kernels import _invariant_tangents
from .kernels import CACHE, INNER


@njit(cache=CACHE)
def terms_force(q, v, n_el, el, fg, kv, fb, d, out):
    """``out (n_dof,) = Q(q, v)`` [N]: the sum of all terms, from the parts of
    :meth:`FusedTerms.data`. ``kv``, ``fb``, ``d`` are None for an absent effect:
    its branch is removed when the kernel is compiled."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    kn._elastic_force(q, n_el, el[0], el[1], el[2], el[3], el[4], out)
    for i in range(out.shape[0]):
        out[i] += fg[i]
    if kv is not None:
        kn._kv_force(q, v, n_el, kv[0], kv[1], kv[2], out)
    if fb is not None:
        kn._fibre_force(q, n_el, fb[0], fb[1], fb[2], fb[3], out)
    if d is not None:
        dk._drag_force(q, v, n_el, d[0], d[1], d[2], d[3], d[4], d[5], out)


@njit(**INNER)
def terms_newton_matrix(q, v, n_el, el, kv, fb, d, mass_ab, cm, cq, cv, free_index, ab, off,
                        ke_all, ke):
    """:func:`fused_newton_matrix` from the parts of :meth:`FusedTerms.data`
    (None for an absent effect, as in :func:`terms_force`)."""
    for r in range(ab.shape[0]):
        for j in range(ab.shape[1]):
            ab[r, j] = cm * mass_ab[r, j]
    if cq != 0.0:
        _invariant_tangents(q, n_el, el[5], el[0], el[1], el[2], el[3], el[4], ke_all)
        for e in range(n_el):
            kn.scatter_band(ke_all[e], free_index, 12 * e, cq, ab, off)
    if kv is not None:
        kn._kv_jacobian(q, v, n_el, kv[0], kv[1], kv[2], cq, cv, free_index, ab, off, ke)
    if fb is not None:
        if cq != 0.0:
            kn._fibre_tangent(q, n_el, fb[0], fb[1], fb[2], fb[3], cq, free_index, ab, off, ke)
    if d is not None:
        if cq != 0.0 or cv != 0.0:
            dk._drag_add_jacobian(q, v, n_el, d[0], d[1], d[2], d[3], d[4], d[5], cq, cv,
                                 free_index, ab, off)


@njit(cache=CACHE, inline="always")
def fused_force(q, v, data, out):
    """``out (n_dof,) = Q(q, v)`` [N]: the sum of all terms; ``data``: :meth:`FusedTerms.data`."""
    n_el, el, fg, kv, fb, d = data
    terms_force(q, v, n_el, el, fg, kv, fb, d, out)


@njit(cache=CACHE, inline="always")
def fused_newton_matrix(q, v, data, mass_ab, cm, cq, cv, free_index, ab, off, ke_all, ke):
    """``ab = cm M + cq K + cv C`` in LAPACK band layout (``K = -dQ/dq``, ``C = -dQ/dv``)."""
    n_el, el, fg, kv, fb, d = data
    terms_newton_matrix(q, v, n_el, el, kv, fb, d, mass_ab, cm, cq, cv, free_index, ab, off,
                        ke_all, ke)


@njit(cache=CACHE, inline="always")
def fused_residual(x, free, q, v, q_base, v_base, cqx, cvx, mass_ab, moff, inertia, Q, r, data):
    """The generalized-alpha residual at the acceleration iterate ``x (n_free,)``.

    Sets ``q[free] = q_base + cqx x``, ``v[free] = v_base + cvx x``, evaluates
    ``Q`` and writes ``r = M_ff x - Q_f + inertia``; returns ``max |r|``.
    """
    n = free.shape[0]
    for i in range(n):
        j = free[i]
        q[j] = q_base[i] + cqx * x[i]
        v[j] = v_base[i] + cvx * x[i]
    n_el, el, fg, kv, fb, d = data
    terms_force(q, v, n_el, el, fg, kv, fb, d, Q)
    kn.band_matvec(mass_ab, moff, x, r)
    big = 0.0
    for i in range(n):
        ri = r[i] - Q[free[i]] + inertia[i]
        r[i] = ri
        a = abs(ri)
        if a != a:
            big = np.inf
        elif a > big:
            big = a
    return big


class FusedTerms:
    """The standard terms of a model as plain arrays for the fused kernels.

    Build with :meth:`build`, which returns None when a term is not one of
    the standard ones. Terms with internal variables (the relaxation branch)
    change their coefficients at every step; they are read at every call.
    """

    def __init__(self, n_el, n_dof, elastic, gravity, kv, fibre, drag):
        inv = elastic.invariants
        self.n_el = int(n_el)
        self._elastic = (inv.sx, inv.sy, inv.sz, inv.w, inv.D, inv.C2)
        self.fg = gravity.Q.copy() if gravity is not None else np.zeros(n_dof)
        self._kv = (kv.qs.sx, kv.qs.w, kv.eta) if kv is not None else None
        self._fibre = fibre
        self._drag = None if drag is None else (drag.S, drag.sx, drag.w, *drag._laws, drag.wind)
        self._ke_all = np.zeros((self.n_el, 24, 24))
        self._ke = np.zeros((24, 24))

    @classmethod
    def build(cls, n_el: int, n_dof: int, terms) -> "FusedTerms | None":
        from .terms.drag import DragTerm
        from .terms.elastic import ElasticTerm
        from .terms.gravity import GravityTerm
        from .terms.viscosity import KelvinVoigtTerm, RelaxationTerm
        found = {"elastic": None, "gravity": None, "kv": None, "fibre": None, "drag": None}
        kinds = ((ElasticTerm, "elastic"), (GravityTerm, "gravity"), (KelvinVoigtTerm, "kv"),
                 (RelaxationTerm, "fibre"), (DragTerm, "drag"))
        for term in terms:
            slot = next((name for k, name in kinds if type(term) is k), None)
            if slot is None or found[slot] is not None:
                return None
            found[slot] = term
        if found["elastic"] is None:
            return None
        return cls(n_el, n_dof, **found)

    def _fibre_args(self):
        f = self._fibre
        if f is None:
            return None
        return f.qs.sx, f.qs.w, float(f._k), f._b

    def data(self) -> tuple:
        """The kernels' ``data``: ``(n_el, elastic, fg, kv, fibre, drag)`` with the
        tuples ``elastic = (sx, sy, sz, w, D, C2)``, ``kv = (sx, w, eta)``,
        ``fibre = (sx, w, k, b)``, ``drag = (S, sx, w, paper, crossflow, wind)``
        (:mod:`yarn_env.physics.drag_kernels`: the parameters of the model in use, None
        for the other); ``kv``, ``fibre``, ``drag`` are None when the effect is
        absent, and the compiled kernels then hold no code of it. Read at every
        call: the relaxation branch changes ``k, b`` every step."""
        return (self.n_el, self._elastic, self.fg, self._kv, self._fibre_args(), self._drag)

    def force(self, q, v, out) -> None:
        n_el, el, fg, kv, fb, d = self.data()
        terms_force(q, v, n_el, el, fg, kv, fb, d, out)

    def newton_matrix(self, band, mass, q, v, cm, cq, cv) -> None:
        fused_newton_matrix(q, v, self.data(), mass.ab, float(cm), float(cq), float(cv),
                            band.free_index, band.ab, band.off, self._ke_all, self._ke)
