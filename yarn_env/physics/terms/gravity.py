"""Gravity: a constant generalized force (paper eq. 19)."""
from __future__ import annotations

import numpy as np

from ..element import gravity_shape_integral
from .base import ForceTerm


class GravityTerm(ForceTerm):
    """``Q_g = int rho S^T g dV``, assembled once.

    Parameters
    ----------
    n_el : int; l : float [m]; linear_density : float [kg/m]; g : (3,) [m/s^2]
    """

    name = "gravity"
    is_load = True

    def __init__(self, n_el: int, l: float, linear_density: float, g):
        self.g = np.asarray(g, dtype=float)
        s8 = gravity_shape_integral(l, linear_density)
        qe = np.kron(s8, self.g)
        Q = np.zeros(12 * (n_el + 1))
        for e in range(n_el):
            Q[12 * e: 12 * e + 24] += qe
        self.Q = Q

    def add_force(self, q, v, t, out):
        out += self.Q

    def potential_energy(self, q):
        return -float(self.Q @ q)
