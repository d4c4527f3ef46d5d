"""Elastic generalized force of the ANCF element and its exact tangent."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .. import kernels
from ..element import QuadratureSet
from ..fused import register_slot
from ..invariant_kernels import (ElasticInvariants, _invariant_tangents, invariant_assemble,
                                 invariant_tangents)
from ..kernels import INLINE
from .base import ForceTerm


#: Gauss-Lobatto points of the transverse shear in ``"tied"``: the two nodes and the midpoint
TIED_SHEAR_POINTS = 3
#: Gauss points of the fibre strain in ``"tied"`` when the scene does not say: exact for its
#: energy (``e11`` is quartic along the element); 3 loosen the centre line in a whip
TIED_FIBRE_POINTS = 5


class ElasticData(NamedTuple):
    """The compiled part of :class:`ElasticTerm`: the invariants' points and laws
    (:class:`~yarn_env.physics.invariant_kernels.ElasticInvariants`)."""

    sx: np.ndarray
    sy: np.ndarray
    sz: np.ndarray
    w: np.ndarray
    D: np.ndarray
    C2: np.ndarray


@njit(**INLINE)
def _force(q, v, n_el, d, out):
    kernels._elastic_force(q, n_el, d.sx, d.sy, d.sz, d.w, d.D, out)


@njit(**INLINE)
def _matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    if cq != 0.0:
        _invariant_tangents(q, n_el, d.C2, d.sx, d.sy, d.sz, d.w, d.D, ke_all)
        kernels._scatter_elements(ke_all, free_index, ke.shape[0] // 2, cq, ab, off)


class ElasticTerm(ForceTerm):
    """``Q_e = -dU/de`` with ``U = 1/2 int gamma^T D gamma dV`` (paper eqs. 12-14).

    The energy is a sum over integration sets ``(points, D)``:

    - ``"continuum"``: the full law ``D`` over the whole volume;
    - ``"ecm"``: ``D0`` (no Poisson coupling) over the volume plus ``Dv`` (the
      Poisson coupling) on the beam axis only, which removes Poisson locking;
    - ``"nodal"``: the ECM law with the section's own strains
      (``e22``, ``e33``, ``2 e23``) and the Poisson coupling on the axis at the
      two nodes; the strains along the yarn (``e11``, ``2 e12``, ``2 e13``)
      over the volume at ``axial_points`` Gauss points as in ``"ecm"``. The
      linearly interpolated section vectors ``r_y, r_z`` keep their length and
      angle only at the nodes: inside an element that rotates by ``phi`` they
      shorten by about ``phi^2 / 8``, so a section strain sampled between the
      nodes resists the bending (curvature-thickness locking); sampled at the
      nodes it does not;
    - ``"lobatto"``: as ``"nodal"``, with the strains along the yarn at
      ``axial_points`` Gauss-Lobatto points (nodes and midpoint for 3): the
      transverse shear sampled at the nodes as well, which also frees the
      element of its shear locking, at the price of a looser centre line
      (docs/model.md, "Locking");
    - ``"tied"`` (the default, :data:`yarn_env.scene.DEFAULT_FORMULATION`): as
      ``"nodal"``, with the transverse shear and
      torsion (``2 e12``, ``2 e13``) over the volume at the 3 Gauss-Lobatto points
      (the nodes and the midpoint: tying points, where the section vectors are the
      element's own coordinates) and the fibre strain ``e11`` over the volume at
      ``axial_points`` Gauss points (:data:`TIED_FIBRE_POINTS` by default, exact):
      it frees the element of the shear locking that ``"nodal"`` leaves and keeps
      its centre line as tight as ``"nodal"`` (docs/model.md, "Locking").

    The force and the energy are summed point by point; the tangent from the
    element invariants of all sets together (:mod:`yarn_env.physics.invariant_kernels`:
    the same integrals at a third of the work).

    Parameters
    ----------
    n_el : int
    sets : sequence of (QuadratureSet, D (6, 6) [Pa])
    """

    name = "elastic"
    fused_slot = register_slot("elastic", ElasticData, _force, _matrix)

    def __init__(self, n_el: int, sets):
        self.n_el = int(n_el)
        # a set whose law is identically zero (the ECM Poisson part at nu = 0) costs nothing
        self.sets = tuple((qs, np.ascontiguousarray(D, dtype=float)) for qs, D in sets if np.any(D))
        self._ke = np.zeros((self.n_el, 24, 24))
        self.invariants = ElasticInvariants(self.sets)

    @classmethod
    def build(cls, n_el, l, radius, material, formulation, axial_points) -> "ElasticTerm":
        if formulation in ("tied", "nodal", "lobatto"):
            nodes = QuadratureSet.build(l, radius, 2, "axis", axial="lobatto")
            if formulation == "tied":
                Df, Dt, Ds = material.tied_split()
                line = QuadratureSet.build(l, radius, axial_points, "disk")
                ties = QuadratureSet.build(l, radius, TIED_SHEAR_POINTS, "disk", axial="lobatto")
                return cls(n_el, [(line, Df), (ties, Dt), (nodes, Ds)])
            Dx, Ds = material.section_split()
            rule = "lobatto" if formulation == "lobatto" else "gauss"
            line = QuadratureSet.build(l, radius, axial_points, "disk", axial=rule)
            return cls(n_el, [(line, Dx), (nodes, Ds)])
        disk = QuadratureSet.build(l, radius, axial_points, "disk")
        if formulation == "continuum":
            return cls(n_el, [(disk, material.stiffness())])
        D0, Dv = material.ecm_split()
        axis = QuadratureSet.build(l, radius, axial_points, "axis")
        return cls(n_el, [(disk, D0), (axis, Dv)])

    def fused_data(self):
        inv = self.invariants
        return ElasticData(inv.sx, inv.sy, inv.sz, inv.w, inv.D, inv.C2)

    def add_force(self, q, v, t, out):
        inv = self.invariants
        kernels.elastic_force(q, self.n_el, inv.sx, inv.sy, inv.sz, inv.w, inv.D, out)

    def add_jacobian(self, q, v, t, cq, cv, band):
        if cq == 0.0:
            return
        inv = self.invariants
        invariant_assemble(q, self.n_el, inv.C2, inv.sx, inv.sy, inv.sz, inv.w, inv.D,
                           band.free_index, cq, band.ab, band.off, self._ke)

    def element_tangents(self, q) -> np.ndarray:
        """Tangent stiffness of every element, ``(n_el, 24, 24)`` [N/m ...] (for tests)."""
        inv = self.invariants
        out = np.zeros((self.n_el, 24, 24))
        invariant_tangents(q, self.n_el, inv.C2, inv.sx, inv.sy, inv.sz, inv.w, inv.D, out)
        return out

    def pointwise_tangents(self, q) -> np.ndarray:
        """The tangents summed point by point (reference for tests), ``(n_el, 24, 24)``."""
        total = np.zeros((self.n_el, 24, 24))
        for qs, D in self.sets:
            kernels.elastic_element_tangents(q, self.n_el, qs.sx, qs.sy, qs.sz, qs.w, D, self._ke)
            total += self._ke
        return total

    def potential_energy(self, q):
        return sum(kernels.elastic_energy(q, self.n_el, qs.sx, qs.sy, qs.sz, qs.w, D)
                   for qs, D in self.sets)
