"""The element kinds a scene can ask for (``model.element``), one registry entry each.

An element kind declares what the generic parts of the simulator need: how many
coordinates a node carries, the centre-line shape functions (for gravity, drag, the
centre-line viscosity and relaxation kernels, contact sampling and plots), the
consistent mass, the straight reference configuration, which coordinates an end
holds, and the builders of its own elastic and viscosity terms. Everything else
(ends, gravity, drag, relaxation, the integrators, statics, the environment) is
written once for every kind.

========  ==========  ==================================================================
name      node coords  element
========  ==========  ==================================================================
beam      12           the paper's fully parameterized element (Yakoub-Shabana):
                       ``[r, r_x, r_y, r_z]``, continuum strain over the section
cable     6            the gradient-deficient ANCF cable (Gerstmayr & Shabana 2006):
                       ``[r, r_x]``, axial strain and curvature of the centre line
rod       6 + 3        the cable's centre line with a material director ``m`` per node
                       (appended after the centre line): torsion, and bending damped
                       in the material frame (:mod:`yarn_env.physics.rod`)
========  ==========  ==================================================================

Coordinates: ``node_dof`` per node, node-major, then ``extra_dof`` per node for the
kinds that carry more than the centre line (the rod's directors), from
``node_dof * n_nodes`` on; the centre-line kernels see the first part only.

Adding a kind: one module with its constants and kernels, its term classes, and
one :class:`ElementKind` subclass registered in :data:`ELEMENTS`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AxisRule:
    """Gauss points on the centre line of one element (shared by all elements).

    Attributes
    ----------
    sx : (n_gp, n_k) x-derivatives of the centre-line shape functions [1/m, -]
    w : (n_gp,) weights times the section area [m^3] (``sum w = A l``)
    """

    sx: np.ndarray
    w: np.ndarray


class ElementKind:
    """What the generic simulator asks of an element kind (see the module docstring).

    Attributes
    ----------
    name : str
    node_dof : int, coordinates per node (position first)
    n_shape : int, centre-line shape functions per element (3-vectors); an element
        owns ``2 node_dof = 3 n_shape`` coordinates
    """

    name = ""
    node_dof = 0
    n_shape = 0
    #: coordinates per node after the centre-line part (0: none)
    extra_dof = 0

    def n_dof(self, n_el: int) -> int:
        """Coordinates of a mesh of ``n_el`` elements."""
        return (self.node_dof + self.extra_dof) * (n_el + 1)

    def reference_extras(self, frame: np.ndarray) -> np.ndarray:
        """A node's extra coordinates ``(extra_dof,)`` on the straight yarn of ``frame``."""
        return np.zeros(0)

    def extra_mass(self, l: float, linear_density: float, diameter: float) -> np.ndarray:
        """Consistent mass of an element's extra coordinates in shape form ``(2, 2)``
        (``kron(m, I_{extra_dof})``); only for kinds with ``extra_dof``."""
        raise NotImplementedError

    def extra_terms(self, scene, n_el: int, l: float) -> list:
        """Terms of the element's own beyond its elastic term (the rod's twist)."""
        return []

    def reference_gradients(self, frame: np.ndarray) -> np.ndarray:
        """The non-position coordinates of a node of the straight yarn, ``(node_dof - 3,)``;
        ``frame (3, 3)`` holds the columns ``[t, n1, n2]``."""
        raise NotImplementedError

    def centre_shape(self, x, l: float) -> np.ndarray:
        """Centre-line shape functions ``(p, n_shape)`` at ``x (p,)`` [m] of an element of length ``l``."""
        raise NotImplementedError

    def centre_slope(self, x, l: float) -> np.ndarray:
        """Their x-derivatives ``(p, n_shape)`` [1/m, -]."""
        raise NotImplementedError

    def mass(self, l: float, linear_density: float, diameter: float) -> np.ndarray:
        """Consistent mass in shape-function form ``(n_shape, n_shape)``; the element's is
        ``kron(m, I3)``."""
        raise NotImplementedError

    def load_integral(self, l: float, linear_density: float) -> np.ndarray:
        """``int rho_l N_k dx`` ``(n_shape,)`` [kg, kg m]: a uniform field ``g`` loads the
        element with ``kron(s, g)``."""
        raise NotImplementedError

    def elastic_term(self, scene, n_el: int, l: float):
        """The elastic :class:`~yarn_env.physics.terms.base.ForceTerm` of ``scene``'s yarn."""
        raise NotImplementedError

    def viscosity_term(self, spec, scene, n_el: int, l: float):
        """The viscosity term of a :class:`~yarn_env.scene.ViscositySpec` for this element."""
        raise NotImplementedError

    def default_axial_points(self) -> int:
        """Gauss points per element along the axis when the scene does not say."""
        return 3

    def axial_points(self, scene) -> int:
        n = scene.model.axial_points
        return self.default_axial_points() if n is None else n

    def axis_rule(self, l: float, area: float, n_points: int) -> AxisRule:
        """Gauss points on the centre line with area weights (centre-line strain terms)."""
        t, w = np.polynomial.legendre.leggauss(n_points)
        x = 0.5 * l * (t + 1.0)
        return AxisRule(np.ascontiguousarray(self.centre_slope(x, l)),
                        np.ascontiguousarray(0.5 * l * w * area))


class BeamElement(ElementKind):
    """The paper's 24-coordinate element (:mod:`yarn_env.physics.element`)."""

    name = "beam"
    node_dof = 12
    n_shape = 8

    def reference_gradients(self, frame):
        return frame.T.reshape(-1)                      # r_x, r_y, r_z

    def centre_shape(self, x, l):
        from .element import shape_functions
        return shape_functions(x, 0.0, 0.0, l)

    def centre_slope(self, x, l):
        from .element import shape_derivatives
        return shape_derivatives(x, 0.0, 0.0, l)[0]

    def mass(self, l, linear_density, diameter):
        from .element import mass_matrix_8
        return mass_matrix_8(l, linear_density, diameter)

    def load_integral(self, l, linear_density):
        from .element import gravity_shape_integral
        return gravity_shape_integral(l, linear_density)

    def elastic_term(self, scene, n_el, l):
        from .terms.elastic import TIED_FIBRE_POINTS, ElasticTerm
        y = scene.yarn
        form = scene.model.formulation
        points = scene.model.axial_points
        if points is None:      # "tied" integrates its fibre strain exactly
            points = TIED_FIBRE_POINTS if form == "tied" else self.default_axial_points()
        return ElasticTerm.build(n_el, l, y.diameter / 2, y.material(), form, points)

    def viscosity_term(self, spec, scene, n_el, l):
        from .terms.viscosity import build_viscosity
        return build_viscosity(spec, scene, n_el, l, self.axial_points(scene))

    def axis_rule(self, l, area, n_points):
        from .element import QuadratureSet
        qs = QuadratureSet.build(l, np.sqrt(area / np.pi), n_points, "axis")
        return AxisRule(qs.sx, qs.w)


class CableElement(ElementKind):
    """The gradient-deficient ANCF cable element (:mod:`yarn_env.physics.cable`)."""

    name = "cable"
    node_dof = 6
    n_shape = 4

    def reference_gradients(self, frame):
        return frame[:, 0].copy()                       # r_x

    def centre_shape(self, x, l):
        from .cable import shape_functions
        return shape_functions(x, l)

    def centre_slope(self, x, l):
        from .cable import shape_derivatives
        return shape_derivatives(x, l)[0]

    def mass(self, l, linear_density, diameter):
        from .cable import mass_matrix_4
        return mass_matrix_4(l, linear_density)

    def load_integral(self, l, linear_density):
        from .cable import load_integral
        return load_integral(l, linear_density)

    def default_axial_points(self):
        from .cable import DEFAULT_AXIAL_POINTS
        return DEFAULT_AXIAL_POINTS

    def elastic_term(self, scene, n_el, l):
        from .terms.cable import CableElasticTerm
        return CableElasticTerm.build(scene, n_el, l, self.axial_points(scene))

    def viscosity_term(self, spec, scene, n_el, l):
        from .terms.cable import build_cable_viscosity
        return build_cable_viscosity(spec, scene, n_el, l, self, self.axial_points(scene))


class RodElement(CableElement):
    """The cable's centre line with a material director per node (:mod:`yarn_env.physics.rod`)."""

    name = "rod"
    extra_dof = 3

    def reference_extras(self, frame):
        from .rod import DIRECTOR_LENGTH
        return DIRECTOR_LENGTH * frame[:, 1]            # the director: along n1

    def extra_mass(self, l, linear_density, diameter):
        from .rod import director_mass
        return director_mass(l, linear_density, diameter)

    def extra_terms(self, scene, n_el, l):
        from .rod import DIRECTOR_LENGTH, penalty_stiffness, torsional_stiffness
        from .terms.rod import RodFrameTerm
        return [RodFrameTerm(n_el, 6 * (n_el + 1), l, torsional_stiffness(scene),
                             penalty_stiffness(scene), length=DIRECTOR_LENGTH)]

    def viscosity_term(self, spec, scene, n_el, l):
        from .terms.cable import build_cable_viscosity
        from .terms.rod import RodBendingDampingTerm
        axial = build_cable_viscosity(spec, scene, n_el, l, self, self.axial_points(scene),
                                      bending=False)
        if spec.model != "continuum":
            return axial
        from .cable import DEFAULT_BENDING_POINTS
        I = np.pi * scene.yarn.diameter**4 / 64.0
        return (axial, RodBendingDampingTerm(n_el, 6 * (n_el + 1), l, spec.eta * I,
                                             DEFAULT_BENDING_POINTS))


#: the element kinds by scene name (``model.element``)
ELEMENTS: dict[str, ElementKind] = {k.name: k for k in (BeamElement(), CableElement(),
                                                        RodElement())}


def element_of(scene) -> ElementKind:
    """The element kind of ``scene`` (``scene.model.element``)."""
    return ELEMENTS[scene.model.element]
