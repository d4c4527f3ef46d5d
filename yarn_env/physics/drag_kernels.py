"""Compiled kernels of the air-drag term (numba), on plain arrays.

Same conventions as :mod:`yarn_env.physics.kernels`: ``q, v (n_dof,)``; with ``n_k``
shape functions per element (8 for the beam, 4 for the cable) and ``s = 3 n_k / 2``
coordinates per node, element ``e`` owns ``q[s e : s e + 2 s]`` and its shape block ``k``
is ``q[s e + 3 k : s e + 3 k + 3]``;
forces are *added* into ``out``; Jacobians ``-cq dQ/dq - cv dQ/dv`` are added
into a LAPACK band ``ab`` through ``free_index``.

The points are centre-line points (``y = z = 0``) given by their shape
functions ``S (n_gp, n_k)``, x-derivatives ``sx (n_gp, n_k)`` and *line* weights
``w (n_gp,)`` [m] (Gauss weight times the reference element length). At a point

    a = r_x = sum_k sx_k e_k            deformed tangent, |a| = ds/dx [-]
    u = sum_k S_k v_k - wind            velocity relative to the air [m/s]

and the force per unit reference length is ``g(a, u)`` [N/m]; the generalized
force is ``Q_k = sum_p w_p S_k g``. The derivatives of ``g`` are analytic:

    dQ_k/dv_l = sum_p w_p S_k S_l  dg/du,    dQ_k/dq_l = sum_p w_p S_k sx_l dg/da.

Every kernel takes the model as two arguments ``paper, crossflow``: the
parameters ``par (4,)`` of the model in use and None for the other. The
choice is made when a kernel is compiled: only the model in use is compiled.

- ``paper``: ``par = [c, 0, 0, eps]`` with ``c = C_r rho d / 2`` [kg/m^2];
  ``g = -c m u``, ``m = sqrt(|a x u|^2 + eps^2)``.
- ``crossflow``: ``par = [c_n, c_t, d / nu, eps]`` with ``c_n = rho d / 2``,
  ``c_t = rho pi d C_t / 2`` [kg/m^2]; ``g = |a| (-c_n C_n(Re) n u_n - c_t tau u_t)``,
  ``n = sqrt(|u_n|^2 + eps^2)``, ``tau = sqrt(|u_t|^2 + eps^2)``, ``Re = n d / nu``.

``eps`` [m/s] regularizes the norms so that the Jacobians stay finite at
``u = 0``; the force there is exactly zero (every term carries a factor ``u``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernels import OUTER, INLINE, INNER, scatter_band


@njit(**INNER)
def _scratch():
    """The point kernels' work arrays ``a, u, g (3,)``, ``Gu, Ga (3, 3)``."""
    return np.empty(3), np.empty(3), np.empty(3), np.empty((3, 3)), np.empty((3, 3))


@njit(**INNER)
def _point_state(q, v, base, Sg, sxg, wind, a, u):
    """Tangent ``a = r_x`` and relative velocity ``u = r_dot - wind`` (3,) at a point."""
    for i in range(3):
        sa = 0.0
        su = 0.0
        for k in range(Sg.shape[0]):
            j = base + 3 * k + i
            sa += sxg[k] * q[j]
            su += Sg[k] * v[j]
        a[i] = sa
        u[i] = su - wind[i]


@njit(**INLINE)
def _point_au(q, v, base, S, sx, p, wind):
    """:func:`_point_state` at point ``p`` (rows of ``S, sx``) as six scalars ``(a_x, a_y,
    a_z, u_x, u_y, u_z)``: kept in registers (no scratch arrays that the compiler must
    assume may alias ``q, v, out``). Inlined by numba: as a call of its own it was about half
    of the paper law's force (1.05 against 0.52 us in a compiled loop); the tables are
    indexed in place rather than through row views ``S[p]`` (1.13 to 1.05 us)."""
    a0 = a1 = a2 = u0 = u1 = u2 = 0.0
    for k in range(S.shape[1]):
        j = base + 3 * k
        sk = sx[p, k]
        tk = S[p, k]
        a0 += sk * q[j]
        a1 += sk * q[j + 1]
        a2 += sk * q[j + 2]
        u0 += tk * v[j]
        u1 += tk * v[j + 1]
        u2 += tk * v[j + 2]
    return a0, a1, a2, u0 - wind[0], u1 - wind[1], u2 - wind[2]


@njit(**INNER)
def _paper_m(a0, a1, a2, u0, u1, u2, eps):
    """``(m, p)`` of the paper's law: ``p = a x u`` and ``m = sqrt(|p|^2 + eps^2)``."""
    p0 = a1 * u2 - a2 * u1
    p1 = a2 * u0 - a0 * u2
    p2 = a0 * u1 - a1 * u0
    return math.sqrt(p0 * p0 + p1 * p1 + p2 * p2 + eps * eps), p0, p1, p2


@njit(**INNER)
def _paper_point(q, v, base, Sg, sxg, wind, par, a, u, g, Gu, Ga, jac):
    """The paper's drag at a point of the element at ``base`` (shape functions
    ``Sg (8,)``, x-derivatives ``sxg (8,)``): the tangent ``a = r_x`` and the
    relative velocity ``u = r_dot - wind`` into ``a, u (3,)``, then
    ``g = -c |a x u| u`` into ``g (3,)`` and, if ``jac``, ``Gu = dg/du`` and
    ``Ga = dg/da`` into ``Gu, Ga (3, 3)``.

    Returns the power ``-g . u >= 0`` [W/m]."""
    _point_state(q, v, base, Sg, sxg, wind, a, u)
    c = par[0]
    m, p0, p1, p2 = _paper_m(a[0], a[1], a[2], u[0], u[1], u[2], par[3])
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    for i in range(3):
        g[i] = -c * m * u[i]
    if not jac:
        return c * m * uu
    # dm/du = (p x a) / m,  dm/da = (u x p) / m
    du0 = (p1 * a[2] - p2 * a[1]) / m
    du1 = (p2 * a[0] - p0 * a[2]) / m
    du2 = (p0 * a[1] - p1 * a[0]) / m
    da0 = (u[1] * p2 - u[2] * p1) / m
    da1 = (u[2] * p0 - u[0] * p2) / m
    da2 = (u[0] * p1 - u[1] * p0) / m
    for i in range(3):
        cu = -c * u[i]
        Gu[i, 0] = cu * du0
        Gu[i, 1] = cu * du1
        Gu[i, 2] = cu * du2
        Gu[i, i] -= c * m
        Ga[i, 0] = cu * da0
        Ga[i, 1] = cu * da1
        Ga[i, 2] = cu * da2
    return c * m * uu


@njit(**INNER)
def _crossflow_point(q, v, base, Sg, sxg, wind, par, a, u, g, Gu, Ga, jac):
    """Normal cylinder drag plus tangential skin friction (see the module docstring)
    at a point; arguments as for :func:`_paper_point`.

    ``C_n(Re) = 1 + 10 Re^(-2/3)`` for ``Re >= 1`` and ``11`` below.
    Returns the power ``-g . u >= 0`` [W/m]."""
    _point_state(q, v, base, Sg, sxg, wind, a, u)
    cn = par[0]
    ct = par[1]
    d_nu = par[2]
    eps = par[3]
    s2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    s = math.sqrt(s2)
    alpha = a[0] * u[0] + a[1] * u[1] + a[2] * u[2]
    r = alpha / s2
    ut0 = r * a[0]
    ut1 = r * a[1]
    ut2 = r * a[2]
    un0 = u[0] - ut0
    un1 = u[1] - ut1
    un2 = u[2] - ut2
    unn = un0 * un0 + un1 * un1 + un2 * un2
    utt = ut0 * ut0 + ut1 * ut1 + ut2 * ut2
    n = math.sqrt(unn + eps * eps)
    tau = math.sqrt(utt + eps * eps)
    re = n * d_nu
    if re >= 1.0:
        rp = re ** (-2.0 / 3.0)
        cd = 1.0 + 10.0 * rp
        hp = 1.0 + (10.0 / 3.0) * rp       # d(C_n n)/dn = C_n + n dC_n/dn
    else:
        cd = 11.0
        hp = 11.0
    h = cd * n
    G0 = -cn * h * un0 - ct * tau * ut0
    G1 = -cn * h * un1 - ct * tau * ut1
    G2 = -cn * h * un2 - ct * tau * ut2
    g[0] = s * G0
    g[1] = s * G1
    g[2] = s * G2
    power = s * (cn * h * unn + ct * tau * utt)
    if not jac:
        return power
    un = (un0, un1, un2)
    ut = (ut0, ut1, ut2)
    G = (G0, G1, G2)
    kn = cn * hp / n
    kt = ct / tau
    rn = r / n
    rt = r / tau
    for i in range(3):
        for j in range(3):
            aa = a[i] * a[j] / s2
            dij = 1.0 if i == j else 0.0
            # dg/du = s [-c_n (h P + h'/n un un^T) - c_t (tau T + ut ut^T / tau)]
            Gu[i, j] = s * (-cn * h * (dij - aa) - kn * un[i] * un[j]
                            - ct * tau * aa - kt * ut[i] * ut[j])
            # D_t = d ut / da = a u^T / s2 + r I - 2 r a a^T / s2; d un / da = -D_t
            Dt = a[i] * u[j] / s2 + r * dij - 2.0 * r * aa
            # dn/da = -r un / n,  dtau/da = r un / tau
            dG = (cn * h * Dt + cn * hp * un[i] * rn * un[j]
                  - ct * tau * Dt - ct * ut[i] * rt * un[j])
            Ga[i, j] = G[i] * a[j] / s + s * dG
    return power


@njit(**INNER)
def _drag_force(q, v, n_el, S, sx, w, paper, crossflow, wind, out):
    """Add the drag generalized force ``Q (n_dof,)`` [N] into ``out``."""
    nk = S.shape[1]
    stride = 3 * nk // 2
    if paper is not None:   # in scalars: three times faster than through the point arrays
        c = paper[0]
        for e in range(n_el):
            base = stride * e
            for p in range(w.shape[0]):
                a0, a1, a2, u0, u1, u2 = _point_au(q, v, base, S, sx, p, wind)
                m = _paper_m(a0, a1, a2, u0, u1, u2, paper[3])[0]
                g0 = -c * m * u0
                g1 = -c * m * u1
                g2 = -c * m * u2
                for k in range(nk):
                    wk = w[p] * S[p, k]
                    j = base + 3 * k
                    out[j] += wk * g0
                    out[j + 1] += wk * g1
                    out[j + 2] += wk * g2
    if crossflow is not None:
        a, u, g, Gu, Ga = _scratch()
        for e in range(n_el):
            base = stride * e
            for p in range(w.shape[0]):
                Sg = S[p]
                _crossflow_point(q, v, base, Sg, sx[p], wind, crossflow, a, u, g, Gu, Ga, False)
                for k in range(nk):
                    wk = w[p] * Sg[k]
                    for i in range(3):
                        out[base + 3 * k + i] += wk * g[i]


@njit(**OUTER)
def drag_force(q, v, n_el, S, sx, w, paper, crossflow, wind, out):
    """:func:`_drag_force` for Python callers."""
    _drag_force(q, v, n_el, S, sx, w, paper, crossflow, wind, out)


@njit(**OUTER)
def drag_power(q, v, n_el, S, sx, w, paper, crossflow, wind):
    """``-Q . v`` [W]: the power drawn from the yarn (``>= 0`` in still air).

    In still air it is summed as ``sum_p w_p (-g . u)`` with ``-g . u`` in its
    closed, non-negative form; in wind as ``sum_p w_p (-g . r_dot)``."""
    a, u, g, Gu, Ga = _scratch()
    still = wind[0] == 0.0 and wind[1] == 0.0 and wind[2] == 0.0
    total = 0.0
    nk = S.shape[1]
    stride = 3 * nk // 2
    for e in range(n_el):
        base = stride * e
        for p in range(w.shape[0]):
            Sg = S[p]
            pu = 0.0
            if paper is not None:
                pu = _paper_point(q, v, base, Sg, sx[p], wind, paper, a, u, g, Gu, Ga, False)
            if crossflow is not None:
                pu = _crossflow_point(q, v, base, Sg, sx[p], wind, crossflow, a, u, g, Gu, Ga,
                                      False)
            if still:
                total += w[p] * pu
            else:
                gv = 0.0
                for i in range(3):
                    rd = 0.0
                    for k in range(nk):
                        rd += Sg[k] * v[base + 3 * k + i]
                    gv += g[i] * rd
                total -= w[p] * gv
    return total


@njit(**INNER)
def _frobenius(G):
    s = 0.0
    for i in range(3):
        for j in range(3):
            s += G[i, j] * G[i, j]
    return math.sqrt(s)


@njit(**INNER)
def _drag_tangent_ratio(q, v, n_el, S, sx, w, paper, crossflow, wind, cq, cv, mu, slope):
    """How much the drag's Jacobian moves a dynamic Newton matrix ``M + cv C + cq K``:
    ``max_p (|cv| |dg/du| + |cq| |dg/da| slope) / mu`` over the points [-].

    The velocity part bounds the generalized eigenvalues of ``cv dQ/dv`` against the
    centre line's mass ``mu int S^T S dx`` (a Rayleigh quotient with the point's spectral
    norm ``|dg/du|``; the beam's mass adds its section inertia on top, which only lowers
    them); the position part is an estimate, ``slope`` [1/m] standing for ``|r_x| / |r|``
    of a correction. The paper's law takes the closed bounds ``|dg/du| <= 2 c |a| |u|``,
    ``|dg/da| <= c |u|^2``; the cross flow the Frobenius norms of its exact Jacobians."""
    nk = S.shape[1]
    stride = 3 * nk // 2
    worst = 0.0
    if paper is not None:
        c = paper[0]
        for e in range(n_el):
            base = stride * e
            for p in range(w.shape[0]):
                a0, a1, a2, u0, u1, u2 = _point_au(q, v, base, S, sx, p, wind)
                ua = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
                aa = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
                worst = max(worst, c * ua * (2.0 * abs(cv) * aa + abs(cq) * ua * slope))
    if crossflow is not None:
        a, u, g, Gu, Ga = _scratch()
        for e in range(n_el):
            base = stride * e
            for p in range(w.shape[0]):
                _crossflow_point(q, v, base, S[p], sx[p], wind, crossflow, a, u, g, Gu, Ga, True)
                worst = max(worst, abs(cv) * _frobenius(Gu) + abs(cq) * _frobenius(Ga) * slope)
    return worst / mu


@njit(**OUTER)
def drag_tangent_ratio(q, v, n_el, S, sx, w, paper, crossflow, wind, cq, cv, mu, slope):
    """:func:`_drag_tangent_ratio` for Python callers."""
    return _drag_tangent_ratio(q, v, n_el, S, sx, w, paper, crossflow, wind, cq, cv, mu, slope)


@njit(**INNER)
def _drag_add_jacobian(q, v, n_el, S, sx, w, paper, crossflow, wind, cq, cv, free_index, ab, off):
    """Add ``-cq dQ/dq - cv dQ/dv`` on the free coordinates into band ``ab``.

    Element by element: ``ke (3 n_k, 3 n_k) = cq dQ_e/dq_e + cv dQ_e/dv_e``, then
    ``-ke`` into the band."""
    a, u, g, Gu, Ga = _scratch()
    nk = S.shape[1]
    stride = 3 * nk // 2
    M = np.empty((nk, 3, 3))
    ke = np.empty((3 * nk, 3 * nk))
    for e in range(n_el):
        base = stride * e
        ke[:, :] = 0.0
        for p in range(w.shape[0]):
            Sg = S[p]
            sxg = sx[p]
            if paper is not None:
                _paper_point(q, v, base, Sg, sxg, wind, paper, a, u, g, Gu, Ga, True)
            if crossflow is not None:
                _crossflow_point(q, v, base, Sg, sxg, wind, crossflow, a, u, g, Gu, Ga, True)
            wp = w[p]
            # M[l] = cv S_l Gu + cq sx_l Ga  (3x3 per block l)
            for l in range(nk):
                fv = cv * Sg[l]
                fq = cq * sxg[l]
                for i in range(3):
                    for j in range(3):
                        M[l, i, j] = fv * Gu[i, j] + fq * Ga[i, j]
            for k in range(nk):
                wk = wp * Sg[k]
                if wk == 0.0:
                    continue
                for l in range(nk):
                    if Sg[l] == 0.0 and sxg[l] == 0.0:
                        continue            # the y, z gradient blocks on the axis
                    for i in range(3):
                        for j in range(3):
                            ke[3 * k + i, 3 * l + j] += wk * M[l, i, j]
        scatter_band(ke, free_index, base, -1.0, ab, off)


@njit(**OUTER)
def drag_add_jacobian(q, v, n_el, S, sx, w, paper, crossflow, wind, cq, cv, free_index, ab, off):
    """:func:`_drag_add_jacobian` for Python callers."""
    _drag_add_jacobian(q, v, n_el, S, sx, w, paper, crossflow, wind, cq, cv, free_index, ab, off)
