"""Force terms of the ANCF cable element (:mod:`yarn_env.physics.cable`).

- :class:`CableElasticTerm`: ``U = int [EA/2 eps^2 + EI/2 |k|^2] dx`` with the axial
  Green strain ``eps`` and the curvature vector ``k`` of the centre line; ``EA`` and
  ``EI`` from the yarn's longitudinal modulus ``E_L`` (a fibre bundle bends and
  stretches through its fibres).
- :class:`CableKelvinVoigtTerm`: Kelvin-Voigt damping of both strains, ``eta A eps_dot``
  and ``eta I`` times a rate of curvature. The paper's eq. 28 read on the continuum
  (``"continuum"``) damps the fibre strain ``e11 = eps - y kappa`` over the section,
  which is ``eta A`` on stretching plus ``eta I`` on bending for a thin rod; ``"axial"``
  keeps only the first. The bending rate (``effects.viscosity.bending``): ``"vector"``
  (default) the rate ``k_dot`` of the curvature vector, which also damps a rigid
  rotation of a bent yarn; ``"objective"`` the rate of ``|k|`` (continued through
  ``k = 0``, see :mod:`yarn_env.physics.cable`), which dissipates nothing in a rigid
  motion. Both are the same in a plane.
- The ``"relaxation"`` reading is the element-independent
  :class:`~yarn_env.physics.terms.viscosity.RelaxationTerm` on the cable's centre line.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .. import cable
from .. import cable_kernels as cb
from ..fused import register_fusion, register_slot
from ..kernels import INLINE, _scatter_elements, scatter_elements
from .base import ForceTerm


class CableElasticData(NamedTuple):
    """The compiled part of :class:`CableElasticTerm`: the quadrature's axial and bending
    tables (:class:`~yarn_env.physics.cable.CableQuadrature`), ``EA`` [N], ``EI`` [N m^2],
    the Newton iteration's axial forces ``nm (n_el, pa)`` [N] (NaN where unset: see
    :func:`~yarn_env.physics.cable_kernels.cable_axial_iterate`)."""

    ax: np.ndarray
    bd: np.ndarray
    EA: float
    EI: float
    nm: np.ndarray


@njit(**INLINE)
def _elastic_force(q, v, n_el, d, out):
    cb._cable_elastic_force(q, n_el, d.ax, d.bd, d.EA, d.EI, out)


@njit(**INLINE)
def _elastic_matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    if cq != 0.0:
        cb._cable_elastic_tangents(q, n_el, d.ax, d.bd, d.EA, d.EI, ke_all, d.nm)
        _scatter_elements(ke_all, free_index, ke.shape[0] // 2, cq, ab, off)


@njit(**INLINE)
def _elastic_iterate(q, v, dx, free_index, cq, cv, n_el, d, mode):
    cb._cable_axial_iterate(q, v, dx, free_index, cq, cv, n_el, d.ax[0], d.EA, 0.0, mode, d.nm)


class CableKelvinVoigtData(NamedTuple):
    """The compiled part of :class:`CableKelvinVoigtTerm`: the quadrature's tables,
    ``etaA`` [N s], ``etaI`` [N m^2 s], the curvature scale squared ``delta2`` [1/m^2], the
    Newton iteration's viscous axial forces ``nm (n_el, pa)`` [N] (as
    :class:`CableElasticData`'s)."""

    ax: np.ndarray
    bd: np.ndarray
    etaA: float
    etaI: float
    delta2: float
    nm: np.ndarray


@njit(**INLINE)
def _kv_force(q, v, n_el, d, out):
    cb._viscoelastic_force(q, v, n_el, d.ax, d.bd, 0.0, 0.0, d.etaA, d.etaI, d.delta2, out)


@njit(**INLINE)
def _kv_matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    cb._viscoelastic_tangents(q, v, n_el, d.ax, d.bd, 0.0, 0.0, d.etaA, d.etaI, d.delta2, cq, cv,
                              ke_all, d.nm)
    _scatter_elements(ke_all, free_index, ke.shape[0] // 2, 1.0, ab, off)


@njit(**INLINE)
def _kv_iterate(q, v, dx, free_index, cq, cv, n_el, d, mode):
    cb._cable_axial_iterate(q, v, dx, free_index, cq, cv, n_el, d.ax[0], 0.0, d.etaA, mode,
                            d.nm)


class CableViscoelasticData(NamedTuple):
    """The joint compiled part of a :class:`CableElasticTerm` and a
    :class:`CableKelvinVoigtTerm` (:func:`~yarn_env.physics.cable_kernels._viscoelastic_force`): their
    tables and constants, the Newton iteration's total axial forces ``nm (n_el, pa)`` [N]."""

    ax: np.ndarray
    bd: np.ndarray
    EA: float
    EI: float
    etaA: float
    etaI: float
    delta2: float
    nm: np.ndarray


@njit(**INLINE)
def _ve_force(q, v, n_el, d, out):
    cb._viscoelastic_force(q, v, n_el, d.ax, d.bd, d.EA, d.EI, d.etaA, d.etaI, d.delta2, out)


@njit(**INLINE)
def _ve_matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    cb._viscoelastic_tangents(q, v, n_el, d.ax, d.bd, d.EA, d.EI, d.etaA, d.etaI, d.delta2, cq,
                              cv, ke_all, d.nm)
    _scatter_elements(ke_all, free_index, ke.shape[0] // 2, 1.0, ab, off)


@njit(**INLINE)
def _ve_iterate(q, v, dx, free_index, cq, cv, n_el, d, mode):
    cb._cable_axial_iterate(q, v, dx, free_index, cq, cv, n_el, d.ax[0], d.EA, d.etaA, mode,
                            d.nm)


register_slot("cable_viscoelastic", CableViscoelasticData, _ve_force, _ve_matrix, _ve_iterate)


def _joint_part(elastic, kv) -> CableViscoelasticData:
    """The joint part of a model's cable elastic and Kelvin-Voigt terms (same quadrature)."""
    tables = zip(elastic.quad.ax + elastic.quad.bd, kv.quad.ax + kv.quad.bd)
    if not all(np.array_equal(x, y) for x, y in tables):
        raise ValueError("the cable's elastic and viscous terms use different quadratures")
    return CableViscoelasticData(elastic.quad.ax, elastic.quad.bd, elastic.EA, elastic.EI,
                                 kv.etaA, kv.etaI, kv.delta2,
                                 np.full((elastic.n_el, elastic.quad.axial_points), np.nan))


def _section(diameter):
    """Area [m^2] and second moment [m^4] of the circular section."""
    return np.pi * diameter**2 / 4.0, np.pi * diameter**4 / 64.0


class CableElasticTerm(ForceTerm):
    """Elastic force of the cable element and its exact tangent.

    Parameters
    ----------
    n_el : int; quad : :class:`~yarn_env.physics.cable.CableQuadrature`
    EA : float [N]; EI : float [N m^2]
    """

    name = "elastic"
    fused_slot = register_slot("cable_elastic", CableElasticData, _elastic_force, _elastic_matrix,
                               _elastic_iterate)

    def __init__(self, n_el: int, quad, EA: float, EI: float):
        self.n_el = int(n_el)
        self.quad = quad
        self.EA = float(EA)
        self.EI = float(EI)
        self._ke = np.zeros((self.n_el, 12, 12))
        self._nm = np.full((self.n_el, quad.axial_points), np.nan)

    @classmethod
    def build(cls, scene, n_el: int, l: float, axial_points: int) -> "CableElasticTerm":
        A, I = _section(scene.yarn.diameter)
        E = scene.yarn.E_L
        return cls(n_el, cable.CableQuadrature(l, axial_points), E * A, E * I)

    def fused_data(self):
        return CableElasticData(self.quad.ax, self.quad.bd, self.EA, self.EI, self._nm)

    def add_force(self, q, v, t, out):
        cable.cable_elastic_force(q, self.n_el, self.quad.ax, self.quad.bd, self.EA, self.EI, out)

    def element_tangents(self, q) -> np.ndarray:
        """``-dQ_e/de`` of every element, ``(n_el, 12, 12)``."""
        cable.cable_elastic_tangents(q, self.n_el, self.quad.ax, self.quad.bd, self.EA,
                                     self.EI, self._ke, self._nm)
        return self._ke

    def add_jacobian(self, q, v, t, cq, cv, band):
        if cq == 0.0:
            return
        scatter_elements(self.element_tangents(q), band.free_index, 6, float(cq), band.ab,
                         band.off)

    def potential_energy(self, q):
        return float(cable.cable_elastic_energy(q, self.n_el, self.quad.ax, self.quad.bd,
                                                self.EA, self.EI))


class CableKelvinVoigtTerm(ForceTerm):
    """Kelvin-Voigt damping ``etaA eps_dot`` and ``etaI kappa_dot`` of the cable's strains.

    Parameters
    ----------
    n_el : int; quad : CableQuadrature; etaA : float [N s]; etaI : float [N m^2 s]
    model : str, the scene's viscosity reading
    delta2 : float [1/m^2], the bending term's curvature scale squared
        (:data:`~yarn_env.physics.cable_kernels.VECTOR_FORM` for the vector rate)
    """

    name = "viscosity"
    uses_velocity = True
    fused_slot = register_slot("cable_kv", CableKelvinVoigtData, _kv_force, _kv_matrix,
                               _kv_iterate)

    def __init__(self, n_el: int, quad, etaA: float, etaI: float, model: str, delta2: float):
        self.n_el = int(n_el)
        self.quad = quad
        self.etaA = float(etaA)
        self.etaI = float(etaI)
        self.model = model
        self.delta2 = float(delta2)
        self._ke = np.zeros((self.n_el, 12, 12))
        self._nm = np.full((self.n_el, quad.axial_points), np.nan)

    def fused_data(self):
        return CableKelvinVoigtData(self.quad.ax, self.quad.bd, self.etaA, self.etaI, self.delta2,
                                    self._nm)

    def add_force(self, q, v, t, out):
        cable.cable_kv_force(q, v, self.n_el, self.quad.ax, self.quad.bd, self.etaA, self.etaI,
                             out, self.delta2)

    def add_jacobian(self, q, v, t, cq, cv, band):
        cable.cable_kv_tangents(q, v, self.n_el, self.quad.ax, self.quad.bd, self.etaA,
                                self.etaI, cq, cv, self._ke, self.delta2, self._nm)
        scatter_elements(self._ke, band.free_index, 6, 1.0, band.ab, band.off)

    def dissipation(self, q, v, t):
        Q = np.zeros_like(q)
        self.add_force(q, v, t, Q)
        return -float(Q @ v)


def build_cable_viscosity(spec, scene, n_el: int, l: float, element, axial_points: int,
                          bending: bool = True):
    """The cable's term for a :class:`~yarn_env.scene.ViscositySpec`; ``bending=False``:
    the axial part alone (the rod damps bending in its material frame)."""
    A, I = _section(scene.yarn.diameter)
    if spec.model == "relaxation":
        from .viscosity import RelaxationTerm
        return RelaxationTerm(n_el, element.axis_rule(l, A, axial_points), spec.eta,
                              scene.yarn.E_L)
    quad = cable.CableQuadrature(l, axial_points)
    etaI = spec.eta * I if spec.model == "continuum" and bending else 0.0
    delta2 = (cable.VECTOR_FORM if spec.bending_for("cable") != "objective"
              else cable.curvature_scale(scene.yarn.length) ** 2)
    return CableKelvinVoigtTerm(n_el, quad, spec.eta * A, etaI, spec.model, delta2)


register_fusion("cable_elastic", "cable_kv", _joint_part)
