"""The model's force terms evaluated in one compiled call.

A :class:`~yarn_env.model.Model` sums its terms in Python: one kernel call
per term and per evaluation. An implicit step evaluates the force two or
three times and the Newton matrix once, so for a small mesh the calls, not the
arithmetic, cost most of the time. :class:`FusedTerms` packs the data of the
standard terms (elastic, gravity, Kelvin-Voigt, relaxation, drag) into plain
arrays and evaluates their sum, the generalized-alpha residual and the Newton
matrix each in one compiled call. It is built only when every term of the
model is one of those; a term it does not know leaves the model on the
term-by-term path. Absent effects are empty arrays whose loops never run.

Kernels and conventions are those of :mod:`yarn_env.kernels`,
:mod:`yarn_env.invariant_kernels` and :mod:`yarn_env.drag_kernels`; the
results are identical to the term-by-term sums (same kernels, same order).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import drag_kernels as dk
from . import kernels as kn
from .invariant_kernels import invariant_assemble
from .kernels import CACHE


@njit(cache=CACHE)
def fused_force(q, v, data, out):
    """``out (n_dof,) = Q(q, v)`` [N]: the sum of all terms; ``data``: :meth:`FusedTerms.data`."""
    n_el, el, fg, kv, fb, d = data
    for i in range(out.shape[0]):
        out[i] = 0.0
    kn.elastic_force(q, n_el, el[0], el[1], el[2], el[3], el[4], out)
    for i in range(out.shape[0]):
        out[i] += fg[i]
    if kv[1].shape[0]:
        kn.kv_force(q, v, n_el, kv[0], kv[1], kv[2], out)
    if fb[1].shape[0]:
        kn.fibre_force(q, n_el, fb[0], fb[1], fb[2], fb[3], out)
    if d[2].shape[0]:
        dk.drag_force(q, v, n_el, d[0], d[1], d[2], d[3], d[4], d[5], out)


@njit(cache=CACHE)
def fused_newton_matrix(q, v, data, mass_ab, cm, cq, cv, free_index, ab, off, ke_all, ke):
    """``ab = cm M + cq K + cv C`` in LAPACK band layout (``K = -dQ/dq``, ``C = -dQ/dv``)."""
    n_el, el, fg, kv, fb, d = data
    for r in range(ab.shape[0]):
        for j in range(ab.shape[1]):
            ab[r, j] = cm * mass_ab[r, j]
    if cq != 0.0:
        invariant_assemble(q, n_el, el[5], el[0], el[1], el[2], el[3], el[4], free_index, cq,
                           ab, off, ke_all)
    if kv[1].shape[0]:
        kn.kv_jacobian(q, v, n_el, kv[0], kv[1], kv[2], cq, cv, free_index, ab, off, ke)
    if fb[1].shape[0] and cq != 0.0:
        kn.fibre_tangent(q, n_el, fb[0], fb[1], fb[2], fb[3], cq, free_index, ab, off, ke)
    if d[2].shape[0] and (cq != 0.0 or cv != 0.0):
        dk.drag_add_jacobian(q, v, n_el, d[0], d[1], d[2], d[3], d[4], d[5], cq, cv,
                             free_index, ab, off)


@njit(cache=CACHE)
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
    fused_force(q, v, data, Q)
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


_EMPTY1 = np.zeros(0)
_EMPTY2 = np.zeros((0, 8))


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
        self._kv = ((kv.qs.sx, kv.qs.w, kv.eta) if kv is not None else (_EMPTY2, _EMPTY1, 0.0))
        self._fibre = fibre
        if drag is not None:
            self._drag = (drag.S, drag.sx, drag.w, drag._model_id, drag.par, drag.wind)
        else:
            self._drag = (_EMPTY2, _EMPTY2, _EMPTY1, 0, np.zeros(4), np.zeros(3))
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
            return _EMPTY2, _EMPTY1, 0.0, _EMPTY1
        return f.qs.sx, f.qs.w, float(f._k), f._b

    def data(self) -> tuple:
        """The kernels' ``data``: ``(n_el, elastic, fg, kv, fibre, drag)`` with the
        tuples ``elastic = (sx, sy, sz, w, D, C2)``, ``kv = (sx, w, eta)``,
        ``fibre = (sx, w, k, b)``, ``drag = (S, sx, w, model, par, wind)``
        (read at every call: the relaxation branch changes ``k, b`` every step)."""
        return (self.n_el, self._elastic, self.fg, self._kv, self._fibre_args(), self._drag)

    def force(self, q, v, out) -> None:
        fused_force(q, v, self.data(), out)

    def newton_matrix(self, band, mass, q, v, cm, cq, cv) -> None:
        fused_newton_matrix(q, v, self.data(), mass.ab, float(cm), float(cq), float(cv),
                            band.free_index, band.ab, band.off, self._ke_all, self._ke)
