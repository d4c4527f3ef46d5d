"""Compiled kernels of the yarn-body contact term (numba).

Conventions of :mod:`yarn_env.physics.kernels`: element ``e`` owns ``q[s e : s e + 2 s]``
with ``s`` coordinates per node, its centre-line shape block ``k`` is
``q[s e + 3 k : s e + 3 k + 3]``; forces are added into ``out``, ``-cq dQ/dq - cv dQ/dv``
into the band ``ab``.

The yarn's centre line is sampled at fixed points of every element, ``x_p = sum_k S_pk
e_k`` at ``xi = p / n_s``, ``p = 0 .. n_s`` (an element's last point is the next one's
first and is taken once), with the weights of the trapezoidal rule ``w_p`` [m] (``l / n_s``,
half at the yarn's two ends): the ends are sampled too, so a free end cannot pass
through a wire; the bodies are the primitive rows ``P`` of
:mod:`yarn_env.bodies.distance_kernels`. At a point, for each body, the primitive of
that body nearest to it (the body's solid is the union of its primitives) gives the
signed distance ``phi``, the outward normal ``n`` and the penetration ``p = r - phi``
(``r`` the yarn radius). The force per reference length [N/m]:

- normal: ``f_e(p) = k p^2 / (2 delta)`` for ``0 < p < delta``, ``k (p - delta / 2)``
  beyond (``k`` [N/m^2] the stiffness, ``delta`` [m] the smoothing depth): continuous
  with its slope, zero out of contact, with potential ``V(p)``; damped by ``zeta`` times
  the critical dashpot of that spring on the yarn's mass per length ``rho``, ``f_n =
  max(0, f_e + 2 zeta sqrt(f_e'(p) rho) p_dot)`` (``p_dot = -n . (r_dot - v_s)``): a yarn
  does not bounce, and the contact's own vibration (a stiff spring on a light yarn) would
  otherwise stay in the motion and let friction slip;
- friction: ``f_t = -mu f_n m(|u_t|) u_t / |u_t|`` on the slip ``u_t = (I - n n^T)(r_dot
  - v_s)`` relative to the body's surface velocity ``v_s``, with the mollifier of IPC
  (Li et al. 2020, eq. 14) ``m(s) = 2 s / eps - s^2 / eps^2`` below the slip speed
  ``eps`` [m/s] and 1 above: Coulomb's law exactly while slipping faster than ``eps``,
  continuous with its slope at ``s = 0``.

The Newton matrix is ``w_p S_k S_l`` times the point's 3 x 3 blocks: the normal law's
slope and damping and the normal's rotation (``f_n dn/dx``), friction's change with
``f_n``, and friction's rate on the slip: its derivative ``mu f_n (m / s P + (m' - m / s)
/ s  t t^T)`` (``t`` the slip, ``P = I - n n^T``) below the slip speed ``eps``, and above it
the *secant* rate ``mu f_n m / s P``: there the force no longer grows with the slip
(``m' = 0``), so a Newton step with the derivative from a sliding point overshoots to the
far side of stick and back, the classic divergence of regularized Coulomb friction (a
yarn hitting a wire at 3 m/s: no step converged down to ``dt / 2^10``); the secant makes
that correction a fixed-point step that does not reverse the slip, the residual stays
exact, and the iteration converges to the same state. The rotation of the tangent plane
(``dn/dx`` in the slip) and the surface velocity's change with ``x`` are left out.

Broad phase: an element is tested against a primitive only where their bounding spheres
meet: the element's encloses the Bezier control polygon of its Hermite centre line
(``hb``: its position and slope blocks; ``l3 = l / 3``), which holds the curve.

``prm (8,)``: yarn radius ``r`` [m], ``k`` [N/m^2], ``delta`` [m], ``eps`` [m/s], the travel
fraction (:func:`contact_step_ok`), ``zeta`` [-], ``rho`` [kg/m], the Newton tolerance in
contact relative to the penetration [-] (:func:`contact_tolerance`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..bodies.distance_kernels import (C_BOUND, C_BOUND_R, C_MU, C_TRAVEL, C_VEL, CAPSULE,
                                       signed_distance, surface_velocity)
from ..jit import OUTER, INNER
from .kernels import scatter_band

R_, K_, DELTA_, EPS_, TRAVEL_, ZETA_, RHO_, TOL_ = range(8)


@njit(**INNER)
def _normal_law(p, k, delta):
    """``(f_e [N/m], df_e/dp [N/m^2], d2f_e/dp2 [N/m^3], V [J/m])`` of the elastic normal law at
    penetration ``p`` [m]."""
    if p <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if p < delta:
        return 0.5 * k * p * p / delta, k * p / delta, k / delta, k * p * p * p / (6.0 * delta)
    e = p - 0.5 * delta
    return k * e, k, 0.0, k * delta * delta / 24.0 + 0.5 * k * e * e


@njit(**INNER)
def _mollifier(s, eps):
    """``(m(s) / s, (dm/ds / s - m / s^2) / s)``: the friction's scale of ``u_t`` and the
    coefficient of ``u_t u_t^T`` in its derivative (which the Newton matrix takes while
    sticking only, :func:`contact_matrix`)."""
    if s < eps:
        a = 2.0 / eps - s / (eps * eps)
        b = -1.0 / (eps * eps * s) if s > 0.0 else 0.0
        return a, b
    return 1.0 / s, -1.0 / (s * s * s)


@njit(**INNER)
def _element_sphere(q, base, hb, l3):
    """Centre ``(3,)`` and radius [m] of a sphere that holds element ``base``'s centre
    line (the Bezier control polygon of its Hermite segment)."""
    c = np.empty((4, 3))
    for i in range(3):
        p0 = q[base + 3 * hb[0] + i]
        t0 = q[base + 3 * hb[1] + i]
        p1 = q[base + 3 * hb[2] + i]
        t1 = q[base + 3 * hb[3] + i]
        c[0, i], c[1, i], c[2, i], c[3, i] = p0, p0 + l3 * t0, p1 - l3 * t1, p1
    m = np.empty(3)
    for i in range(3):
        m[i] = 0.5 * (c[0, i] + c[3, i])
    r = 0.0
    for j in range(4):
        d = math.sqrt((c[j, 0] - m[0]) ** 2 + (c[j, 1] - m[1]) ** 2 + (c[j, 2] - m[2]) ** 2)
        r = max(r, d)
    return m, r


@njit(**INNER)
def _candidates(P, B, m, r, reach, cand):
    """Fill ``cand`` with the primitives whose bounding sphere comes within ``reach`` of
    the sphere ``(m, r)``; returns their count (in row order: one body's consecutive). A
    body whose own sphere (``B``, :attr:`~yarn_env.bodies.geometry.Geometry.B`) is out of
    reach is skipped whole."""
    n = 0
    for b in range(B.shape[0]):
        dx = m[0] - B[b, 0]
        dy = m[1] - B[b, 1]
        dz = m[2] - B[b, 2]
        if math.sqrt(dx * dx + dy * dy + dz * dz) > r + B[b, 3] + reach:
            continue
        for j in range(int(B[b, 4]), int(B[b, 5])):
            dx = m[0] - P[j, C_BOUND]
            dy = m[1] - P[j, C_BOUND + 1]
            dz = m[2] - P[j, C_BOUND + 2]
            if math.sqrt(dx * dx + dy * dy + dz * dz) <= r + P[j, C_BOUND_R] + reach:
                cand[n] = j
                n += 1
    return n


@njit(**INNER)
def _n_points(e, n_el, S):
    """The sample points of element ``e``: its rows of ``S`` but the last (the next element's
    first), the last element all of them."""
    return S.shape[0] if e == n_el - 1 else S.shape[0] - 1


@njit(**INNER)
def _weight(e, p, n_el, w):
    """Line weight [m] of point ``p`` of element ``e``: the trapezoidal rule over the yarn
    (half at its two ends)."""
    if (e == 0 and p == 0) or (e == n_el - 1 and p == w.shape[0] - 1):
        return 0.5 * w[p]
    return w[p]


@njit(**INNER)
def _point(q, base, S, p):
    x = y = z = 0.0
    for k in range(S.shape[1]):
        j = base + 3 * k
        x += S[p, k] * q[j]
        y += S[p, k] * q[j + 1]
        z += S[p, k] * q[j + 2]
    return x, y, z


@njit(**INNER)
def _nearest(P, cand, a, b, x, y, z):
    """The primitive of ``cand[a:b]`` (one body's) nearest the point, and its distance,
    normal, curvature, side: ``(j, phi, nx, ny, nz, kappa, side)``."""
    best = -1
    bphi = np.inf
    bn = (0.0, 0.0, 0.0)
    bk, bs = 0.0, 0
    for c in range(a, b):
        j = cand[c]
        phi, nx, ny, nz, kappa, side = signed_distance(P, j, x, y, z)
        if phi < bphi:
            best, bphi, bn, bk, bs = j, phi, (nx, ny, nz), kappa, side
    return best, bphi, bn[0], bn[1], bn[2], bk, bs


@njit(**INNER)
def _point_force(P, j, prm, x, y, z, ux, uy, uz, phi, nx, ny, nz):
    """The normal law and friction at a point in contact with primitive ``j`` (velocity
    ``u``): ``(f_n, df_n/dp, df_n/dp_dot, V, f_e, slip speed, m(s)/s, rate coefficient, tx,
    ty, tz, p_dot)`` with ``t`` the slip ``u_t`` and ``p_dot`` the rate of penetration; the
    force per length [N/m] is ``f_n n - mu f_n m(s)/s t``."""
    fe, dfe, ddfe, V = _normal_law(prm[R_] - phi, prm[K_], prm[DELTA_])
    sx, sy, sz = surface_velocity(P, j, x, y, z)
    ux -= sx
    uy -= sy
    uz -= sz
    un = ux * nx + uy * ny + uz * nz
    # normal damping: a dashpot of zeta times the critical one of the contact spring's
    # stiffness on the yarn's mass per length, on the rate of penetration -u.n
    fn = fe
    dfn = dfe
    dfn_rate = 0.0
    if dfe > 0.0 and prm[ZETA_] > 0.0:
        root = math.sqrt(dfe * prm[RHO_])
        c = 2.0 * prm[ZETA_] * root
        fn = fe - c * un
        dfn = dfe - prm[ZETA_] * prm[RHO_] * ddfe / root * un
        dfn_rate = c
    if fn <= 0.0:
        fn = dfn = dfn_rate = 0.0
    tx, ty, tz = ux - un * nx, uy - un * ny, uz - un * nz
    s = math.sqrt(tx * tx + ty * ty + tz * tz)
    a, b = _mollifier(s, prm[EPS_])
    return fn, dfn, dfn_rate, V, fe, s, a, b, tx, ty, tz, -un


@njit(**INNER)
def _groups(P, cand, n_cand, bounds):
    """Split ``cand[:n_cand]`` into runs of one body: ``bounds[g], bounds[g + 1]``; returns
    the number of runs."""
    g = 0
    bounds[0] = 0
    for c in range(1, n_cand):
        if P[cand[c], 1] != P[cand[c - 1], 1]:
            g += 1
            bounds[g] = c
    if n_cand > 0:
        g += 1
        bounds[g] = n_cand
    return g


#: the columns of a contact row (:func:`_gather`): element, sample, primitive, line weight
#: [m], point (3) [m], normal (3), curvature [1/m], round side (0/1), f_n [N/m], df_n/dp
#: [N/m^2], df_n/dp_dot [N s/m^2], V [J/m], slip speed [m/s], m(s)/s, the derivative's
#: t t^T coefficient, slip t (3) [m/s], p_dot [m/s], f_e [N/m], the yarn's velocity (3)
#: [m/s], penetration [m]
(W_E, W_P, W_J, W_W, W_X, W_N, W_KAPPA, W_SIDE, W_FN, W_DFN, W_DFR, W_V, W_SP, W_A, W_B, W_T,
 W_PR, W_FE, W_U, W_PEN) = (0, 1, 2, 3, 4, 7, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 22, 23,
                           24, 27)
N_ROW = 28


@njit(**INNER)
def _gather(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf):
    """Every (sample point, body) pair in contact at ``q, v``, one row of ``buf (n, N_ROW)``
    each (the columns ``W_*``), in element order; returns their number. ``buf`` has a row
    for every pair: ``n_el n_s`` samples times the bodies, plus the last node's."""
    r = prm[R_]
    n = 0
    for e in range(n_el):
        base = s * e
        m, rad = _element_sphere(q, base, hb, l3)
        n_cand = _candidates(P, B, m, rad, r, cand)
        if n_cand == 0:
            continue
        n_g = _groups(P, cand, n_cand, bounds)
        for p in range(_n_points(e, n_el, S)):
            x, y, z = _point(q, base, S, p)
            for g in range(n_g):
                j, phi, nx, ny, nz, kappa, side = _nearest(P, cand, bounds[g], bounds[g + 1],
                                                           x, y, z)
                if phi >= r:
                    continue
                ux, uy, uz = _point(v, base, S, p)
                fn, dfn, dfr, V, fe, sp, a, b, tx, ty, tz, pr = _point_force(
                    P, j, prm, x, y, z, ux, uy, uz, phi, nx, ny, nz)
                row = buf[n]
                row[W_E], row[W_P], row[W_J], row[W_W] = e, p, j, _weight(e, p, n_el, w)
                row[W_X], row[W_X + 1], row[W_X + 2] = x, y, z
                row[W_N], row[W_N + 1], row[W_N + 2] = nx, ny, nz
                row[W_KAPPA], row[W_SIDE] = kappa, side
                row[W_FN], row[W_DFN], row[W_DFR], row[W_V] = fn, dfn, dfr, V
                row[W_SP], row[W_A], row[W_B] = sp, a, b
                row[W_T], row[W_T + 1], row[W_T + 2] = tx, ty, tz
                row[W_PR] = pr
                row[W_FE] = fe
                row[W_U], row[W_U + 1], row[W_U + 2] = ux, uy, uz
                row[W_PEN] = r - phi
                n += 1
    return n


@njit(**OUTER)
def contact_force(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf, out):
    """Add the contact force ``Q (n_dof,)`` [N] into ``out``; returns the contact energy
    ``sum w_p V`` [J] and the power drawn from the yarn by friction and the normal dashpot
    [W]. ``s``: coordinates per node; ``S (n_s + 1, n_k)``, ``w (n_s + 1,)`` [m]: the sample
    points; ``cand``, ``bounds`` int scratch of at least ``m``, ``m + 1``; ``buf`` the
    contact rows (:func:`_gather`)."""
    energy = 0.0
    power = 0.0
    for i in range(_gather(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf)):
        row = buf[i]
        e, p, wp, fn = int(row[W_E]), int(row[W_P]), row[W_W], row[W_FN]
        g = P[int(row[W_J]), C_MU] * fn * row[W_A]
        energy += wp * row[W_V]
        # friction's power (its force on the yarn's velocity) and the dashpot's
        for k in range(3):
            power += wp * g * row[W_T + k] * row[W_U + k]
        power += wp * (fn - row[W_FE]) * row[W_PR]
        base = s * e
        for k in range(S.shape[1]):
            c = wp * S[p, k]
            jj = base + 3 * k
            for i1 in range(3):
                out[jj + i1] += c * (fn * row[W_N + i1] - g * row[W_T + i1])
    return energy, power


@njit(**OUTER)
def contact_matrix(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf, cq, cv, free_index,
                   ab, off, ke):
    """Add ``cq K + cv C`` of the contact force (``K = -dQ/dq``, ``C = -dQ/dv``, see the
    module docstring for what is in them) into the band ``ab``; ``ke (n_e, n_e)``
    scratch."""
    A = np.empty((3, 3))
    n_rows = _gather(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf)
    for i in range(n_rows):
        row = buf[i]
        e, p, j, wp = int(row[W_E]), int(row[W_P]), int(row[W_J]), row[W_W]
        if i == 0 or int(buf[i - 1, W_E]) != e:
            ke[:, :] = 0.0
        fn, dfn, dfr, a, kappa = row[W_FN], row[W_DFN], row[W_DFR], row[W_A], row[W_KAPPA]
        side = row[W_SIDE]
        mu = P[j, C_MU]
        # the derivative while sticking, the secant while sliding (module docstring)
        bs = row[W_B] if row[W_SP] < prm[EPS_] else 0.0
        o = 8 if int(P[j, 0]) == CAPSULE else 5       # the axis of a round side
        for i1 in range(3):
            n1, t1, a1 = row[W_N + i1], row[W_T + i1], side * P[j, o + i1]
            for i2 in range(3):
                n2, t2, a2 = row[W_N + i2], row[W_T + i2], P[j, o + i2]
                proj = (1.0 if i1 == i2 else 0.0) - n1 * n2
                # K: the normal law's slope, the normal's rotation, friction's f_n
                kk = dfn * n1 * n2 - fn * kappa * (proj - a1 * a2) - mu * a * dfn * t1 * n2
                # C: the dashpot, friction's rate on the slip, its change with the damped f_n
                cc = dfr * n1 * n2 + mu * fn * (a * proj + bs * t1 * t2) - mu * a * dfr * t1 * n2
                A[i1, i2] = cq * kk + cv * cc
        for k1 in range(S.shape[1]):
            for k2 in range(S.shape[1]):
                c = wp * S[p, k1] * S[p, k2]
                for i1 in range(3):
                    for i2 in range(3):
                        ke[3 * k1 + i1, 3 * k2 + i2] += c * A[i1, i2]
        if i == n_rows - 1 or int(buf[i + 1, W_E]) != e:
            scatter_band(ke, free_index, s * e, 1.0, ab, off)


@njit(**OUTER)
def contact_step_ok(q0, q1, n_el, s, S, hb, l3, P, B, prm, cand, bounds, h):
    """False where a step from ``q0`` to ``q1`` moves a sample point, near a body, by more
    than ``prm[TRAVEL_]`` of ``(feature + r)`` along the body's normal (at either end of
    the step), relative to the body (``P`` placed at the step's end, a body of velocity
    ``u`` was ``u h`` behind at its start, ``h`` [s] the step): such a step could carry
    the point through a thin body (tunnelling), and is to be cut. A feature is a wire's or
    cylinder's radius, a box's smallest half edge
    (:data:`~yarn_env.bodies.distance_kernels.C_TRAVEL`)."""
    r = prm[R_]
    frac = prm[TRAVEL_]
    body_reach = 0.0
    if h != 0.0:
        for j in range(P.shape[0]):
            body_reach = max(body_reach, abs(h) * math.sqrt(
                P[j, C_VEL] ** 2 + P[j, C_VEL + 1] ** 2 + P[j, C_VEL + 2] ** 2))
    for e in range(n_el):
        base = s * e
        m0, r0 = _element_sphere(q0, base, hb, l3)
        m1, r1 = _element_sphere(q1, base, hb, l3)
        d = math.sqrt((m1[0] - m0[0]) ** 2 + (m1[1] - m0[1]) ** 2 + (m1[2] - m0[2]) ** 2)
        n_cand = _candidates(P, B, m0, max(r0, r1) + d + body_reach, r, cand)
        if n_cand == 0:
            continue
        for p in range(_n_points(e, n_el, S)):
            xa, ya, za = _point(q0, base, S, p)
            x1, y1, z1 = _point(q1, base, S, p)
            for c in range(n_cand):
                j = cand[c]
                # the start point where it was relative to the body, in the body's place
                # at the step's end
                x0 = xa + P[j, C_VEL] * h
                y0 = ya + P[j, C_VEL + 1] * h
                z0 = za + P[j, C_VEL + 2] * h
                dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
                reach = math.sqrt(dx * dx + dy * dy + dz * dz)
                limit = frac * (P[j, C_TRAVEL] + r)
                if reach <= limit:
                    continue
                for end in range(2):
                    if end == 0:
                        phi, nx, ny, nz, kappa, side = signed_distance(P, j, x0, y0, z0)
                    else:
                        phi, nx, ny, nz, kappa, side = signed_distance(P, j, x1, y1, z1)
                    if phi - r < reach and abs(dx * nx + dy * ny + dz * nz) > limit:
                        return False
    return True


@njit(**OUTER)
def contact_tolerance(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf, tol):
    """The Newton tolerance [m] at ``q``: ``tol``, or where a sample point is in contact
    ``prm[TOL_]`` times the deepest penetration ``p`` if that is less (at least 1e-13 m).

    A yarn resting on a body is pressed in by nanometres (its weight on the contact
    spring), and an iterate accepted at the solver's tolerance (1e-8 m by default) carries
    force errors of that order and more: enough to let the yarn chatter on the body and
    creep where friction holds it (a yarn on an incline at 0.9 of the friction angle: 29 mm
    in 1 s at 1e-8 m, 68 um, the mollifier's own creep, at 1e-10 m). A tolerance relative
    to the penetration resolves the contact force to the same fraction at every load."""
    deepest = 0.0
    for i in range(_gather(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf)):
        deepest = max(deepest, buf[i, W_PEN])
    if deepest <= 0.0:
        return tol
    return min(tol, max(1e-13, prm[TOL_] * deepest))


@njit(**OUTER)
def contact_points(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf, out):
    """The sample points in contact, one row each into ``out (n_max, 9)``: body index,
    point (3) [m], normal force ``w f_n`` [N], slip speed [m/s], penetration [m], element,
    sample; returns the number of rows (at most ``n_max``)."""
    n = min(_gather(q, v, n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf), out.shape[0])
    for i in range(n):
        row = buf[i]
        out[i, 0] = P[int(row[W_J]), 1]
        out[i, 1:4] = row[W_X:W_X + 3]
        out[i, 4] = row[W_W] * row[W_FN]
        out[i, 5] = row[W_SP]
        out[i, 6] = row[W_PEN]
        out[i, 7] = row[W_E]
        out[i, 8] = row[W_P]
    return n
