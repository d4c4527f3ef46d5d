"""Compiled kernels of the ANCF rod element (:mod:`yarn_env.physics.rod`).

Coordinates: the cable's ``[r, r_x]`` per node first (element ``e`` owns
``q[6 e : 6 e + 12]``), then one director ``m`` (3,) per node from ``dbase = 6 n_nodes``
(node ``n`` at ``q[dbase + 3 n : dbase + 3 n + 3]``). An element's 18 local coordinates
are ``[r_A, a_A, r_B, a_B, m_A, m_B]`` (``a = r_x``); :func:`_gidx` maps them to ``q``.

At a node, with ``t = a / |a|``: the material director ``d = p / |p|``, ``p = m - (m.t) t``
(the director's part normal to the tangent), and ``b = t x d``.

- *Twist* of an element: the angle ``Theta`` about ``t_B`` from the director of node A
  carried to node B by the smallest rotation ``P`` that turns ``t_A`` into ``t_B`` (the
  discrete parallel transport of discrete elastic rods, Bergou et al. 2008) to the
  director of node B. Energy ``GJ / (2 l) Theta^2``; the gradient
  ``dTheta = kb/2 . (dt_A + dt_B) + dalpha_B - dalpha_A`` with the curvature binormal
  ``kb = 2 t_A x t_B / (1 + t_A . t_B)`` and the director turns
  ``dalpha = (b . dm - (m . t)(b . dt)) / |p|``.
- *Director constraint* (a penalty per node and unit length):
  ``K/2 (m . a)^2 + K/8 (m . m - 1)^2``; it keeps ``m`` a unit vector normal to the yarn
  and carries none of the physics (its forces are the director's inertia, about ``1e-7``
  of the bending forces).
- *Bending damping in the material frame*: at a point, with the curvature vector
  ``k = a x b / |a|^3`` (``a = r'``, ``b = r''``) and the frame's angular velocity
  ``w = t x t_dot + w_t t``, the material rate of the curvature is
  ``beta = P_t k_dot - w_t (t x k)`` (``P_t`` the projection normal to ``t``): zero for
  every rigid motion. ``w_t = t . (N_A w_A + N_B w_B)`` interpolates the nodes' angular
  velocities ``w_X = t_X x t_X_dot + psi_X t_X``, ``psi_X = b_X . d_X_dot`` (exact for a
  rigid motion, where ``w_A = w_B``). Dissipation ``etaI |beta|^2`` per unit length; the
  force ``-etaI B^T beta`` with ``beta = B v``; the Newton matrix takes ``cv etaI B^T B``
  (the exact ``dQ/dv``; ``dQ/dq``, of the order ``h |v| / R`` of it, is left out).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .cable_point_kernels import _gather3
from .kernels import OUTER, INNER


@njit(**INNER, inline="always")
def _gidx(e, i, dbase):
    """Index in ``q`` of local coordinate ``i`` (0..17) of element ``e``."""
    if i < 12:
        return 6 * e + i
    return dbase + 3 * e + (i - 12)


@njit(**INNER, inline="always")
def _frame_scalars(q, ia, im):
    """``(t0, t1, t2, b0, b1, b2, |a|, |p|, m.t)`` of the node with ``a = q[ia:ia+3]``
    and director ``m = q[im:im+3]`` (see :func:`_node_frame`)."""
    a0, a1, a2 = q[ia], q[ia + 1], q[ia + 2]
    na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    t0, t1, t2 = a0 / na, a1 / na, a2 / na
    m0, m1, m2 = q[im], q[im + 1], q[im + 2]
    mt = m0 * t0 + m1 * t1 + m2 * t2
    p0, p1, p2 = m0 - mt * t0, m1 - mt * t1, m2 - mt * t2
    np_ = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    d0, d1, d2 = p0 / np_, p1 / np_, p2 / np_
    return (t0, t1, t2, t1 * d2 - t2 * d1, t2 * d0 - t0 * d2, t0 * d1 - t1 * d0, na, np_, mt)


@njit(**INNER)
def _node_frame(q, v, ia, im, fr):
    """Frame of a node into ``fr (5, 3)`` and its scalars, from ``a = q[ia:ia+3]`` and the
    director ``m = q[im:im+3]``: rows ``t, b, m, a_dot, m_dot``; returns
    ``(|a|, |p|, m.t)`` (:func:`_frame_scalars`)."""
    t0, t1, t2, b0, b1, b2, na, np_, mt = _frame_scalars(q, ia, im)
    fr[0, 0], fr[0, 1], fr[0, 2] = t0, t1, t2
    fr[1, 0], fr[1, 1], fr[1, 2] = b0, b1, b2
    for c in range(3):
        fr[2, c] = q[im + c]
        fr[3, c] = v[ia + c]
        fr[4, c] = v[im + c]
    return na, np_, mt


@njit(**INNER)
def _twist_gradient(q, e, dbase, g):
    """The twist ``Theta`` [rad] of element ``e`` and its gradient ``g (18,)`` in the
    element's local coordinates."""
    ta0, ta1, ta2, ba0, ba1, ba2, naa, npa, mta = _frame_scalars(q, 6 * e + 3, dbase + 3 * e)
    tb0, tb1, tb2, bb0, bb1, bb2, nab, npb, mtb = _frame_scalars(q, 6 * e + 9,
                                                                 dbase + 3 * e + 3)
    # d = b x t (b = t x d, d normal to t)
    da0 = ba1 * ta2 - ba2 * ta1
    da1 = ba2 * ta0 - ba0 * ta2
    da2 = ba0 * ta1 - ba1 * ta0
    db0 = bb1 * tb2 - bb2 * tb1
    db1 = bb2 * tb0 - bb0 * tb2
    db2 = bb0 * tb1 - bb1 * tb0
    c = ta0 * tb0 + ta1 * tb1 + ta2 * tb2
    k0 = ta1 * tb2 - ta2 * tb1
    k1 = ta2 * tb0 - ta0 * tb2
    k2 = ta0 * tb1 - ta1 * tb0
    # P d_A = c d + k x d + (k.d) k / (1 + c)
    kd = k0 * da0 + k1 * da1 + k2 * da2
    f = kd / (1.0 + c)
    pd0 = c * da0 + (k1 * da2 - k2 * da1) + f * k0
    pd1 = c * da1 + (k2 * da0 - k0 * da2) + f * k1
    pd2 = c * da2 + (k0 * da1 - k1 * da0) + f * k2
    cs = pd0 * db0 + pd1 * db1 + pd2 * db2
    x0 = pd1 * db2 - pd2 * db1
    x1 = pd2 * db0 - pd0 * db2
    x2 = pd0 * db1 - pd1 * db0
    sn = x0 * tb0 + x1 * tb1 + x2 * tb2
    theta = math.atan2(sn, cs)
    h = 1.0 / (1.0 + c)         # kb / 2 = k / (1 + c)
    ba = (ba0, ba1, ba2)
    bb = (bb0, bb1, bb2)
    kk = (k0, k1, k2)
    for j in range(3):
        kbj = kk[j] * h
        g[j] = 0.0
        g[6 + j] = 0.0
        g[3 + j] = (kbj + mta * ba[j] / npa) / naa
        g[9 + j] = (kbj - mtb * bb[j] / npb) / nab
        g[12 + j] = -ba[j] / npa
        g[15 + j] = bb[j] / npb
    return theta


@njit(**INNER)
def _penalty(q, e, dbase, kp, iL, out_g, out_h, with_h):
    """Director penalty of both nodes of element ``e`` (weight ``kp`` [N] each, director
    length ``1 / iL``): ``kp (s^2 / 2 + u^2 / 8)`` with ``s = m . a / L`` and
    ``u = m . m / L^2 - 1``. Returns its energy [J], writes its gradient ``out_g (18,)`` and,
    with ``with_h``, its Hessian ``out_h (18, 18)`` (local coordinates)."""
    U = 0.0
    iL2 = iL * iL
    for i in range(18):
        out_g[i] = 0.0
        if with_h:
            for j in range(18):
                out_h[i, j] = 0.0
    for X in range(2):
        ia = 6 * e + 3 + 6 * X
        im = dbase + 3 * e + 3 * X
        la = 3 + 6 * X          # local a
        lm = 12 + 3 * X         # local m
        s = 0.0
        mm = 0.0
        for c in range(3):
            s += q[im + c] * q[ia + c]
            mm += q[im + c] * q[im + c]
        s *= iL
        u = mm * iL2 - 1.0
        U += kp * (0.5 * s * s + 0.125 * u * u)
        for c in range(3):
            out_g[lm + c] += kp * (s * q[ia + c] * iL + 0.5 * u * q[im + c] * iL2)
            out_g[la + c] += kp * s * q[im + c] * iL
        if with_h:
            for i in range(3):
                for j in range(3):
                    ai, aj = q[ia + i], q[ia + j]
                    mi, mj = q[im + i], q[im + j]
                    dij = 1.0 if i == j else 0.0
                    out_h[lm + i, lm + j] += kp * iL2 * (ai * aj + 0.5 * u * dij
                                                         + mi * mj * iL2)
                    hma = kp * (ai * mj * iL2 + s * dij * iL)
                    out_h[lm + i, la + j] += hma
                    out_h[la + j, lm + i] += hma
                    out_h[la + i, la + j] += kp * iL2 * mi * mj
    return U


@njit(**INNER)
def _scatter_local(ke, e, dbase, free_index, scale, ab, off):
    """Add ``scale * ke (18, 18)`` (local coordinates of element ``e``) into the band."""
    for i in range(18):
        fi = free_index[_gidx(e, i, dbase)]
        if fi < 0:
            continue
        for j in range(18):
            fj = free_index[_gidx(e, j, dbase)]
            if fj < 0:
                continue
            ab[off + fi - fj, fj] += scale * ke[i, j]


@njit(**INNER)
def _frame_force(q, v, n_el, dbase, GJ_l, ct, kp, iL, out):
    """Add the twist (elastic ``GJ_l Theta``, viscous ``ct Theta_dot``) and director-penalty
    forces into ``out``; returns ``(energy [J], dissipated power [W])``."""
    g = np.empty(18)
    gp = np.empty(18)
    hp = np.empty((1, 1))
    U = 0.0
    P = 0.0
    for e in range(n_el):
        th = _twist_gradient(q, e, dbase, g)
        U += 0.5 * GJ_l * th * th + _penalty(q, e, dbase, kp, iL, gp, hp, False)
        rate = 0.0
        if ct != 0.0:
            for i in range(18):
                rate += g[i] * v[_gidx(e, i, dbase)]
            P += ct * rate * rate
        for i in range(18):
            out[_gidx(e, i, dbase)] -= (GJ_l * th + ct * rate) * g[i] + gp[i]
    return U, P


@njit(**INNER)
def _frame_matrix(q, n_el, dbase, GJ_l, ct, kp, iL, cq, cv, free_index, ab, off, ke):
    """Add ``cq K + cv C`` of the twist (``K = GJ/l g g^T``, the part in ``Theta`` left out;
    ``C = ct g g^T``, exact) and the director penalty (exact) into the band; ``ke (18, 18)``
    scratch."""
    g = np.empty(18)
    gp = np.empty(18)
    c = cq * GJ_l + cv * ct
    for e in range(n_el):
        _twist_gradient(q, e, dbase, g)
        _penalty(q, e, dbase, kp, iL, gp, ke, True)
        for i in range(18):
            for j in range(18):
                ke[i, j] = cq * ke[i, j] + c * g[i] * g[j]
        _scatter_local(ke, e, dbase, free_index, 1.0, ab, off)


@njit(**OUTER)
def frame_force(q, v, n_el, dbase, GJ_l, ct, kp, iL, out):
    """:func:`_frame_force` for Python callers; returns ``(energy [J], power [W])``."""
    return _frame_force(q, v, n_el, dbase, GJ_l, ct, kp, iL, out)


@njit(**OUTER)
def frame_matrix(q, n_el, dbase, GJ_l, ct, kp, iL, cq, cv, free_index, ab, off, ke):
    """:func:`_frame_matrix` for Python callers."""
    _frame_matrix(q, n_el, dbase, GJ_l, ct, kp, iL, cq, cv, free_index, ab, off, ke)


@njit(**OUTER)
def twist_angles(q, n_el, dbase, out):
    """The twist ``Theta`` [rad] of every element into ``out (n_el,)``."""
    g = np.empty(18)
    for e in range(n_el):
        out[e] = _twist_gradient(q, e, dbase, g)


# -- bending damping in the material frame -------------------------------------

@njit(**INNER)
def _bend_rate(q, v, e, dbase, sxp, sxxp, NA, NB, fa, fb, sa, sb, B, with_b):
    """The material bending rate ``beta (3,)`` at one point of element ``e`` (returned as a
    tuple) and, with ``with_b``, its matrix ``B (3, 18)`` (``beta = B v_local``).

    ``sxp, sxxp (4,)``: the Hermite derivatives at the point; ``NA, NB``: the linear
    weights of the nodes; ``fa, fb (5, 3)`` and ``sa, sb`` the nodes' frames and scalars
    (:func:`_node_frame`).
    """
    base = 6 * e
    a0, a1, a2 = _gather3(q, base, sxp)          # r', r'' and their rates at the point
    b0, b1, b2 = _gather3(q, base, sxxp)
    ad0, ad1, ad2 = _gather3(v, base, sxp)
    bd0, bd1, bd2 = _gather3(v, base, sxxp)
    n2 = a0 * a0 + a1 * a1 + a2 * a2
    na = math.sqrt(n2)
    i3 = 1.0 / (n2 * na)
    i5 = i3 / n2
    t0, t1, t2 = a0 / na, a1 / na, a2 / na
    c0 = a1 * b2 - a2 * b1        # a x b
    c1 = a2 * b0 - a0 * b2
    c2 = a0 * b1 - a1 * b0
    k0, k1, k2 = c0 * i3, c1 * i3, c2 * i3
    g0 = t1 * k2 - t2 * k1        # g = t x k
    g1 = t2 * k0 - t0 * k2
    g2 = t0 * k1 - t1 * k0
    aad = a0 * ad0 + a1 * ad1 + a2 * ad2
    # k_dot = (ad x b + a x bd) / |a|^3 - 3 (a . ad) (a x b) / |a|^5
    kd0 = ((ad1 * b2 - ad2 * b1) + (a1 * bd2 - a2 * bd1)) * i3 - 3.0 * aad * c0 * i5
    kd1 = ((ad2 * b0 - ad0 * b2) + (a2 * bd0 - a0 * bd2)) * i3 - 3.0 * aad * c1 * i5
    kd2 = ((ad0 * b1 - ad1 * b0) + (a0 * bd1 - a1 * bd0)) * i3 - 3.0 * aad * c2 * i5
    kt = kd0 * t0 + kd1 * t1 + kd2 * t2
    u0, u1, u2 = kd0 - kt * t0, kd1 - kt * t1, kd2 - kt * t2
    # w_t = sum_X N_X [(t x t_X) . a_X_dot / |a_X| + (t . t_X) psi_X]
    wt = 0.0
    for X in range(2):
        fr = fa if X == 0 else fb
        sc = sa if X == 0 else sb
        NX = NA if X == 0 else NB
        nax, npx, mtx = sc[0], sc[1], sc[2]
        x0, x1, x2 = fr[0, 0], fr[0, 1], fr[0, 2]
        y0 = t1 * x2 - t2 * x1
        y1 = t2 * x0 - t0 * x2
        y2 = t0 * x1 - t1 * x0
        ttx = t0 * x0 + t1 * x1 + t2 * x2
        bad = fr[1, 0] * fr[3, 0] + fr[1, 1] * fr[3, 1] + fr[1, 2] * fr[3, 2]
        bmd = fr[1, 0] * fr[4, 0] + fr[1, 1] * fr[4, 1] + fr[1, 2] * fr[4, 2]
        yad = y0 * fr[3, 0] + y1 * fr[3, 1] + y2 * fr[3, 2]
        psi = (bmd - mtx * bad / nax) / npx
        wt += NX * (yad / nax + ttx * psi)
        if with_b:
            la = 3 + 6 * X
            lm = 12 + 3 * X
            for c in range(3):
                ha = NX * ((y0, y1, y2)[c] - ttx * mtx * fr[1, c] / npx) / nax
                hm = NX * ttx * fr[1, c] / npx
                B[0, la + c] -= g0 * ha
                B[1, la + c] -= g1 * ha
                B[2, la + c] -= g2 * ha
                B[0, lm + c] -= g0 * hm
                B[1, lm + c] -= g1 * hm
                B[2, lm + c] -= g2 * hm
    if with_b:
        # column j of P Ka = P (-[b]x / |a|^3 - 3 (a x b) a^T / |a|^5) and of
        # P Kb = P [a]x / |a|^3, with [x]x e_j = x x e_j
        for j in range(3):
            e0 = 1.0 if j == 0 else 0.0
            e1 = 1.0 if j == 1 else 0.0
            e2 = 1.0 if j == 2 else 0.0
            aj = a0 if j == 0 else (a1 if j == 1 else a2)
            x0 = -(b1 * e2 - b2 * e1) * i3 - 3.0 * c0 * aj * i5
            x1 = -(b2 * e0 - b0 * e2) * i3 - 3.0 * c1 * aj * i5
            x2 = -(b0 * e1 - b1 * e0) * i3 - 3.0 * c2 * aj * i5
            y0 = (a1 * e2 - a2 * e1) * i3
            y1 = (a2 * e0 - a0 * e2) * i3
            y2 = (a0 * e1 - a1 * e0) * i3
            tx = t0 * x0 + t1 * x1 + t2 * x2
            ty = t0 * y0 + t1 * y1 + t2 * y2
            x0, x1, x2 = x0 - tx * t0, x1 - tx * t1, x2 - tx * t2
            y0, y1, y2 = y0 - ty * t0, y1 - ty * t1, y2 - ty * t2
            for k in range(4):
                s1, s2 = sxp[k], sxxp[k]
                B[0, 3 * k + j] += x0 * s1 + y0 * s2
                B[1, 3 * k + j] += x1 * s1 + y1 * s2
                B[2, 3 * k + j] += x2 * s1 + y2 * s2
    return u0 - wt * g0, u1 - wt * g1, u2 - wt * g2, g0, g1, g2, a0, a1, a2, b0, b1, b2


@njit(**INNER)
def _damping_element(q, v, e, dbase, sx, sxx, NA, NB, cw, mode, fe, ke, fa, fb, sa, sb, B):
    """One element of the material-frame bending damping. Mode 0: its force into
    ``fe (18,)`` (local coordinates); mode 1: its damping matrix ``C_e`` into ``ke (18, 18)``;
    mode 2: returns its dissipated power [W]. ``fa, fb (5, 3)``, ``sa, sb (3,)``,
    ``B (3, 18)`` scratch."""
    ia, ib = 6 * e + 3, 6 * e + 9
    ma, mb = dbase + 3 * e, dbase + 3 * e + 3
    sa[0], sa[1], sa[2] = _node_frame(q, v, ia, ma, fa)
    sb[0], sb[1], sb[2] = _node_frame(q, v, ib, mb, fb)
    for i in range(18):
        if mode == 0:
            fe[i] = 0.0
        elif mode == 1:
            for j in range(18):
                ke[i, j] = 0.0
    power = 0.0
    for p in range(cw.shape[0]):
        with_b = mode == 1
        if with_b:
            for i in range(3):
                for j in range(18):
                    B[i, j] = 0.0
        r = _bend_rate(q, v, e, dbase, sx[p], sxx[p], NA[p], NB[p], fa, fb, sa, sb, B, with_b)
        be0, be1, be2, g0, g1, g2, a0, a1, a2, b0, b1, b2 = r
        c = cw[p]
        if mode == 2:
            power += c * (be0 * be0 + be1 * be1 + be2 * be2)
        elif mode == 1:
            for i in range(18):
                for j in range(18):
                    ke[i, j] += c * (B[0, i] * B[0, j] + B[1, i] * B[1, j] + B[2, i] * B[2, j])
        else:
            n2 = a0 * a0 + a1 * a1 + a2 * a2
            na = math.sqrt(n2)
            i3 = 1.0 / (n2 * na)
            i5 = i3 / n2
            c0 = a1 * b2 - a2 * b1
            c1 = a2 * b0 - a0 * b2
            c2 = a0 * b1 - a1 * b0
            cb = c0 * be0 + c1 * be1 + c2 * be2
            # Ka^T beta = (b x beta) / |a|^3 - 3 a ((a x b) . beta) / |a|^5
            kA0 = (b1 * be2 - b2 * be1) * i3 - 3.0 * a0 * cb * i5
            kA1 = (b2 * be0 - b0 * be2) * i3 - 3.0 * a1 * cb * i5
            kA2 = (b0 * be1 - b1 * be0) * i3 - 3.0 * a2 * cb * i5
            # Kb^T beta = (beta x a) / |a|^3
            kB0 = (be1 * a2 - be2 * a1) * i3
            kB1 = (be2 * a0 - be0 * a2) * i3
            kB2 = (be0 * a1 - be1 * a0) * i3
            for k in range(4):
                s1, s2 = sx[p, k], sxx[p, k]
                fe[3 * k] -= c * (kA0 * s1 + kB0 * s2)
                fe[3 * k + 1] -= c * (kA1 * s1 + kB1 * s2)
                fe[3 * k + 2] -= c * (kA2 * s1 + kB2 * s2)
            gb = c * (g0 * be0 + g1 * be1 + g2 * be2)
            # + c (g . beta) h, h = d w_t / d v
            t0, t1, t2 = a0 / na, a1 / na, a2 / na
            for X in range(2):
                fr = fa if X == 0 else fb
                sc = sa if X == 0 else sb
                NX = NA[p] if X == 0 else NB[p]
                nax, npx, mtx = sc[0], sc[1], sc[2]
                x0, x1, x2 = fr[0, 0], fr[0, 1], fr[0, 2]
                ttx = t0 * x0 + t1 * x1 + t2 * x2
                y0 = t1 * x2 - t2 * x1
                y1 = t2 * x0 - t0 * x2
                y2 = t0 * x1 - t1 * x0
                la = 3 + 6 * X
                lm = 12 + 3 * X
                f1 = ttx * mtx / npx
                f2 = NX * ttx / npx
                fe[la] += gb * NX * (y0 - f1 * fr[1, 0]) / nax
                fe[la + 1] += gb * NX * (y1 - f1 * fr[1, 1]) / nax
                fe[la + 2] += gb * NX * (y2 - f1 * fr[1, 2]) / nax
                fe[lm] += gb * f2 * fr[1, 0]
                fe[lm + 1] += gb * f2 * fr[1, 1]
                fe[lm + 2] += gb * f2 * fr[1, 2]
    return power


@njit(**INNER)
def _damping_pass(q, v, n_el, dbase, sx, sxx, NA, NB, cw, out, free_index, cq, cv, ab, off, ke,
                  mode):
    """Mode 0: add the force into ``out``; mode 1: add ``cv C`` into the band (``C = -dQ/dv``
    exact; ``dQ/dq`` left out, see the module docstring; ``ke (18, 18)`` scratch); mode 2:
    return the dissipated power [W]. ``cw (n_p,)``: ``etaI`` times the points' weights
    [N m^2 s]."""
    fa = np.empty((5, 3))
    fb = np.empty((5, 3))
    sa = np.empty(3)
    sb = np.empty(3)
    B = np.zeros((3, 18))
    fe = np.empty(18)
    power = 0.0
    for e in range(n_el):
        if mode == 0:
            _damping_element(q, v, e, dbase, sx, sxx, NA, NB, cw, 0, fe, ke, fa, fb, sa, sb, B)
            for i in range(18):
                out[_gidx(e, i, dbase)] += fe[i]
        elif mode == 2:
            power += _damping_element(q, v, e, dbase, sx, sxx, NA, NB, cw, 2, fe, ke, fa, fb,
                                      sa, sb, B)
        else:
            _damping_element(q, v, e, dbase, sx, sxx, NA, NB, cw, 1, fe, ke, fa, fb, sa, sb, B)
            for i in range(18):
                for j in range(18):
                    ke[i, j] *= cv
            _scatter_local(ke, e, dbase, free_index, 1.0, ab, off)
    return power


@njit(**OUTER)
def damping_force(q, v, n_el, dbase, sx, sxx, NA, NB, cw, out):
    """Add the material-frame bending damping force into ``out (n_dof,)`` [N]."""
    ke = np.zeros((18, 18))
    _damping_pass(q, v, n_el, dbase, sx, sxx, NA, NB, cw, out, np.zeros(0, np.int64), 0.0, 0.0,
                  ke, 0, ke, np.int64(0))


@njit(**OUTER)
def damping_matrix(q, v, n_el, dbase, sx, sxx, NA, NB, cw, free_index, cq, cv, ab, off, ke):
    """Add ``cq K + cv C`` of the material-frame bending damping into the band."""
    _damping_pass(q, v, n_el, dbase, sx, sxx, NA, NB, cw, q[:0].copy(), free_index, cq, cv, ab,
                  off, ke, np.int64(1))


@njit(**OUTER)
def damping_power(q, v, n_el, dbase, sx, sxx, NA, NB, cw):
    """Dissipated power ``sum etaI w |beta|^2`` [W]."""
    ke = np.zeros((18, 18))
    return _damping_pass(q, v, n_el, dbase, sx, sxx, NA, NB, cw, np.zeros(0),
                         np.zeros(0, np.int64), 0.0, 0.0, ke, 0, ke, np.int64(2))
