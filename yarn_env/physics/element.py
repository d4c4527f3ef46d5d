"""The fully parameterized 3D ANCF beam element (Yakoub & Shabana 2001).

An element has two nodes A and B, each carrying the position ``r`` and the
three position-vector gradients ``r_x, r_y, r_z``; its 24 coordinates are

    e = [r_A, r_Ax, r_Ay, r_Az, r_B, r_Bx, r_By, r_Bz]      (8 blocks of 3)

and ``r(x, y, z) = S(x, y, z) e`` with ``S = [S1 I, ..., S8 I]`` (paper eq. 4),
``x in [0, l]`` along the undeformed axis, ``y, z`` across the circular section.
This module holds the constants of the element: shape functions, quadrature
rules, the constant mass matrix and the gravity force in closed form.
Everything that depends on the state lives in compiled kernels
(:mod:`yarn_env.physics.kernels`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_SHAPE = 8          #: shape functions per element
DOF_PER_NODE = 12    #: r, r_x, r_y, r_z
DOF_PER_ELEMENT = 24


def shape_functions(x, y, z, l):
    """Shape functions ``S1..S8`` at local points.

    Parameters
    ----------
    x, y, z : array_like, broadcastable [m]
        Local coordinates, ``x in [0, l]`` along the element, ``y, z`` across.
    l : float
        Undeformed element length [m].

    Returns
    -------
    S : ndarray (..., 8) [-, m]
    """
    x, y, z = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, y, z)))
    xi = x / l
    return np.stack([
        1 - 3 * xi**2 + 2 * xi**3,
        l * (xi - 2 * xi**2 + xi**3),
        y * (1 - xi),
        z * (1 - xi),
        3 * xi**2 - 2 * xi**3,
        l * (-xi**2 + xi**3),
        y * xi,
        z * xi,
    ], axis=-1)


def shape_derivatives(x, y, z, l):
    """Derivatives of the shape functions with respect to ``x, y, z``.

    Returns
    -------
    Sx, Sy, Sz : ndarray (..., 8)
        ``dS/dx [1/m or -]``, ``dS/dy``, ``dS/dz``.
    """
    x, y, z = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, y, z)))
    xi = x / l
    zero = np.zeros_like(xi)
    Sx = np.stack([
        (-6 * xi + 6 * xi**2) / l,
        1 - 4 * xi + 3 * xi**2,
        -y / l,
        -z / l,
        (6 * xi - 6 * xi**2) / l,
        -2 * xi + 3 * xi**2,
        y / l,
        z / l,
    ], axis=-1)
    Sy = np.stack([zero, zero, 1 - xi, zero, zero, zero, xi, zero], axis=-1)
    Sz = np.stack([zero, zero, zero, 1 - xi, zero, zero, zero, xi], axis=-1)
    return Sx, Sy, Sz


def gauss_legendre_01(n: int):
    """Gauss-Legendre rule on ``[0, 1]``: points (n,), weights (n,) summing to 1."""
    p, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (p + 1.0), 0.5 * w


def gauss_lobatto_01(n: int):
    """Gauss-Lobatto rule on ``[0, 1]`` (both ends among the points, ``n >= 2``):
    points (n,), weights (n,) summing to 1; exact for polynomials of degree ``2 n - 3``.

    The interior points are the roots of ``P'_{n-1}``, the weights
    ``2 / (n (n - 1) P_{n-1}(x)^2)`` on ``[-1, 1]`` (``n = 3``: Simpson's rule).
    """
    if n < 2:  # pragma: no cover - internal misuse
        raise ValueError(f"a Gauss-Lobatto rule needs n >= 2 points, got {n}")
    leg = np.polynomial.legendre.Legendre.basis(n - 1)
    p = np.concatenate([[-1.0], np.sort(leg.deriv().roots().real), [1.0]])
    w = 2.0 / (n * (n - 1) * leg(p) ** 2)
    return 0.5 * (p + 1.0), 0.5 * w


def disk_rule(radius: float):
    """Radon's 7-point rule on a disk, exact for polynomials of degree <= 5.

    The Green-Lagrange strain of this element is quadratic in ``(y, z)``, so the
    strain energy density is quartic: the rule integrates it exactly.

    Returns
    -------
    y, z : ndarray (7,) [m]
    w : ndarray (7,) [m^2], summing to the section area ``pi radius^2``.
    """
    area = np.pi * radius**2
    ang = np.arange(6) * np.pi / 3.0
    rho = np.sqrt(2.0 / 3.0) * radius
    y = np.concatenate([[0.0], rho * np.cos(ang)])
    z = np.concatenate([[0.0], rho * np.sin(ang)])
    w = area * np.concatenate([[0.25], np.full(6, 0.125)])
    return y, z, w


@dataclass(frozen=True)
class QuadratureSet:
    """Integration points of one element, shared by all elements of a mesh.

    Attributes
    ----------
    x, y, z : ndarray (n_gp,) [m]
        Local coordinates of the points.
    w : ndarray (n_gp,) [m^3]
        Volume weights (sum to ``A l`` for a full-volume set).
    S : ndarray (n_gp, 8)
        Shape functions at the points.
    sx, sy, sz : ndarray (n_gp, 8)
        Their x, y and z derivatives.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    w: np.ndarray
    S: np.ndarray
    sx: np.ndarray
    sy: np.ndarray
    sz: np.ndarray

    @classmethod
    def build(cls, l: float, radius: float, n_axial: int, section: str,
              axial: str = "gauss") -> "QuadratureSet":
        """Tensor rule: ``n_axial`` points along ``x`` times a section rule.

        ``axial="gauss"`` puts Gauss-Legendre points along the element,
        ``axial="lobatto"`` Gauss-Lobatto points (the two nodes among them).
        ``section="disk"`` uses :func:`disk_rule` (volume integrals);
        ``section="axis"`` uses the single point ``y = z = 0`` with the whole
        section area as weight (integrals on the beam axis).
        """
        if axial == "gauss":
            xa, wa = gauss_legendre_01(n_axial)
        elif axial == "lobatto":
            xa, wa = gauss_lobatto_01(n_axial)
        else:  # pragma: no cover - internal misuse
            raise ValueError(f"axial must be 'gauss' or 'lobatto', got {axial!r}")
        if section == "disk":
            ys, zs, ws = disk_rule(radius)
        elif section == "axis":
            ys, zs, ws = np.zeros(1), np.zeros(1), np.array([np.pi * radius**2])
        else:  # pragma: no cover - internal misuse
            raise ValueError(f"section must be 'disk' or 'axis', got {section!r}")
        x = np.repeat(xa * l, ys.size)
        y = np.tile(ys, xa.size)
        z = np.tile(zs, xa.size)
        w = np.repeat(wa * l, ys.size) * np.tile(ws, xa.size)
        S = shape_functions(x, y, z, l)
        sx, sy, sz = shape_derivatives(x, y, z, l)
        arrays = [np.ascontiguousarray(a) for a in (x, y, z, w, S, sx, sy, sz)]
        return cls(*arrays)


def mass_matrix_8(l: float, linear_density: float, diameter: float) -> np.ndarray:
    """Element mass matrix in the 8x8 shape-function form, closed form.

    ``M_e = kron(m8, I3)`` with ``m8[i, j] = rho * int S_i S_j dV`` and
    ``rho = linear_density / A``. Over the circular section ``int dA = A``,
    ``int y dA = 0`` and ``int y^2 dA = I = pi d^4 / 64``, so the axial shape
    functions give the Hermite consistent mass ``lambda l / 420 [...]`` and the
    gradient functions ``(rho I) l / 6 [[2, 1], [1, 2]]``.

    Parameters
    ----------
    l : float [m]; linear_density : float [kg/m]; diameter : float [m]

    Returns
    -------
    m8 : ndarray (8, 8) [kg, kg m, kg m^2]
    """
    lam = linear_density
    area = np.pi * diameter**2 / 4.0
    rho_i = lam / area * np.pi * diameter**4 / 64.0      # rho * I  [kg m]
    m = np.zeros((8, 8))
    herm = lam * l / 420.0 * np.array([
        [156.0, 22 * l, 54.0, -13 * l],
        [22 * l, 4 * l**2, 13 * l, -3 * l**2],
        [54.0, 13 * l, 156.0, -22 * l],
        [-13 * l, -3 * l**2, -22 * l, 4 * l**2],
    ])
    ia = [0, 1, 4, 5]
    m[np.ix_(ia, ia)] = herm
    grad = rho_i * l / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    for pair in ([2, 6], [3, 7]):
        m[np.ix_(pair, pair)] = grad
    return m


def gravity_shape_integral(l: float, linear_density: float) -> np.ndarray:
    """``rho * int S dV`` for one element, closed form (the section integrals of y, z vanish).

    Returns
    -------
    s : ndarray (8,) [kg, kg m]
        The gravity force of the element is ``kron(s, g)``.
    """
    lam = linear_density
    return lam * np.array([l / 2, l**2 / 12, 0.0, 0.0, l / 2, -l**2 / 12, 0.0, 0.0])
