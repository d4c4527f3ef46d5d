"""Compiled element kernels (numba) on plain arrays.

Conventions shared by every kernel:

- ``q`` is the full coordinate vector ``(n_nodes * 12,)``; element ``e`` owns
  ``q[12 e : 12 e + 24]``, its shape-function block ``k`` (0..7) the three
  entries ``q[12 e + 3 k : 12 e + 3 k + 3]``.
- Integration points come as ``sx, sy, sz (n_gp, 8)`` shape-function
  derivatives and volume weights ``w (n_gp,)`` (see
  :class:`yarn_env.physics.element.QuadratureSet`); the same for every element.
- Forces are *added* into ``out`` as generalized forces on the right-hand side
  of ``M q'' = sum Q``.
- Jacobians are added, times ``scale``, into a LAPACK general band matrix
  ``ab (2 kl + ku + 1, n_free)`` that holds ``A[i, j]`` at ``ab[kl + ku + i - j, j]``,
  restricted to the free coordinates through ``free_index (n_dof,)`` (``-1`` for
  a prescribed coordinate). What is added is ``-dQ/dq`` (a stiffness) or
  ``-dQ/dv`` (a damping matrix), so that ``M + c_v C + c_q K`` is the Newton
  matrix of an implicit step.

The hot loops are written out by hand: no temporary arrays per point.

Compile time: every compiled function costs its own compilation, and numba links
it, with all it calls, into each function that calls it, where LLVM optimizes and
translates the whole again: each level of a call chain re-optimizes the code below
it. The kernels that compiled code calls (a leading underscore) are therefore built
without a Python entry point (:data:`INNER`), and the term classes call thin
wrappers of them (``elastic_force`` for ``_elastic_force``, ...); small
helpers used together are one function, or are inlined (:data:`INLINE`), and so
are the thin compiled wrappers (the terms' fused parts, the fused sums' bodies)
and the helpers with a single caller: their callers link the kernels below them
directly. Numba compiles a function once per tuple of argument types, and a
constant argument has a literal type of its own (``Literal[int](1)``,
``Literal[bool](True)``): compiled code passes constants as ``np.int64(1)`` or
``np.bool_(True)``, so that a kernel has one signature.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..jit import CACHE, INLINE, INNER, OUTER  # noqa: F401 (the package's compile options)


@njit(**INNER)
def _point_stress(q, base, sxg, syg, szg, D, J, gam, sig):
    """The state of the element at ``base`` at a point, into work arrays.

    ``J (3, 3)``: deformation gradient, columns ``r_x, r_y, r_z``;
    ``gam (6,)``: Voigt Green-Lagrange strain ``[e11, e22, e33, 2e12, 2e13, 2e23]``;
    ``sig (6,) = D gam`` [Pa]: second Piola-Kirchhoff stress (``D (6, 6)``).
    """
    for a in range(3):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(8):
            ek = q[base + 3 * k + a]
            s0 += sxg[k] * ek
            s1 += syg[k] * ek
            s2 += szg[k] * ek
        J[a, 0] = s0
        J[a, 1] = s1
        J[a, 2] = s2
    c00 = J[0, 0] * J[0, 0] + J[1, 0] * J[1, 0] + J[2, 0] * J[2, 0]
    c11 = J[0, 1] * J[0, 1] + J[1, 1] * J[1, 1] + J[2, 1] * J[2, 1]
    c22 = J[0, 2] * J[0, 2] + J[1, 2] * J[1, 2] + J[2, 2] * J[2, 2]
    c01 = J[0, 0] * J[0, 1] + J[1, 0] * J[1, 1] + J[2, 0] * J[2, 1]
    c02 = J[0, 0] * J[0, 2] + J[1, 0] * J[1, 2] + J[2, 0] * J[2, 2]
    c12 = J[0, 1] * J[0, 2] + J[1, 1] * J[1, 2] + J[2, 1] * J[2, 2]
    gam[0] = 0.5 * (c00 - 1.0)
    gam[1] = 0.5 * (c11 - 1.0)
    gam[2] = 0.5 * (c22 - 1.0)
    gam[3] = c01
    gam[4] = c02
    gam[5] = c12
    for m in range(6):
        s = 0.0
        for n in range(6):
            s += D[m, n] * gam[n]
        sig[m] = s


@njit(**INNER)
def _voigt_b(J, sxg, syg, szg, B):
    """``B[m, 3k + a] = d gamma_m / d e_{k,a}`` at a point, ``B (6, 24)``."""
    for k in range(8):
        for a in range(3):
            i = 3 * k + a
            B[0, i] = J[a, 0] * sxg[k]
            B[1, i] = J[a, 1] * syg[k]
            B[2, i] = J[a, 2] * szg[k]
            B[3, i] = J[a, 0] * syg[k] + J[a, 1] * sxg[k]
            B[4, i] = J[a, 0] * szg[k] + J[a, 2] * sxg[k]
            B[5, i] = J[a, 1] * szg[k] + J[a, 2] * syg[k]


@njit(**INNER)
def scatter_band(ke, free_index, base, scale, ab, off):
    """Add ``scale * ke (n_e, n_e)`` of the element whose coordinates start at ``base`` into band ``ab``."""
    n = ke.shape[0]
    for i in range(n):
        fi = free_index[base + i]
        if fi < 0:
            continue
        for j in range(n):
            fj = free_index[base + j]
            if fj < 0:
                continue
            ab[off + fi - fj, fj] += scale * ke[i, j]


@njit(**OUTER)
def elastic_energy(q, n_el, sx, sy, sz, w, D):
    """Strain energy ``U = 1/2 int gamma^T D gamma dV`` [J]."""
    J = np.empty((3, 3))
    gam = np.empty(6)
    sig = np.empty(6)
    U = 0.0
    for e in range(n_el):
        base = 12 * e
        for g in range(w.shape[0]):
            _point_stress(q, base, sx[g], sy[g], sz[g], D, J, gam, sig)
            s = 0.0
            for m in range(6):
                s += gam[m] * sig[m]
            U += 0.5 * w[g] * s
    return U


@njit(**INNER)
def _elastic_force(q, n_el, sx, sy, sz, w, D, out):
    """Add the elastic generalized force ``Q_e = -dU/de`` into ``out (n_dof,)`` [N].

    ``D (n_gp, 6, 6)`` is the law at each point (several integration sets,
    e.g. the ECM volume and axis sets, are summed as one list of points).
    """
    J = np.empty((3, 3))
    gam = np.empty(6)
    sig = np.empty(6)
    P = np.empty((3, 3))
    for e in range(n_el):
        base = 12 * e
        for g in range(w.shape[0]):
            sxg = sx[g]
            syg = sy[g]
            szg = sz[g]
            _point_stress(q, base, sxg, syg, szg, D[g], J, gam, sig)
            # first Piola-Kirchhoff P = J S (S symmetric 3x3 from Voigt sig)
            for a in range(3):
                P[a, 0] = J[a, 0] * sig[0] + J[a, 1] * sig[3] + J[a, 2] * sig[4]
                P[a, 1] = J[a, 0] * sig[3] + J[a, 1] * sig[1] + J[a, 2] * sig[5]
                P[a, 2] = J[a, 0] * sig[4] + J[a, 1] * sig[5] + J[a, 2] * sig[2]
            wg = w[g]
            for k in range(8):
                for a in range(3):
                    out[base + 3 * k + a] -= wg * (P[a, 0] * sxg[k] + P[a, 1] * syg[k] + P[a, 2] * szg[k])


@njit(**OUTER)
def elastic_force(q, n_el, sx, sy, sz, w, D, out):
    """:func:`_elastic_force` for Python callers."""
    _elastic_force(q, n_el, sx, sy, sz, w, D, out)


@njit(**OUTER)
def elastic_element_tangents(q, n_el, sx, sy, sz, w, D, ke_all):
    """Exact tangent stiffness ``K_e = d^2 U / de^2`` of every element into ``ke_all (n_el, 24, 24)``."""
    J = np.empty((3, 3))
    gam = np.empty(6)
    sig = np.empty(6)
    B = np.empty((6, 24))
    DB = np.empty((6, 24))
    for e in range(n_el):
        base = 12 * e
        ke = ke_all[e]
        ke[:, :] = 0.0
        for g in range(w.shape[0]):
            sxg = sx[g]
            syg = sy[g]
            szg = sz[g]
            wg = w[g]
            _point_stress(q, base, sxg, syg, szg, D, J, gam, sig)
            _voigt_b(J, sxg, syg, szg, B)
            for m in range(6):
                for i in range(24):
                    s = 0.0
                    for n in range(6):
                        s += D[m, n] * B[n, i]
                    DB[m, i] = s
            # material part B^T D B (symmetric: fill the upper triangle)
            for i in range(24):
                for j in range(i, 24):
                    s = 0.0
                    for m in range(6):
                        s += B[m, i] * DB[m, j]
                    ke[i, j] += wg * s
            # geometric part (s_k . S s_l) I3
            for k in range(8):
                sk0 = sxg[k]
                sk1 = syg[k]
                sk2 = szg[k]
                t0 = sig[0] * sk0 + sig[3] * sk1 + sig[4] * sk2
                t1 = sig[3] * sk0 + sig[1] * sk1 + sig[5] * sk2
                t2 = sig[4] * sk0 + sig[5] * sk1 + sig[2] * sk2
                for l in range(k, 8):
                    gkl = wg * (t0 * sxg[l] + t1 * syg[l] + t2 * szg[l])
                    for a in range(3):
                        ke[3 * k + a, 3 * l + a] += gkl
        for i in range(24):
            for j in range(i + 1, 24):
                ke[j, i] = ke[i, j]


@njit(**INNER)
def copy_into(dst, src):
    """``dst[:] = src`` for arrays of one shape ``(n,)``, element by element (a slice
    assignment compiles numba's shape-mismatch message, seconds of compile time)."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@njit(**INNER)
def _carried_motion(carry, t, q, v, acc):
    """The coordinates of the ends held by bodies at time ``t`` [s] into ``q, v (n_dof,)``
    and their accelerations into ``acc (3 k,)``.

    ``carry = (idx (k,) int, kind (k,) int, ref (k, 3), body (k, 10))``: ``k`` triplets of
    coordinates ``q[idx : idx + 3]``, each a point (``kind`` 1: a node's position) or a
    vector (0: a gradient, the rod's director) that the body carries, their values
    ``ref`` at ``t = 0``, and the body's motion ``(c (3) [m], unit axis a (3), omega
    [rad/s], u (3) [m/s])``: a point ``x(t) = c + u t + R(omega t) (x_0 - c)``, a vector
    ``R(omega t) g_0``, ``R`` the rotation about ``a`` (Rodrigues)."""
    idx, kind, ref, body = carry
    for r in range(idx.shape[0]):
        ax, ay, az, w = body[r, 3], body[r, 4], body[r, 5], body[r, 6]
        dx, dy, dz = ref[r, 0], ref[r, 1], ref[r, 2]
        if kind[r] == 1:
            dx -= body[r, 0]
            dy -= body[r, 1]
            dz -= body[r, 2]
        c, s_ = math.cos(w * t), math.sin(w * t)
        ad = ax * dx + ay * dy + az * dz
        cx, cy, cz = ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx
        rx = dx * c + cx * s_ + ax * ad * (1.0 - c)
        ry = dy * c + cy * s_ + ay * ad * (1.0 - c)
        rz = dz * c + cz * s_ + az * ad * (1.0 - c)
        vx, vy, vz = w * (ay * rz - az * ry), w * (az * rx - ax * rz), w * (ax * ry - ay * rx)
        acc[3 * r] = w * (ay * vz - az * vy)
        acc[3 * r + 1] = w * (az * vx - ax * vz)
        acc[3 * r + 2] = w * (ax * vy - ay * vx)
        j = idx[r]
        if kind[r] == 1:
            q[j] = body[r, 0] + body[r, 7] * t + rx
            q[j + 1] = body[r, 1] + body[r, 8] * t + ry
            q[j + 2] = body[r, 2] + body[r, 9] * t + rz
            vx += body[r, 7]
            vy += body[r, 8]
            vz += body[r, 9]
        else:
            q[j], q[j + 1], q[j + 2] = rx, ry, rz
        v[j], v[j + 1], v[j + 2] = vx, vy, vz


@njit(**OUTER)
def carried_motion(carry, t, q, v, acc):
    """:func:`_carried_motion` for Python callers."""
    _carried_motion(carry, t, q, v, acc)


@njit(**OUTER)
def prescribed_motion(q0, v0, prescribed, drive, drive_acc, drive_target, t, h, until, q, v,
                      carry, carry_acc):
    """The gripper-ramp rule, the one definition for every integrator: the prescribed
    coordinates ``q[prescribed], v[prescribed]`` a time ``h`` [s] after ``t`` [s] from
    ``q0, v0 (n_dof,)``. They move at their velocity; while a ramp runs (``until`` [s], its
    end, after ``t``) the drive's coordinates ``drive (3,)`` also accelerate at ``drive_acc
    (3,)`` [m/s^2], and a step that reaches the ramp's end lands on ``drive_target (3,)``
    [m/s] exactly. A step must not straddle the end of a ramp. The coordinates of the ends
    held by bodies follow their bodies instead (:func:`_carried_motion` at ``t + h``, their
    accelerations into ``carry_acc``). Returns whether a ramp runs (the drive's
    acceleration then enters the equations through the mass coupling)."""
    for j in prescribed:
        q[j] = q0[j] + h * v0[j]
        v[j] = v0[j]
    _carried_motion(carry, t + h, q, v, carry_acc)
    ramping = until > t and drive.shape[0] > 0
    if ramping:
        for i in range(drive.shape[0]):
            j = drive[i]
            q[j] += 0.5 * h * h * drive_acc[i]
            v[j] += h * drive_acc[i]
        if t + h >= until - 1e-12 * max(1.0, abs(until)):
            for i in range(drive.shape[0]):
                v[drive[i]] = drive_target[i]
    return ramping


@njit(**OUTER)
def band_matvec(ab, off, x, out):
    """``out = A x`` for a band matrix ``A`` stored as in LAPACK's ``gbtrf`` layout (kl = ku)."""
    n = x.shape[0]
    half = ab.shape[0] - 1 - off
    for i in range(n):
        out[i] = 0.0
    for j in range(n):
        xj = x[j]
        lo = max(0, j - half)
        hi = min(n, j + half + 1)
        for i in range(lo, hi):
            out[i] += ab[off + i - j, j] * xj


@njit(**OUTER)
def csr_matvec(csr, x, out):
    """``out = A x`` for the nonzeros ``csr = (indptr (n + 1,), indices (nnz,), values (nnz,))``
    of a square ``A`` (:meth:`~yarn_env.linalg.banded.BandMatrix.nonzeros`): each row summed
    over its columns in ascending order, as :func:`band_matvec` sums them, so the two agree
    bit for bit; the mass of a cable has 222 nonzeros in a band of 972 entries at 8 elements."""
    indptr, indices, values = csr
    for i in range(out.shape[0]):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += values[k] * x[indices[k]]
        out[i] = s


# ----------------------------------------------------------------------------
@njit(**INNER)
def _scatter_elements(ke_all, free_index, stride, scale, ab, off):
    """Add ``scale * ke_all[e]`` of every element ``e`` (coordinates from ``stride * e``)."""
    for e in range(ke_all.shape[0]):
        scatter_band(ke_all[e], free_index, stride * e, scale, ab, off)


@njit(**OUTER)
def scatter_elements(ke_all, free_index, stride, scale, ab, off):
    """:func:`_scatter_elements` for Python callers."""
    _scatter_elements(ke_all, free_index, stride, scale, ab, off)


# longitudinal fibre kernels: forces that act through e11 = (|r_x|^2 - 1) / 2
# ----------------------------------------------------------------------------
# They take the shape derivatives ``sx (n_gp, n_k)`` of any element kind
# (:mod:`yarn_env.physics.elements`): ``n_k = 8`` for the beam, 4 for the cable.
# Element ``e`` starts at ``3 n_k / 2 * e`` (its first node's coordinates).

@njit(**INNER)
def _rx(q, base, sxg, out):
    """``out (3,) = r_x`` at a point of shape derivatives ``sxg (n_k,)`` of the element at ``base``."""
    for a in range(3):
        s = 0.0
        for k in range(sxg.shape[0]):
            s += sxg[k] * q[base + 3 * k + a]
        out[a] = s


@njit(**OUTER)
def fibre_strain(q, n_el, sx, out):
    """Axial Green-Lagrange strain ``e11`` at every point into ``out (n_el * n_gp,)``."""
    J1 = np.empty(3)
    ng = sx.shape[0]
    nk = sx.shape[1]
    stride = 3 * nk // 2
    for e in range(n_el):
        for g in range(ng):
            _rx(q, stride * e, sx[g], J1)
            out[e * ng + g] = 0.5 * (J1[0] * J1[0] + J1[1] * J1[1] + J1[2] * J1[2] - 1.0)


@njit(**INNER)
def _fibre_force(q, v, n_el, sx, w, k_mod, b, eta, out):
    """Add the force of a fibre stress ``sigma`` at every point: ``Q_k -= w sigma J1 s1k``.

    ``sigma = k_mod e11 + b[point]`` (``k_mod`` [Pa], ``b (n_el * n_gp,)`` [Pa]; ``eta``
    unused), or with ``b`` None the Kelvin-Voigt stress ``eta de11/dt`` (``eta`` [Pa s];
    ``k_mod`` unused). Which one is fixed when the kernel is compiled.
    """
    J1 = np.empty(3)
    V1 = np.empty(3)
    ng = sx.shape[0]
    nk = sx.shape[1]
    stride = 3 * nk // 2
    for e in range(n_el):
        base = stride * e
        for g in range(ng):
            sxg = sx[g]
            _rx(q, base, sxg, J1)
            if b is None:
                _rx(v, base, sxg, V1)
                sig = eta * (J1[0] * V1[0] + J1[1] * V1[1] + J1[2] * V1[2]) * w[g]
            else:
                e11 = 0.5 * (J1[0] * J1[0] + J1[1] * J1[1] + J1[2] * J1[2] - 1.0)
                sig = (k_mod * e11 + b[e * ng + g]) * w[g]
            for k in range(nk):
                c = sig * sxg[k]
                for a in range(3):
                    out[base + 3 * k + a] -= c * J1[a]


@njit(**INNER)
def _fibre_tangent(q, v, n_el, sx, w, k_mod, b, eta, cq, cv, free_index, ab, off, ke):
    """Add ``cq K + cv C`` of :func:`_fibre_force` (same arguments) into band ``ab``.

    Elastic: ``K_kl = w s1k s1l (k_mod J1 J1^T + sigma I)``, ``C = 0``. Kelvin-Voigt:
    ``C_kl = w eta s1k s1l J1 J1^T`` and ``K_kl = w eta s1k s1l (J1 V1^T + e11_dot I)``;
    the weight ``s1k s1l`` is symmetric in ``k, l``, so block ``(l, k)`` equals block
    ``(k, l)`` (not its transpose) and only ``k <= l`` is summed.
    """
    J1 = np.empty(3)
    V1 = np.empty(3)
    A = np.empty(9)
    ng = sx.shape[0]
    nk = sx.shape[1]
    stride = 3 * nk // 2
    for e in range(n_el):
        base = stride * e
        ke[:, :] = 0.0
        for g in range(ng):
            sxg = sx[g]
            _rx(q, base, sxg, J1)
            if b is None:
                _rx(v, base, sxg, V1)
                rate = J1[0] * V1[0] + J1[1] * V1[1] + J1[2] * V1[2]
                for a in range(3):
                    for bb in range(3):
                        A[3 * a + bb] = cv * J1[a] * J1[bb] + cq * J1[a] * V1[bb]
                    A[4 * a] += cq * rate
                weg = w[g] * eta
                for k in range(nk):
                    ck = weg * sxg[k]
                    for l in range(k, nk):
                        c = ck * sxg[l]
                        for a in range(3):
                            for bb in range(3):
                                ke[3 * k + a, 3 * l + bb] += c * A[3 * a + bb]
            else:
                e11 = 0.5 * (J1[0] * J1[0] + J1[1] * J1[1] + J1[2] * J1[2] - 1.0)
                sig = k_mod * e11 + b[e * ng + g]
                for k in range(nk):
                    for l in range(nk):
                        c = cq * w[g] * sxg[k] * sxg[l]
                        for a in range(3):
                            for bb in range(3):
                                ke[3 * k + a, 3 * l + bb] += c * k_mod * J1[a] * J1[bb]
                            ke[3 * k + a, 3 * l + a] += c * sig
        if b is None:
            for k in range(nk):
                for l in range(k + 1, nk):
                    for a in range(3):
                        for bb in range(3):
                            ke[3 * l + a, 3 * k + bb] = ke[3 * k + a, 3 * l + bb]
        scatter_band(ke, free_index, base, 1.0, ab, off)


@njit(**OUTER)
def kv_force(q, v, n_el, sx, w, eta, out):
    """Kelvin-Voigt fibre force, stress ``eta de11/dt`` (:func:`_fibre_force`), for Python callers."""
    _fibre_force(q, v, n_el, sx, w, 0.0, None, eta, out)


@njit(**OUTER)
def kv_jacobian(q, v, n_el, sx, w, eta, cq, cv, free_index, ab, off, ke):
    """:func:`kv_force`'s ``cq K + cv C`` (:func:`_fibre_tangent`), for Python callers."""
    _fibre_tangent(q, v, n_el, sx, w, 0.0, None, eta, cq, cv, free_index, ab, off, ke)


@njit(**OUTER)
def fibre_force(q, n_el, sx, w, k_mod, b, out):
    """Fibre stress ``k_mod e11 + b[point]`` (:func:`_fibre_force`), for Python callers."""
    _fibre_force(q, q, n_el, sx, w, k_mod, b, 0.0, out)


@njit(**OUTER)
def fibre_tangent(q, n_el, sx, w, k_mod, b, cq, free_index, ab, off, ke):
    """:func:`fibre_force`'s ``cq K`` (:func:`_fibre_tangent`), for Python callers."""
    _fibre_tangent(q, q, n_el, sx, w, k_mod, b, 0.0, cq, 0.0, free_index, ab, off, ke)


@njit(**OUTER)
def band_equilibrate(ab, off, half, s, out):
    """``out = diag(s) A diag(s)`` with ``s = 1 / sqrt(|A_ii|)``, in LAPACK band layout
    (the fill-in rows zeroed). Returns False (``out`` undefined) if a diagonal
    entry is zero or not finite."""
    n = ab.shape[1]
    for j in range(n):
        d = abs(ab[off, j])
        if not (d > 0.0 and d < np.inf):
            return False
        s[j] = 1.0 / np.sqrt(d)
    for r in range(off - half):
        for j in range(n):
            out[r, j] = 0.0
    for j in range(n):
        lo = max(0, j - half)
        hi = min(n, j + half + 1)
        for r in range(off - half, off + half + 1):
            out[r, j] = 0.0
        sj = s[j]
        for i in range(lo, hi):
            out[off + i - j, j] = ab[off + i - j, j] * s[i] * sj
    return True


@njit(**OUTER)
def state_extremes(q, v, node_dof):
    """``(finite, max node speed [m/s], max |gradient component| [-])`` of a state
    with ``node_dof`` coordinates per node (position first)."""
    finite = True
    vmax = 0.0
    gmax = 0.0
    n = q.shape[0] // node_dof
    for i in range(n):
        for c in range(node_dof):
            qi = q[node_dof * i + c]
            vi = v[node_dof * i + c]
            if not (np.isfinite(qi) and np.isfinite(vi)):
                finite = False
            if c < 3:
                a = abs(vi)
                if a > vmax:
                    vmax = a
            else:
                a = abs(qi)
                if a > gmax:
                    gmax = a
    for i in range(n * node_dof, q.shape[0]):     # a rest of extra coordinates
        if not (np.isfinite(q[i]) and np.isfinite(v[i])):
            finite = False
        a = abs(q[i])
        if a > gmax:
            gmax = a
    return finite, vmax, gmax
