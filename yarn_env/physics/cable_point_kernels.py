"""Point kernels of the ANCF cable element in scalars (numba).

The quantities at a point of :mod:`yarn_env.physics.cable_kernels` (conventions there),
returned as tuples of floats rather than written into work arrays: the compiler must
assume that a work array may be the memory of the kernel's inputs and outputs (``q, v,
out, ke``), so every store into one would force the values read before to be read
again; a tuple stays in registers. The helpers that take or return many values, or
index tuples with their arguments, are inlined into their callers before compilation
(:data:`~yarn_env.physics.kernels.INLINE`: their loops over fixed ranges unroll and
index the tuples with constants); the small ones are compiled once and inlined by LLVM.

Vectors are 3-tuples; the curvature's Jacobian ``J = dk/dy``, its rate and the matrices
in ``y = (a, b)`` built from them come as six columns ``J[m] = dk/dy_m`` (3-tuples);
``P = d2phi/da2`` as three rows.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import INLINE, INNER


# ----------------------------------------------------------- small vectors

@njit(**INNER)
def _gather3(q, base, s):
    """``sum_k s[k] e_k`` (3-tuple) for the element at ``base``, ``s (4,)``."""
    return (s[0] * q[base] + s[1] * q[base + 3] + s[2] * q[base + 6] + s[3] * q[base + 9],
            s[0] * q[base + 1] + s[1] * q[base + 4] + s[2] * q[base + 7]
            + s[3] * q[base + 10],
            s[0] * q[base + 2] + s[1] * q[base + 5] + s[2] * q[base + 8]
            + s[3] * q[base + 11])


@njit(**INNER)
def _dot3(u, w):
    return u[0] * w[0] + u[1] * w[1] + u[2] * w[2]


@njit(**INNER)
def _cross3(u, w):
    return (u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0])


@njit(**INNER)
def _scale3(u, s):
    """``s u`` (3-tuple)."""
    return (s * u[0], s * u[1], s * u[2])


@njit(**INNER)
def _lincomb3(u, s, w, t):
    """``u s + w t`` (3-tuple) for 3-tuples ``u, w`` and scalars ``s, t``."""
    return (u[0] * s + w[0] * t, u[1] * s + w[1] * t, u[2] * s + w[2] * t)


@njit(**INNER)
def _scale_columns(J, s):
    """``s J`` for six columns ``J``."""
    return (_scale3(J[0], s), _scale3(J[1], s), _scale3(J[2], s),
            _scale3(J[3], s), _scale3(J[4], s), _scale3(J[5], s))


@njit(**INNER)
def _add3(u, w):
    return (u[0] + w[0], u[1] + w[1], u[2] + w[2])


@njit(**INNER)
def _add_columns(J, K):
    """``J + K`` for six columns each."""
    return (_add3(J[0], K[0]), _add3(J[1], K[1]), _add3(J[2], K[2]),
            _add3(J[3], K[3]), _add3(J[4], K[4]), _add3(J[5], K[5]))


@njit(**INNER)
def _jt(J, z, t):
    """``t J^T z`` (6-tuple) for the columns ``J`` and ``z`` (3-tuple)."""
    return (t * _dot3(J[0], z), t * _dot3(J[1], z), t * _dot3(J[2], z),
            t * _dot3(J[3], z), t * _dot3(J[4], z), t * _dot3(J[5], z))


# ------------------------------------------------------------ bending point

@njit(**INLINE)
def _bend_geometry(a, b):
    """Curvature at a point from ``a = r'``, ``b = r''`` (3-tuples):
    ``(phi, c, kap, g, P, J)`` with ``phi = |a|^-3``, ``c = a x b``, ``kap = c phi``,
    ``g = dphi/da``, ``P = d2phi/da2`` (rows) and ``J = dk/d(a, b)`` (columns)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    s = _dot3(a, a)
    phi = 1.0 / (s * np.sqrt(s))
    c0, c1, c2 = _cross3(a, b)
    t = -3.0 * phi / s
    u = 15.0 * phi / (s * s)
    g0, g1, g2 = _scale3(a, t)
    u0, u1, u2 = _scale3(a, u)
    P = ((u0 * a0 + t, u0 * a1, u0 * a2),
         (u1 * a0, u1 * a1 + t, u1 * a2),
         (u2 * a0, u2 * a1, u2 * a2 + t))
    # dc/da = -[b]x and c (dphi/da)^T; dc/db = [a]x
    J = ((c0 * g0, -phi * b2 + c1 * g0, phi * b1 + c2 * g0),
         (phi * b2 + c0 * g1, c1 * g1, -phi * b0 + c2 * g1),
         (-phi * b1 + c0 * g2, phi * b0 + c1 * g2, c2 * g2),
         (0.0, phi * a2, -phi * a1),
         (-phi * a2, 0.0, phi * a0),
         (phi * a1, -phi * a0, 0.0))
    return phi, (c0, c1, c2), (c0 * phi, c1 * phi, c2 * phi), (g0, g1, g2), P, J


@njit(**INNER)
def _curvature_rate(J, a_dot, b_dot):
    """``k_dot = J (a_dot, b_dot)`` (3-tuple) for ``(a, b)`` moving at ``(a_dot, b_dot) =
    (r'_dot, r''_dot)``."""
    x0 = _lincomb3(J[0], a_dot[0], J[3], b_dot[0])
    x1 = _lincomb3(J[1], a_dot[1], J[4], b_dot[1])
    x2 = _lincomb3(J[2], a_dot[2], J[5], b_dot[2])
    return (x0[0] + x1[0] + x2[0], x0[1] + x1[1] + x2[1], x0[2] + x1[2] + x2[2])


@njit(**INNER)
def _bend_weight(kap, kd, d2):
    """The damped curvature rate: ``(s, k . k_dot, W k_dot)`` with ``W = (delta^2 I +
    k k^T) / s`` and ``s = |k|^2 + delta^2`` (``d2 = delta^2``, ``kd = k_dot``)."""
    s = _dot3(kap, kap) + d2
    kk = _dot3(kap, kd)
    return s, kk, ((d2 * kd[0] + kap[0] * kk) / s, (d2 * kd[1] + kap[1] * kk) / s,
                   (d2 * kd[2] + kap[2] * kk) / s)


@njit(**INNER)
def _jacobian_rate(a, b, c, phi, g, P, a_dot, b_dot):
    """``dJ/dt`` (columns) of :func:`_bend_geometry`'s ``J`` for ``(a, b)`` moving at
    ``(a_dot, b_dot)``."""
    gad = _dot3(g, a_dot)
    cd = (a_dot[1] * b[2] - a_dot[2] * b[1] + a[1] * b_dot[2] - a[2] * b_dot[1],
          a_dot[2] * b[0] - a_dot[0] * b[2] + a[2] * b_dot[0] - a[0] * b_dot[2],
          a_dot[0] * b[1] - a_dot[1] * b[0] + a[0] * b_dot[1] - a[1] * b_dot[0])
    # d(c g^T)/dt = c_dot g^T + c (P a_dot)^T
    r0 = _lincomb3(cd, g[0], c, _dot3(P[0], a_dot))
    r1 = _lincomb3(cd, g[1], c, _dot3(P[1], a_dot))
    r2 = _lincomb3(cd, g[2], c, _dot3(P[2], a_dot))
    # and d(-[b]x phi)/dt, d([a]x phi)/dt
    return ((r0[0], -phi * b_dot[2] - gad * b[2] + r0[1], phi * b_dot[1] + gad * b[1] + r0[2]),
            (phi * b_dot[2] + gad * b[2] + r1[0], r1[1], -phi * b_dot[0] - gad * b[0] + r1[2]),
            (-phi * b_dot[1] - gad * b[1] + r2[0], phi * b_dot[0] + gad * b[0] + r2[1], r2[2]),
            (0.0, phi * a_dot[2] + gad * a[2], -phi * a_dot[1] - gad * a[1]),
            (-phi * a_dot[2] - gad * a[2], 0.0, phi * a_dot[0] + gad * a[0]),
            (phi * a_dot[1] + gad * a[1], -phi * a_dot[0] - gad * a[0], 0.0))


@njit(**INNER)
def _kv_entry(J, dJ, k, w, jk, djk, jkd, kk, d2, cq, cv):
    """An entry of :func:`_kv_columns` over ``eta / s``."""
    return (cv * (d2 * J + k * jk)
            + cq * (d2 * dJ + k * djk + kk * J + k * jkd - 2.0 * w * jk))


@njit(**INNER)
def _kv_column(Jn, dJn, kap, kd, wk, kk, d2, cq, cv, eta, s):
    """The column of :func:`_kv_columns` from the columns ``Jn``, ``dJn`` of ``J``, ``dJ``."""
    jk = _dot3(Jn, kap)
    djk = _dot3(dJn, kap)
    jkd = _dot3(Jn, kd)
    return (eta * _kv_entry(Jn[0], dJn[0], kap[0], wk[0], jk, djk, jkd, kk, d2, cq, cv) / s,
            eta * _kv_entry(Jn[1], dJn[1], kap[1], wk[1], jk, djk, jkd, kk, d2, cq, cv) / s,
            eta * _kv_entry(Jn[2], dJn[2], kap[2], wk[2], jk, djk, jkd, kk, d2, cq, cv) / s)


@njit(**INLINE)
def _kv_columns(J, dJ, kap, kd, wk, kk, d2, cq, cv, eta, s):
    """``eta (cv W J + cq (W dJ + (dW/dy) k_dot))`` (columns), with ``(s, kk, wk)`` of
    :func:`_bend_weight` and ``dJ`` of :func:`_jacobian_rate`: ``-d(J^T W k_dot)/d(q, v)``
    less the part ``(W k_dot)_i d2k_i/dy2``, the Kelvin-Voigt rows of a Newton matrix."""
    return (_kv_column(J[0], dJ[0], kap, kd, wk, kk, d2, cq, cv, eta, s),
            _kv_column(J[1], dJ[1], kap, kd, wk, kk, d2, cq, cv, eta, s),
            _kv_column(J[2], dJ[2], kap, kd, wk, kk, d2, cq, cv, eta, s),
            _kv_column(J[3], dJ[3], kap, kd, wk, kk, d2, cq, cv, eta, s),
            _kv_column(J[4], dJ[4], kap, kd, wk, kk, d2, cq, cv, eta, s),
            _kv_column(J[5], dJ[5], kap, kd, wk, kk, d2, cq, cv, eta, s))


# ---------------------------------------------------------- point matrices

@njit(**INNER)
def _hessian_terms(a, b, c, z):
    """``(b x z, z x a, z . c, [z]x^T)`` (rows): what ``sum_i z_i d2k_i/dy2`` is made of
    (:func:`_matrix_blocks`)."""
    return (_cross3(b, z), _cross3(z, a), _dot3(z, c),
            ((0.0, z[2], -z[1]), (-z[2], 0.0, z[0]), (z[1], -z[0], 0.0)))


@njit(**INNER)
def _matrix_entries(Ji, Jbi, Kj, Kbj, sk, gi, gj, uai, uaj, ubi, ubj, zcP, phi, zxij, zxji, sh):
    """The entries ``(i, j)`` of the four 3 x 3 blocks ``(aa, ab, ba, bb)`` of
    :func:`_matrix_blocks`, from the columns ``i, 3 + i`` of ``J`` and ``j, 3 + j`` of
    ``K`` and the entries ``i, j`` of the Hessian's vectors (``zcP = z . c P[i][j]``)."""
    return (sk * _dot3(Ji, Kj) + sh * (uai * gj + gi * uaj + zcP),
            sk * _dot3(Ji, Kbj) + sh * (gi * ubj + phi * zxij),
            sk * _dot3(Jbi, Kj) + sh * (gj * ubi + phi * zxji),
            sk * _dot3(Jbi, Kbj))


@njit(**INLINE)
def _matrix_row(J, K, sk, phi, g, P, hz, sh, i):
    """``G[i]``: the entries ``(i, 0..2)`` of :func:`_matrix_blocks`."""
    ua, ub, zc, zx = hz
    return (_matrix_entries(J[i], J[3 + i], K[0], K[3], sk, g[i], g[0], ua[i], ua[0], ub[i],
                            ub[0], zc * P[i][0], phi, zx[i][0], zx[0][i], sh),
            _matrix_entries(J[i], J[3 + i], K[1], K[4], sk, g[i], g[1], ua[i], ua[1], ub[i],
                            ub[1], zc * P[i][1], phi, zx[i][1], zx[1][i], sh),
            _matrix_entries(J[i], J[3 + i], K[2], K[5], sk, g[i], g[2], ua[i], ua[2], ub[i],
                            ub[2], zc * P[i][2], phi, zx[i][2], zx[2][i], sh))


@njit(**INLINE)
def _matrix_blocks(J, K, sk, phi, g, P, hz, sh):
    """``G[i][j]`` (3 x 3 of 4-tuples): the entries ``(i, j)`` of the four 3 x 3 blocks
    ``(aa, ab, ba, bb)`` of the 6 x 6 matrix ``G = sk J^T K + sh sum_i z_i d2k_i/dy2``
    (``J``, ``K``: columns; ``hz`` of :func:`_hessian_terms`; the ``bb`` block of the
    second derivative is zero)."""
    return (_matrix_row(J, K, sk, phi, g, P, hz, sh, 0),
            _matrix_row(J, K, sk, phi, g, P, hz, sh, 1),
            _matrix_row(J, K, sk, phi, g, P, hz, sh, 2))


@njit(**INNER)
def _outer_diag(u, r, n):
    """``u r^T + n I`` (3 rows) for 3-tuples ``u, r``."""
    return ((u[0] * r[0] + n, u[0] * r[1], u[0] * r[2]),
            (u[1] * r[0], u[1] * r[1] + n, u[1] * r[2]),
            (u[2] * r[0], u[2] * r[1], u[2] * r[2] + n))


# -------------------------------------------------- into the element arrays

@njit(**INNER)
def _scatter_axial_force(out, base, sxg, t, a):
    """``out[e_k] -= t sx[k] a`` for the element at ``base``."""
    for k in range(4):
        tk = t * sxg[k]
        j = base + 3 * k
        out[j] -= tk * a[0]
        out[j + 1] -= tk * a[1]
        out[j + 2] -= tk * a[2]


@njit(**INLINE)
def _scatter_bend_force(out, base, sxg, sxxg, f):
    """``out[e_k] -= sx[k] f[:3] + sxx[k] f[3:]`` for ``f`` (6-tuple) in ``(r', r'')``."""
    for k in range(4):
        j = base + 3 * k
        out[j] -= sxg[k] * f[0] + sxxg[k] * f[3]
        out[j + 1] -= sxg[k] * f[1] + sxxg[k] * f[4]
        out[j + 2] -= sxg[k] * f[2] + sxxg[k] * f[5]


@njit(**INLINE)
def _scatter6(G, sxg, sxxg, upper, ke):
    """``ke (12, 12) += sum_{p,q} d_p[k] d_q[m] G_pq`` with ``d = (sx, sxx)`` for the
    blocks of :func:`_matrix_blocks`: a matrix in ``(r', r'')`` mapped to the element's
    coordinates (only the blocks ``k <= m`` if ``upper``: see
    :func:`~yarn_env.physics.cable_kernels._mirror`)."""
    for k in range(4):
        for m in range(k if upper else 0, 4):
            c00 = sxg[k] * sxg[m]
            c01 = sxg[k] * sxxg[m]
            c10 = sxxg[k] * sxg[m]
            c11 = sxxg[k] * sxxg[m]
            for i in range(3):
                for j in range(3):
                    gaa, gab, gba, gbb = G[i][j]
                    ke[3 * k + i, 3 * m + j] += c00 * gaa + c01 * gab + c10 * gba + c11 * gbb


@njit(**INLINE)
def _scatter3(T, sxg, upper, ke):
    """``ke (12, 12) += sx[k] sx[m] T`` (3 rows) in every block ``(k, m)`` (only
    ``k <= m`` if ``upper``)."""
    for k in range(4):
        for m in range(k if upper else 0, 4):
            ckm = sxg[k] * sxg[m]
            for i in range(3):
                for j in range(3):
                    ke[3 * k + i, 3 * m + j] += ckm * T[i][j]
