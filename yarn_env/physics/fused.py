"""The model's force terms evaluated in one compiled call.

A :class:`~yarn_env.physics.model.Model` sums its terms in Python: one kernel call
per term and per evaluation. An implicit step evaluates the force two or
three times and the Newton matrix once, so for a small mesh the calls, not the
arithmetic, cost most of the time. :class:`FusedTerms` packs the data of the
terms into plain arrays and evaluates their sum, the generalized-alpha residual
and the Newton matrix each in one compiled call. Every term declares its place
in the packed data (``fused_slot``, one of :data:`SLOTS`) and its part
(``fused_data()``); a term without a slot leaves the model on the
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

from . import cable_kernels as cb
from . import drag_kernels as dk
from . import kernels as kn
from .invariant_kernels import _invariant_tangents
from .kernels import CACHE, INNER

#: the parts of :meth:`FusedTerms.data` after ``n_el``, in order: the beam's and the
#: cable's elastic force, the constant loads, the beam's Kelvin-Voigt, the cable's
#: Kelvin-Voigt, the relaxation branch and the drag
SLOTS = ("elastic", "cable_elastic", "gravity", "kv", "cable_kv", "fibre", "drag")


@njit(cache=CACHE)
def terms_force(q, v, n_el, el, cel, fg, kv, ckv, fb, d, out):
    """``out (n_dof,) = Q(q, v)`` [N]: the sum of all terms, from the parts of
    :meth:`FusedTerms.data`. A part is None for an absent term: its branch is
    removed when the kernel is compiled."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    if el is not None:
        kn._elastic_force(q, n_el, el[0], el[1], el[2], el[3], el[4], out)
    if cel is not None:
        cb._cable_elastic_force(q, n_el, cel[0], cel[1], cel[2], cel[3], out)
    for i in range(out.shape[0]):
        out[i] += fg[i]
    if kv is not None:
        kn._kv_force(q, v, n_el, kv[0], kv[1], kv[2], out)
    if ckv is not None:
        cb._cable_kv_force(q, v, n_el, ckv[0], ckv[1], ckv[2], ckv[3], ckv[4], out)
    if fb is not None:
        kn._fibre_force(q, n_el, fb[0], fb[1], fb[2], fb[3], out)
    if d is not None:
        dk._drag_force(q, v, n_el, d[0], d[1], d[2], d[3], d[4], d[5], out)


@njit(**INNER)
def terms_newton_matrix(q, v, n_el, el, cel, kv, ckv, fb, d, mass_ab, cm, cq, cv, free_index,
                        ab, off, ke_all, ke):
    """:func:`fused_newton_matrix` from the parts of :meth:`FusedTerms.data`
    (None for an absent term, as in :func:`terms_force`)."""
    for r in range(ab.shape[0]):
        for j in range(ab.shape[1]):
            ab[r, j] = cm * mass_ab[r, j]
    stride = ke.shape[0] // 2
    if cq != 0.0:
        if el is not None:
            _invariant_tangents(q, n_el, el[5], el[0], el[1], el[2], el[3], el[4], ke_all)
            kn._scatter_elements(ke_all, free_index, stride, cq, ab, off)
        if cel is not None:
            cb._cable_elastic_tangents(q, n_el, cel[0], cel[1], cel[2], cel[3], ke_all)
            kn._scatter_elements(ke_all, free_index, stride, cq, ab, off)
    if kv is not None:
        kn._kv_jacobian(q, v, n_el, kv[0], kv[1], kv[2], cq, cv, free_index, ab, off, ke)
    if ckv is not None:
        cb._cable_kv_tangents(q, v, n_el, ckv[0], ckv[1], ckv[2], ckv[3], ckv[4], cq, cv,
                              ke_all)
        kn._scatter_elements(ke_all, free_index, stride, 1.0, ab, off)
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
    n_el, el, cel, fg, kv, ckv, fb, d = data
    terms_force(q, v, n_el, el, cel, fg, kv, ckv, fb, d, out)


@njit(cache=CACHE, inline="always")
def fused_newton_matrix(q, v, data, mass_ab, cm, cq, cv, free_index, ab, off, ke_all, ke):
    """``ab = cm M + cq K + cv C`` in LAPACK band layout (``K = -dQ/dq``, ``C = -dQ/dv``)."""
    n_el, el, cel, fg, kv, ckv, fb, d = data
    terms_newton_matrix(q, v, n_el, el, cel, kv, ckv, fb, d, mass_ab, cm, cq, cv, free_index,
                        ab, off, ke_all, ke)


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
    n_el, el, cel, fg, kv, ckv, fb, d = data
    terms_force(q, v, n_el, el, cel, fg, kv, ckv, fb, d, Q)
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
    """The terms of a model as plain arrays for the fused kernels.

    Build with :meth:`build`, which returns None when a term has no slot (or two
    terms claim one). Terms with internal variables (the relaxation branch)
    change their coefficients at every step; their parts are read at every call.

    Parameters
    ----------
    n_el, n_dof : int; node_dof : int, coordinates per node
    terms : dict slot -> term
    """

    def __init__(self, n_el, n_dof, node_dof, terms):
        self.n_el = int(n_el)
        self._terms = tuple(terms.get(s) for s in SLOTS)
        gravity = terms.get("gravity")
        self._fg = gravity.fused_data() if gravity is not None else np.zeros(n_dof)
        ne = 2 * node_dof
        self._ke_all = np.zeros((self.n_el, ne, ne))
        self._ke = np.zeros((ne, ne))

    @classmethod
    def build(cls, n_el: int, n_dof: int, node_dof: int, terms) -> "FusedTerms | None":
        found = {}
        for term in terms:
            slot = term.fused_slot
            if slot is None or slot in found:
                return None
            found[slot] = term
        if "elastic" not in found and "cable_elastic" not in found:
            return None
        return cls(n_el, n_dof, node_dof, found)

    def data(self) -> tuple:
        """The kernels' ``data``: ``(n_el, *parts)`` with one part per slot of :data:`SLOTS`
        (the term's ``fused_data()``; the gravity part is the constant load vector, zeros
        without gravity). An absent term's part is None, and the compiled kernels then
        hold no code of it. Read at every call: the relaxation branch changes its part
        every step."""
        el, cel, _, kv, ckv, fb, d = (None if t is None else t.fused_data() for t in self._terms)
        return (self.n_el, el, cel, self._fg, kv, ckv, fb, d)

    def force(self, q, v, out) -> None:
        n_el, el, cel, fg, kv, ckv, fb, d = self.data()
        terms_force(q, v, n_el, el, cel, fg, kv, ckv, fb, d, out)

    def newton_matrix(self, band, mass, q, v, cm, cq, cv) -> None:
        fused_newton_matrix(q, v, self.data(), mass.ab, float(cm), float(cq), float(cv),
                            band.free_index, band.ab, band.off, self._ke_all, self._ke)
