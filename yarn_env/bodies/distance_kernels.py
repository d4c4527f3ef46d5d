"""Signed distance from a point to a rigid primitive, with its outward normal (numba).

The bodies of a scene are packed into one array ``P (m, N_COL)`` of primitives
(:mod:`yarn_env.bodies.geometry`), one row each, all lengths [m]:

=========  ==========  ==================  ===========  ==============  =============
columns    capsule     cylinder            plane        box             triangle
=========  ==========  ==================  ===========  ==============  =============
0          type code :data:`CAPSULE`, :data:`CYLINDER`, :data:`PLANE`, :data:`BOX`,
           :data:`TRIANGLE`
1          body index (rows of one body are consecutive)
2:5        start a     centre c            point p      centre c        vertex 0
5:8        b - a       unit axis           unit normal  unit x edge     vertex 1
8:11       unit axis   -                   -            unit y edge     vertex 2
11:14      -           -                   -            unit z edge     -
14         radius      radius              -            half x          -
15         -           half length         -            half y          -
16         -           -                   -            half z          -
17:20      bounding sphere centre (every shape; a plane's is its point)
20         bounding sphere radius (``inf`` for a plane)
21         the size a point may travel in one step near it (:data:`C_TRAVEL`)
22         friction coefficient [-]
23         spin about the axis [rad/s] (capsule, cylinder; 0 otherwise)
24:27      the body's velocity [m/s] (every shape; the positions above are at time 0)
=========  ==========  ==================  ===========  ==============  =============

A body that moves (``velocity``) is placed at time ``t`` by :func:`_place_bodies`, which
writes its rows' positions (and its bounding sphere) from the rows at time 0.

:func:`signed_distance` returns ``(phi, n, kappa, side)``: the signed distance ``phi``
(negative inside the solid; a triangle is a shell: its distance is never negative), the
unit outward normal ``n`` at the closest surface point, and the normal's rate
``dn/dx = kappa (I - n n^T - side a a^T)`` with ``a`` the axis (``side`` 1 on a round
side, 0 elsewhere): exact on faces, round sides and sphere ends, the sphere's value at
edges and corners.
"""
from __future__ import annotations

import math

from numba import njit

from ..jit import INNER, OUTER

CAPSULE, CYLINDER, PLANE, BOX, TRIANGLE = 0, 1, 2, 3, 4
N_COL = 27
C_BOUND = 17
C_BOUND_R = 20
C_TRAVEL = 21
C_MU = 22
C_SPIN = 23
C_VEL = 24
_TINY = 1e-300


@njit(**INNER)
def _radial(P, i, dx, dy, dz, ax, ay, az):
    """``(rho, unit radial (3,))`` of ``d`` off the unit axis ``a``; a fallback normal of the
    axis where ``d`` lies on it."""
    h = dx * ax + dy * ay + dz * az
    rx, ry, rz = dx - h * ax, dy - h * ay, dz - h * az
    rho = math.sqrt(rx * rx + ry * ry + rz * rz)
    if rho > 1e-14:
        return rho, rx / rho, ry / rho, rz / rho
    # on the axis: any normal of it
    if abs(ax) < 0.9:
        nx, ny, nz = 0.0, az, -ay
    else:
        nx, ny, nz = -az, 0.0, ax
    s = math.sqrt(nx * nx + ny * ny + nz * nz)
    return 0.0, nx / s, ny / s, nz / s


@njit(**INNER)
def signed_distance(P, i, x, y, z):
    """``(phi [m], nx, ny, nz, kappa [1/m], side)`` of point ``(x, y, z)`` and primitive ``i``
    of ``P`` (see the module docstring)."""
    kind = int(P[i, 0])
    px, py, pz = P[i, 2], P[i, 3], P[i, 4]
    if kind == CAPSULE:
        ux, uy, uz = P[i, 5], P[i, 6], P[i, 7]
        ax, ay, az = P[i, 8], P[i, 9], P[i, 10]
        uu = ux * ux + uy * uy + uz * uz
        dx, dy, dz = x - px, y - py, z - pz
        t = (dx * ux + dy * uy + dz * uz) / uu if uu > 0.0 else 0.0
        side = 1
        if t <= 0.0:
            t = 0.0
            side = 0
        elif t >= 1.0:
            t = 1.0
            side = 0
        dx, dy, dz = dx - t * ux, dy - t * uy, dz - t * uz
        rho = math.sqrt(dx * dx + dy * dy + dz * dz)
        if rho > 1e-14:
            nx, ny, nz = dx / rho, dy / rho, dz / rho
        else:
            rho, nx, ny, nz = _radial(P, i, 0.0, 0.0, 0.0, ax, ay, az)
        kappa = 1.0 / rho if rho > 1e-14 else 0.0
        return rho - P[i, 14], nx, ny, nz, kappa, side
    if kind == CYLINDER:
        ax, ay, az = P[i, 5], P[i, 6], P[i, 7]
        dx, dy, dz = x - px, y - py, z - pz
        h = dx * ax + dy * ay + dz * az
        rho, rx, ry, rz = _radial(P, i, dx, dy, dz, ax, ay, az)
        dr = rho - P[i, 14]
        dh = abs(h) - P[i, 15]
        sg = 1.0 if h >= 0.0 else -1.0
        if dr > 0.0 and dh > 0.0:      # beyond the rim: the circle's edge
            phi = math.sqrt(dr * dr + dh * dh)
            nx = (dr * rx + dh * sg * ax) / phi
            ny = (dr * ry + dh * sg * ay) / phi
            nz = (dr * rz + dh * sg * az) / phi
            return phi, nx, ny, nz, 1.0 / phi, 0
        if dr >= dh:                   # the round side is nearest (or the only one outside)
            kappa = 1.0 / rho if rho > 1e-14 else 0.0
            return dr, rx, ry, rz, kappa, 1
        return dh, sg * ax, sg * ay, sg * az, 0.0, 0
    if kind == PLANE:
        nx, ny, nz = P[i, 5], P[i, 6], P[i, 7]
        return (x - px) * nx + (y - py) * ny + (z - pz) * nz, nx, ny, nz, 0.0, 0
    if kind == BOX:
        dx, dy, dz = x - px, y - py, z - pz
        out2 = 0.0
        inside = -1e300
        best = 0
        ox = oy = oz = 0.0
        n_out = 0
        for k in range(3):
            ex, ey, ez = P[i, 5 + 3 * k], P[i, 6 + 3 * k], P[i, 7 + 3 * k]
            lk = dx * ex + dy * ey + dz * ez
            qk = abs(lk) - P[i, 14 + k]
            sg = 1.0 if lk >= 0.0 else -1.0
            if qk > 0.0:
                out2 += qk * qk
                ox += qk * sg * ex
                oy += qk * sg * ey
                oz += qk * sg * ez
                n_out += 1
            if qk > inside:
                inside = qk
                best = k
        if n_out > 0:
            phi = math.sqrt(out2)
            kappa = 1.0 / phi if n_out > 1 else 0.0
            return phi, ox / phi, oy / phi, oz / phi, kappa, 0
        ex, ey, ez = P[i, 5 + 3 * best], P[i, 6 + 3 * best], P[i, 7 + 3 * best]
        sg = 1.0 if dx * ex + dy * ey + dz * ez >= 0.0 else -1.0
        return inside, sg * ex, sg * ey, sg * ez, 0.0, 0
    # a triangle, as a shell (Ericson, Real-Time Collision Detection, sec. 5.1.5)
    bx, by, bz = P[i, 5], P[i, 6], P[i, 7]
    cx, cy, cz = P[i, 8], P[i, 9], P[i, 10]
    abx, aby, abz = bx - px, by - py, bz - pz
    acx, acy, acz = cx - px, cy - py, cz - pz
    apx, apy, apz = x - px, y - py, z - pz
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    face = False
    if d1 <= 0.0 and d2 <= 0.0:
        qx, qy, qz = px, py, pz
    else:
        bpx, bpy, bpz = x - bx, y - by, z - bz
        d3 = abx * bpx + aby * bpy + abz * bpz
        d4 = acx * bpx + acy * bpy + acz * bpz
        cpx, cpy, cpz = x - cx, y - cy, z - cz
        d5 = abx * cpx + aby * cpy + abz * cpz
        d6 = acx * cpx + acy * cpy + acz * cpz
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            qx, qy, qz = bx, by, bz
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            s = d1 / (d1 - d3)
            qx, qy, qz = px + s * abx, py + s * aby, pz + s * abz
        elif d6 >= 0.0 and d5 <= d6:
            qx, qy, qz = cx, cy, cz
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            s = d2 / (d2 - d6)
            qx, qy, qz = px + s * acx, py + s * acy, pz + s * acz
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            qx, qy, qz = bx + s * (cx - bx), by + s * (cy - by), bz + s * (cz - bz)
        else:
            den = 1.0 / (va + vb + vc)
            sv, sw = vb * den, vc * den
            qx = px + abx * sv + acx * sw
            qy = py + aby * sv + acy * sw
            qz = pz + abz * sv + acz * sw
            face = True
    dx, dy, dz = x - qx, y - qy, z - qz
    phi = math.sqrt(dx * dx + dy * dy + dz * dz)
    if phi > 1e-14:
        nx, ny, nz = dx / phi, dy / phi, dz / phi
    else:   # on the triangle: its face normal
        nx = aby * acz - abz * acy
        ny = abz * acx - abx * acz
        nz = abx * acy - aby * acx
        s = math.sqrt(nx * nx + ny * ny + nz * nz) + _TINY
        nx, ny, nz = nx / s, ny / s, nz / s
    kappa = 0.0 if face or phi <= 1e-14 else 1.0 / phi
    return phi, nx, ny, nz, kappa, 0


@njit(**INNER)
def surface_velocity(P, i, x, y, z):
    """Velocity [m/s] of primitive ``i``'s surface at ``(x, y, z)``: the body's velocity
    ``u``, plus ``w a x (x - c)`` for a spinning capsule or cylinder."""
    ux, uy, uz = P[i, C_VEL], P[i, C_VEL + 1], P[i, C_VEL + 2]
    w = P[i, C_SPIN]
    if w == 0.0:
        return ux, uy, uz
    if int(P[i, 0]) == CAPSULE:
        ax, ay, az = P[i, 8], P[i, 9], P[i, 10]
    else:
        ax, ay, az = P[i, 5], P[i, 6], P[i, 7]
    dx, dy, dz = x - P[i, 2], y - P[i, 3], z - P[i, 4]
    return (ux + w * (ay * dz - az * dy), uy + w * (az * dx - ax * dz),
            uz + w * (ax * dy - ay * dx))


@njit(**INNER)
def _place_bodies(P0, B0, t, P, B):
    """Write into ``P (m, N_COL)`` and ``B (n_bodies, 6)`` the rows and bounding spheres of
    ``P0, B0`` (at time 0) with every moving body translated to time ``t`` [s]: its
    positions (a triangle's three vertices) moved by ``u t``; directions, sizes and the
    rows of bodies at rest are those of ``P0``."""
    for i in range(P0.shape[0]):
        ux, uy, uz = P0[i, C_VEL], P0[i, C_VEL + 1], P0[i, C_VEL + 2]
        if ux == 0.0 and uy == 0.0 and uz == 0.0:
            continue
        dx, dy, dz = ux * t, uy * t, uz * t
        cols = 3 if int(P0[i, 0]) == TRIANGLE else 1
        for k in range(cols):
            c = 2 + 3 * k
            P[i, c] = P0[i, c] + dx
            P[i, c + 1] = P0[i, c + 1] + dy
            P[i, c + 2] = P0[i, c + 2] + dz
        P[i, C_BOUND] = P0[i, C_BOUND] + dx
        P[i, C_BOUND + 1] = P0[i, C_BOUND + 1] + dy
        P[i, C_BOUND + 2] = P0[i, C_BOUND + 2] + dz
    for b in range(B0.shape[0]):
        first, stop = int(B0[b, 4]), int(B0[b, 5])
        if stop > first:
            for k in range(3):
                B[b, k] = B0[b, k] + P0[first, C_VEL + k] * t


@njit(**OUTER)
def place_bodies(P0, B0, t, P, B):
    """:func:`_place_bodies` for Python callers and compiled ones alike."""
    _place_bodies(P0, B0, t, P, B)
