"""Compiled per-state bounds of :mod:`yarn_env.runtime.validity`: one call for all the states of an advance."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics.kernels import OUTER


@njit(**OUTER, nogil=True)
def frame_bounds(q, n_nodes, s, l, rx_prev, limit, peak, k_el, turn):
    """Chord stretch and gradient turn of the states ``q (n, n_dof)``; returns the index of
    the first state whose stretch is beyond ``limit`` [-] (``n``: none).

    Parameters
    ----------
    q : (n, n_dof) accepted states; node ``i`` is ``q[:, s i: s (i + 1)]`` (``s`` the
        centre-line coordinates per node), its position coordinates 0-2 and its axial
        gradient ``r_x`` coordinates 3-5
    l : float [m] element length
    rx_prev : (n_nodes, 3) ``r_x`` of the state before the first (not read when empty)
    limit : float [-] the stretch of the returned index
    peak : (n,) out: the largest chord stretch ``|r_{i+1} - r_i| / l - 1`` [-] of each state
    k_el : (n,) int64 out: its element
    turn : (n,) out: ``max_i |r_x,i - r_x,i(previous state)|`` [rad] (0 without ``rx_prev``)
    """
    n = q.shape[0]
    have_prev = rx_prev.shape[0] == n_nodes
    first = n
    for f in range(n):
        best, where = -np.inf, 0
        for e in range(n_nodes - 1):
            a, b = s * e, s * (e + 1)
            dx = q[f, b] - q[f, a]
            dy = q[f, b + 1] - q[f, a + 1]
            dz = q[f, b + 2] - q[f, a + 2]
            stretch = math.sqrt(dx * dx + dy * dy + dz * dz) / l - 1.0
            if stretch > best:
                best, where = stretch, e
        peak[f], k_el[f] = best, where
        if first == n and best > limit:
            first = f
        t = 0.0
        if f > 0 or have_prev:
            for i in range(n_nodes):
                c = s * i + 3
                d2 = 0.0
                for j in range(3):
                    prev = q[f - 1, c + j] if f > 0 else rx_prev[i, j]
                    d = q[f, c + j] - prev
                    d2 += d * d
                t = max(t, math.sqrt(d2))
        turn[f] = t
    return first
