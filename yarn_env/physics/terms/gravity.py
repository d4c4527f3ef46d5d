"""Gravity: a constant generalized force (paper eq. 19)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from ...scene_fields import _check_keys, _vec3
from ..effects import register_effect
from ..fused import register_slot
from ..kernels import INLINE
from .base import ForceTerm


class LoadData(NamedTuple):
    """The compiled part of a constant load: ``Q (n_dof,)`` [N]."""

    Q: np.ndarray


@njit(**INLINE)
def _force(q, v, n_el, d, out):
    for i in range(out.shape[0]):
        out[i] += d.Q[i]


class GravityTerm(ForceTerm):
    """``Q_g = int rho S^T g dV``, assembled once.

    Parameters
    ----------
    n_el : int; l : float [m]; linear_density : float [kg/m]; g : (3,) [m/s^2]
    element : :class:`~yarn_env.physics.elements.ElementKind`
    """

    name = "gravity"
    is_load = True
    fused_slot = register_slot("gravity", LoadData, _force)

    def __init__(self, n_el: int, l: float, linear_density: float, g, element):
        self.g = np.asarray(g, dtype=float)
        qe = np.kron(element.load_integral(l, linear_density), self.g)
        s = element.node_dof
        Q = np.zeros(element.n_dof(n_el))
        for e in range(n_el):
            Q[s * e: s * e + 2 * s] += qe
        self.Q = Q

    def fused_data(self):
        return LoadData(self.Q)

    def add_force(self, q, v, t, out):
        out += self.Q

    def potential_energy(self, q):
        return -float(self.Q @ q)


@dataclass(frozen=True)
class GravitySpec:
    """Uniform gravity ``g`` (3,) [m/s^2]."""

    g: tuple[float, float, float]

    @classmethod
    def parse(cls, t):
        _check_keys("effects.gravity", t, ("g",))
        return cls(_vec3("effects.gravity", t, "g", default=(0.0, 0.0, -9.81), unit="m/s^2",
                         bound=1000.0))


register_effect("gravity", GravitySpec,
                lambda spec, scene, n_el, l, element: GravityTerm(
                    n_el, l, scene.yarn.linear_density, spec.g, element))
