"""The ANCF rod element: the cable's centre line with a material frame.

The cable element (:mod:`yarn_env.physics.cable`) carries only the centre line
``[r, r_x]`` per node. A line without a material frame cannot damp bending
objectively in 3D: Kelvin-Voigt damping must act on the rate of the curvature seen
in the yarn's material frame, ``k_dot - w x k`` (``w`` the frame's angular velocity),
and the frame's turn about the tangent is not a function of the centre line. Damping
``k_dot`` brakes every rigid rotation of a bent yarn; damping the rate of ``|k|``
leaves the turn of the bending plane undamped (the cable's ``"vector"`` and
``"objective"`` rates).

The rod adds one director ``m`` (3,) per node, appended after the centre-line
coordinates (node ``n``'s at ``q[6 N + 3 n : 6 N + 3 n + 3]``, ``N`` nodes), so that
every centre-line kernel of the cable serves the rod unchanged:

- the material frame of a node is ``(t, d, t x d)`` with ``t = r_x / |r_x|`` and ``d`` the
  director's part normal to ``t``, normalized;
- torsion: each element's twist ``Theta`` (the angle between the directors of its
  nodes after the discrete parallel transport of discrete elastic rods) with the
  energy ``G_LT J / (2 l) Theta^2``, ``J = pi d^4 / 32``; the paper's element has the
  same torsional stiffness, through its shear strains;
- the director's rotary inertia ``rho J`` (``rho J = lambda d^2 / 8`` from the measured
  linear density ``lambda``), linear interpolation between the nodes;
- a penalty that keeps the director a unit vector normal to the yarn, with the rate
  :data:`PENALTY_RATE` (its stiffness over the director's inertia);
- the damping of bending in the material frame
  (:class:`~yarn_env.physics.terms.rod.RodBendingDampingTerm`).

Twist is not damped: the paper's eq. 28 damps the fibre strain ``e11``, which torsion
leaves unchanged to first order (it shears the section), and the paper's element, the
reference, has no damping of its shear strains either.
"""
from __future__ import annotations

import numpy as np

#: the director penalty's stiffness over the director's rotary inertia [1/s^2]: a
#: constraint mode at 3e4 rad/s, above the element's torsional and axial modes at the
#: environment's mesh (1-2e4 rad/s at 8 elements), below the explicit-step range of
#: nothing (the integrators are implicit); its forces on the centre line are the
#: director's inertia, 1e-7 of the bending forces
PENALTY_RATE = 3.0e4 ** 2
#: coordinates of a node's director
DIRECTOR_DOF = 3
#: the director's length [-]: a direction, so its length is free; it sets the director's
#: share of the Newton corrections, which are measured in coordinate units
#: (``solver.newton_tol``, ``max_correction``): a turn of the frame by ``x`` rad is a
#: correction of ``DIRECTOR_LENGTH x``
DIRECTOR_LENGTH = 0.1


def rotary_inertia(linear_density: float, diameter: float) -> float:
    """``rho J = lambda d^2 / 8`` [kg m] per unit length (a full circular section)."""
    return linear_density * diameter**2 / 8.0


def director_mass(l: float, linear_density: float, diameter: float) -> np.ndarray:
    """Consistent mass of an element's two directors (of length :data:`DIRECTOR_LENGTH`),
    linear interpolation, ``(2, 2)`` [kg m^2 per director length squared]; the element's is
    ``kron(m2, I3)``: the section's spin kinetic energy ``rho J |d_dot|^2 / 2``."""
    return (rotary_inertia(linear_density, diameter) / DIRECTOR_LENGTH**2 * l / 6.0
            * np.array([[2.0, 1.0], [1.0, 2.0]]))


def torsional_stiffness(scene) -> float:
    """``G_LT J`` [N m^2] of the scene's yarn (``J = pi d^4 / 32``)."""
    d = scene.yarn.diameter
    return scene.yarn.material().G_LT * np.pi * d**4 / 32.0


def penalty_stiffness(scene) -> float:
    """The director penalty's stiffness per unit length [N] (see :data:`PENALTY_RATE`)."""
    return PENALTY_RATE * rotary_inertia(scene.yarn.linear_density, scene.yarn.diameter)
