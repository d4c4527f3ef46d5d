"""Gravity: a constant generalized force (paper eq. 19)."""
from __future__ import annotations

import numpy as np

from .base import ForceTerm


class GravityTerm(ForceTerm):
    """``Q_g = int rho S^T g dV``, assembled once.

    Parameters
    ----------
    n_el : int; l : float [m]; linear_density : float [kg/m]; g : (3,) [m/s^2]
    element : :class:`~yarn_env.physics.elements.ElementKind`
    """

    name = "gravity"
    is_load = True
    fused_slot = "gravity"

    def __init__(self, n_el: int, l: float, linear_density: float, g, element):
        self.g = np.asarray(g, dtype=float)
        qe = np.kron(element.load_integral(l, linear_density), self.g)
        s = element.node_dof
        Q = np.zeros(s * (n_el + 1))
        for e in range(n_el):
            Q[s * e: s * e + 2 * s] += qe
        self.Q = Q

    def fused_data(self):
        return self.Q

    def add_force(self, q, v, t, out):
        out += self.Q

    def potential_energy(self, q):
        return -float(self.Q @ q)
