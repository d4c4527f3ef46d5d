"""The gradient-deficient ANCF cable element (Gerstmayr & Shabana 2006).

A cable node carries the position ``r`` and the slope ``r_x`` (6 coordinates);
element ``e`` owns ``q[6 e : 6 e + 12] = [r_i, r_x_i, r_j, r_x_j]`` (blocks
``e_0..e_3`` of 3) and its centre line is ``r(x) = sum_k N_k(x) e_k`` with the
Hermite cubics of ``xi = x / l``::

    N0 = 1 - 3 xi^2 + 2 xi^3      N1 = l (xi - 2 xi^2 + xi^3)
    N2 = 3 xi^2 - 2 xi^3          N3 = l (-xi^2 + xi^3)

Strains: the axial Green strain ``eps = (r'.r' - 1) / 2`` and the curvature
vector ``k = r' x r'' / |r'|^3`` (its length is Gerstmayr & Shabana's
curvature; the vector is smooth at zero curvature). Elastic energy::

    U = sum_e int_0^l [EA/2 eps^2 + EI/2 |k|^2] dx          [J]

This module holds the element's constants (shape functions, closed-form mass
matrix and gravity load, quadrature tables) and exports its compiled kernels
(numba, in :mod:`yarn_env.physics.cable_kernels`): the elastic force, its
exact tangent and energy, Kelvin-Voigt damping of ``eps`` and ``k`` with its
exact Jacobians, and the axial strain.

Membrane locking and the axial quadrature
------------------------------------------
With a cubic centre line, ``r'.r'`` is a quartic along the element and cannot
stay 1 when the element bends: integrated exactly, the axial energy stiffens
bending in large deflection (membrane locking). Integrating the axial term
with fewer Gauss points than the bending term is the known remedy. Measured
on the heavy elastica of Case 1 (``scenes/paper_drop.toml``: ``q L^3 / EI =
54.5``, clamped horizontally; inextensible elastica tip (0.0742, -0.2920) m),
tip error [mm] by elements (rows) and axial Gauss points (columns), 2 bending
points (``tests/physics/test_cable.py::test_membrane_locking_table`` recomputes it)::

    elements |      2       3       4       5
    ---------+--------------------------------
           2 | 42.928  44.298  82.948 112.469
           4 |  1.441  19.284  22.025  27.792
           8 |  0.203   3.211   2.836   3.322
          16 |  0.019   0.494   0.506   0.511
          32 |  0.005   0.040   0.049   0.049

(The reference is the shooting solution of the elastica, 0.07415, -0.29198 m; at 32
elements what is left, 5 um, is about the stretch ``q L^2 / (2 EA)`` that the
inextensible elastica leaves out.) Clamped 30 deg down, and for the Case 2 yarn
(``scenes/paper_piecing.toml``, ``q L^3 / EI = 46``), 2 points give 0.06-0.20 mm
at 8 elements where 3-5 points give 1.4-3.5 mm. Three or more points lock;
five integrate ``eps^2`` (degree 8) exactly and lock the most. The default is
therefore 2 axial points (:data:`DEFAULT_AXIAL_POINTS`).

The bending integral takes 2 Gauss points as well (:data:`DEFAULT_BENDING_POINTS`):
``r''`` is linear along the element, so 2 points integrate the small-deflection bending
energy exactly, and in large deflection they sample the curvature where the 2 axial
points sample the stretch. With 3 bending points (the column for 2 axial points above):
2 / 4 / 8 / 16 / 32 elements 15.2 / 5.49 / 0.637 / 0.039 / 0.005 mm; at 8 elements
0.20 mm with 2 against 0.64 mm with 3 (Case 2 yarn 0.18 against 0.51 mm), for two thirds
of the bending work in every residual and Newton matrix.

What 2 points cost: ``eps`` is seen at two points only, and one deformation
leaves it zero at both in every element: all nodal slopes stretched along a
straight cable, the positions fixed (the axial displacement's derivative is
then the Legendre quadratic through the two Gauss points). A straight cable
with no prescribed slope therefore has one zero-energy mode besides the 5
rigid ones (``test_zero_energy_modes_of_the_free_straight_cable``); a clamp,
or any prescribed slope, removes it, and bending couples it once the cable
is curved. With 3 or more points there is none.

Kelvin-Voigt damping of bending
-------------------------------
The elastic law's bending strain is the scalar curvature ``kappa = |k|``, and the
Kelvin-Voigt term damps its rate, ``kappa_dot = k . k_dot / |k|``: dissipation
``etaI int kappa_dot^2 dx``. That is objective: a rigid motion turns ``k`` without
changing its length (under a spin ``w``, ``k_dot = w x k`` and ``k . k_dot = 0``); the
axial part is objective as well. Damping the vector rate ``k_dot`` instead dissipates
``etaI int |w x k|^2 dx`` in a rigid spin: the Case 1 yarn hanging as a clamped
cantilever (16 elements, ``eta = 3.7e8`` Pa s), spinning about the vertical, would
lose its kinetic energy at 867 1/s.

``kappa_dot`` has no limit at ``k = 0`` (a straight cable, the inflection points of a
planar one): as ``k`` grows out of zero it is ``|k_dot|``, but smoothing ``kappa`` to
``sqrt(|k|^2 + delta^2)`` would damp nothing where ``|k| < delta``; measured on Case 1
(``scenes/paper_drop.toml``, free end at 0.6 s), that moves the end by about 40 mm per
1/m of ``delta`` (1.1 mm at 8 elements with ``delta = 1e-3 / l``). The damped rate is
therefore ``k_dot . W k_dot`` with ``W = (delta^2 I + k k^T) / (|k|^2 + delta^2)``::

    k_dot . W k_dot = kappa_dot^2 + delta^2 / (|k|^2 + delta^2) |k_dot_perp|^2

(``k_dot_perp`` the part of ``k_dot`` normal to ``k``): the rate of ``|k|`` in full,
and the rotation of ``k`` only where ``|k|`` is below about ``delta``, where a rigid
spin rotates it by no more than ``|w| delta``. Out of straight it is the full
``|k_dot|^2``; in a fixed plane (``k_dot`` along ``k``) it is ``|k_dot|^2`` exactly, so
a planar motion is damped as by the vector form, whatever ``delta`` (Case 1 at 8 and 32
elements: every node within 3e-16 m of the vector form). A rigid spin dissipates ``etaI
delta^2 |w x k|^2 / (|k|^2 + delta^2)``, a fraction ``(delta / |k|)^2`` of the vector
form's. ``delta = CURVATURE_SMOOTHING / L`` with ``L`` the yarn's length (0.25 1/m, a
4 m radius, for the 0.32 m paper yarns): a property of the yarn, the same on every
mesh, so that refining the mesh does not change the law. A smaller ``delta`` makes
``W`` turn faster near ``k = 0`` and Newton slower where a 3D motion passes there
(Case 2 at 32 / 64 / 128 elements: 16 / 42 / 157 rejected steps with 0.025 1/m,
0 / 0 / 4 with 0.25 1/m). Case 1 is planar and does not depend on ``delta``; Case 2
(``scenes/paper_piecing.toml``) whips, and the objective law changes it by 25 cm
against the vector form, which had damped the rotation of the bent yarn. The force and its exact tangents are smooth in ``q`` and ``v``
(``tests/physics/test_cable.py``: objectivity, the power, the vector form in a plane, bending
out of straight, finite differences bent and nearly straight).
"""
from __future__ import annotations

import numpy as np

from .cable_kernels import (CURVATURE_SMOOTHING, VECTOR_FORM, curvature_scale, cable_axial_strain, cable_elastic_energy,
                            cable_elastic_force, cable_elastic_tangents, cable_kv_force,
                            cable_kv_tangents)

__all__ = ["NODE_DOF", "ELEMENT_DOF", "DEFAULT_AXIAL_POINTS", "DEFAULT_BENDING_POINTS",
           "CURVATURE_SMOOTHING", "VECTOR_FORM", "curvature_scale",
           "shape_functions", "shape_derivatives", "mass_matrix_4", "gravity_force",
           "CableQuadrature", "cable_elastic_force", "cable_elastic_tangents",
           "cable_elastic_energy", "cable_kv_force", "cable_kv_tangents", "cable_axial_strain"]

NODE_DOF = 6          #: r, r_x
ELEMENT_DOF = 12      #: two nodes
#: Gauss points of the axial term (chosen by the locking measurement above)
DEFAULT_AXIAL_POINTS = 2
#: Gauss points of the bending term (see "Membrane locking and the axial quadrature")
DEFAULT_BENDING_POINTS = 2


# ---------------------------------------------------------------- constants

def shape_functions(x, l):
    """Hermite shape functions ``N0..N3`` at points along the element.

    Parameters
    ----------
    x : array_like (p,) [m]
        Positions along the undeformed element, ``0 <= x <= l``.
    l : float
        Undeformed element length [m].

    Returns
    -------
    N : ndarray (p, 4) [-, m, -, m]
    """
    xi = np.atleast_1d(np.asarray(x, dtype=float)) / l
    x2, x3 = xi * xi, xi * xi * xi
    return np.stack([1 - 3 * x2 + 2 * x3, l * (xi - 2 * x2 + x3),
                     3 * x2 - 2 * x3, l * (x3 - x2)], axis=1)


def shape_derivatives(x, l):
    """First and second derivatives of the shape functions in ``x``.

    Parameters
    ----------
    x : array_like (p,) [m]
        Positions along the undeformed element.
    l : float
        Undeformed element length [m].

    Returns
    -------
    sx : ndarray (p, 4) ``dN/dx`` [1/m, -, 1/m, -]
    sxx : ndarray (p, 4) ``d2N/dx2`` [1/m^2, 1/m, 1/m^2, 1/m]
    """
    xi = np.atleast_1d(np.asarray(x, dtype=float)) / l
    x2 = xi * xi
    sx = np.stack([(-6 * xi + 6 * x2) / l, 1 - 4 * xi + 3 * x2,
                   (6 * xi - 6 * x2) / l, 3 * x2 - 2 * xi], axis=1)
    sxx = np.stack([(-6 + 12 * xi) / l**2, (-4 + 6 * xi) / l,
                    (6 - 12 * xi) / l**2, (6 * xi - 2) / l], axis=1)
    return sx, sxx


def mass_matrix_4(l, linear_density):
    """Consistent mass ``int rho_l N^T N dx`` in closed form.

    Parameters
    ----------
    l : float
        Element length [m].
    linear_density : float
        Mass per length ``rho_l`` [kg/m].

    Returns
    -------
    m4 : ndarray (4, 4) [kg, kg m, kg m^2]
        The element's 12 x 12 mass matrix is ``np.kron(m4, np.eye(3))``.
    """
    return linear_density * l / 420.0 * np.array([
        [156.0, 22.0 * l, 54.0, -13.0 * l],
        [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
        [54.0, 13.0 * l, 156.0, -22.0 * l],
        [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l]])


def load_integral(l, linear_density):
    """``int rho_l N_k dx`` of one element in closed form, ``(4,)`` [kg, kg m]:
    a uniform field ``g`` loads the element with ``kron(s, g)``."""
    return linear_density * np.array([l / 2.0, l * l / 12.0, l / 2.0, -l * l / 12.0])


def gravity_force(l, linear_density, g):
    """Element load ``int rho_l N_k g dx`` of a uniform field, in closed form.

    Parameters
    ----------
    l : float
        Element length [m].
    linear_density : float
        Mass per length [kg/m].
    g : array_like (3,) [m/s^2]
        Acceleration of gravity.

    Returns
    -------
    f : ndarray (12,) [N, N m]  in the order ``[r_i, r_x_i, r_j, r_x_j]``.
    """
    return np.kron(load_integral(l, linear_density), np.asarray(g, dtype=float))


class CableQuadrature:
    """Gauss-Legendre tables of the axial and the bending term of one element.

    Parameters
    ----------
    l : float
        Element length [m], > 0.
    axial_points, bending_points : int
        Gauss points of the axial and the bending integral, 1..10.

    Attributes
    ----------
    ax : tuple ``(sx (pa, 4), w (pa,))``
        ``dN/dx`` at the axial points and their weights [m] (``sum w = l``).
    bd : tuple ``(sx (pb, 4), sxx (pb, 4), w (pb,))``
        ``dN/dx``, ``d2N/dx2`` at the bending points and their weights [m].
    """

    def __init__(self, l, axial_points=DEFAULT_AXIAL_POINTS,
                 bending_points=DEFAULT_BENDING_POINTS):
        if not (np.isfinite(l) and l > 0):
            raise ValueError(f"l = {l!r}: the element length must be a finite number > 0 [m]")
        for name, p in (("axial_points", axial_points), ("bending_points", bending_points)):
            if not (isinstance(p, (int, np.integer)) and 1 <= p <= 10):
                raise ValueError(f"{name} = {p!r}: must be an integer from 1 to 10")
        self.l = float(l)
        self.axial_points = int(axial_points)
        self.bending_points = int(bending_points)
        xa, wa = self._gauss(self.axial_points)
        xb, wb = self._gauss(self.bending_points)
        self.ax = (np.ascontiguousarray(shape_derivatives(xa, self.l)[0]), wa)
        sxb, sxxb = shape_derivatives(xb, self.l)
        self.bd = (np.ascontiguousarray(sxb), np.ascontiguousarray(sxxb), wb)

    def _gauss(self, p):
        t, w = np.polynomial.legendre.leggauss(p)
        return 0.5 * self.l * (t + 1.0), 0.5 * self.l * w

    def __repr__(self):
        return (f"CableQuadrature(l={self.l!r}, axial_points={self.axial_points}, "
                f"bending_points={self.bending_points})")
