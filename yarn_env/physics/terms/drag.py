"""Air drag on the yarn's centre line: the paper's model and a cross-flow model.

At a centre-line point (``y = z = 0``) of the element let ``a = r_x`` be the
deformed tangent (not unit: ``|a| = ds/dx`` turns reference length ``dx``
into deformed length ``ds``) and ``u = r_dot - wind`` the velocity relative
to the air. The force per unit *reference* length ``g(a, u)`` [N/m] is

``"paper"`` (eqs. 20-23 of Li et al. 2019, as read here)
    ``dQ_r = 1/2 C_r rho_air d cos(beta) |v| v`` against the velocity, with
    ``d cos(beta) ds`` the area the yarn shows to the flow. The paper's ``n``
    is read as the unit normal *in the plane of the tangent and the
    velocity*: the Frenet normal of eq. 21 is undefined on a straight yarn,
    and for motion along the binormal it would give no drag at all. Then
    ``|u| cos(beta) = |u_n|`` (the normal part of ``u``) and
    ``|a| |u_n| = |a x u|``, so

        g = -1/2 C_r rho_air d |a x u| u,

    of magnitude ``1/2 C_r rho d |u_n| |u|`` per deformed length, along ``-u``;
    zero for motion along the yarn's own axis.

``"crossflow"``
    normal drag of a circular cylinder with a Reynolds-dependent coefficient
    plus tangential skin friction (as line-dynamics codes such as MoorDyn
    write it)::

        u_n = u - (u . a) a / |a|^2,   u_t = u - u_n,   Re = |u_n| d / nu_air
        C_n(Re) = 1 + 10 Re^(-2/3)      (White, Viscous Fluid Flow, 3rd ed.
                                         2006, eq. 3-225, 1 <= Re <= 2e5)
        g = |a| [ -1/2 rho d C_n |u_n| u_n - 1/2 rho (pi d) C_t |u_t| u_t ].

    Below ``Re = 1`` the coefficient is held at its ``Re = 1`` value,
    ``C_n = 11`` (the fit is not meant for creeping flow; there the force is
    tiny anyway). Above ``Re = 2e5`` the fit is used as it is (the drag
    crisis is not modelled). ``C_n`` is continuous at ``Re = 1``; its slope
    is not, so the Jacobian jumps there.

Regularization: every norm of a velocity is replaced by
``sqrt(x . x + eps^2)`` with ``eps = 1e-12`` m/s (``|a x u|`` for the paper,
``|u_n|``, ``|u_t|`` and hence ``Re`` for the cross flow), so the
Jacobians are finite at ``u = 0``; the force there is exactly zero, since every
term carries a factor ``u``, ``u_n`` or ``u_t``. ``|a|`` is not regularized:
the tangent of a sound element never vanishes.

The generalized force ``Q_k = int S_k g dx`` is integrated with ``n_gp``
Gauss points per element on the centre line; its Jacobians with respect to
``q`` and ``v`` are exact (analytic ``dg/da``, ``dg/du``), see
:mod:`yarn_env.physics.drag_kernels`.

With a non-zero wind the force does not vanish at ``v = 0``: the term still
reports ``uses_velocity = True`` (drag is a velocity-dependent force), so a
static solver that drops such terms drops the wind load with it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Optional

import numpy as np
from numba import njit

from ...scene_fields import _check_keys, _choice, _float, _vec3
from .. import drag_kernels as dk
from ..effects import register_effect
from ..element import gauss_legendre_01
from ..fused import register_slot
from ..kernels import INLINE
from .base import ForceTerm

EPS_VELOCITY = 1e-12   #: regularization of velocity norms [m/s]
#: a dynamic Newton matrix leaves the drag's Jacobian out where it moves the matrix by less
#: than this fraction of the inertia (:func:`~yarn_env.physics.drag_kernels.drag_tangent_ratio`):
#: Newton then converges to the same step, its corrections contracting by about this factor
#: more (a chord iteration)
TANGENT_TOL = 0.01
#: Gauss points per element: under the environment's random commands (15 control steps,
#: paper_piecing, dt 2e-3 s) 3 points move the final nodes by 0.2 um from 6 points, 2 points
#: by 7 um, against 78 um between dt 1e-3 and 2e-3 s
POINTS = 3
MODELS = ("paper", "crossflow")


def crossflow_cd(re):
    """``C_n(Re) = 1 + 10 Re^(-2/3)`` for ``Re >= 1``, ``11`` below (White 2006, eq. 3-225)."""
    re = np.maximum(np.asarray(re, dtype=float), 1.0)
    return 1.0 + 10.0 * re ** (-2.0 / 3.0)


class DragData(NamedTuple):
    """The compiled part of :class:`DragTerm`: centre-line shape functions ``S`` and slopes
    ``sx`` ``(n_gp, n_shape)`` at the points, line weights ``w (n_gp,)`` [m], the parameters
    of the model in use (``paper`` or ``crossflow``, the other None), ``wind (3,)`` [m/s],
    and the rule that leaves the Jacobian out: the mass per length ``mu`` [kg/m] (0: never),
    the slope scale ``slope`` [1/m] and the tolerance ``tol`` [-] (:data:`TANGENT_TOL`)."""

    S: np.ndarray
    sx: np.ndarray
    w: np.ndarray
    paper: Optional[np.ndarray]
    crossflow: Optional[np.ndarray]
    wind: np.ndarray
    mu: float
    slope: float
    tol: float


@njit(**INLINE)
def _force(q, v, n_el, d, out):
    dk._drag_force(q, v, n_el, d.S, d.sx, d.w, d.paper, d.crossflow, d.wind, out)


@njit(**INLINE)
def _negligible(q, v, n_el, d, cq, cv):
    """True where a dynamic Newton matrix (``cv != 0``, unit mass coefficient) may leave the
    drag's Jacobian out: it moves the matrix by at most ``d.tol`` of the inertia."""
    if cv == 0.0 or d.mu <= 0.0:
        return False
    return dk._drag_tangent_ratio(q, v, n_el, d.S, d.sx, d.w, d.paper, d.crossflow, d.wind,
                                  cq, cv, d.mu, d.slope) <= d.tol


@njit(**INLINE)
def _matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    if (cq != 0.0 or cv != 0.0) and not _negligible(q, v, n_el, d, cq, cv):
        dk._drag_add_jacobian(q, v, n_el, d.S, d.sx, d.w, d.paper, d.crossflow, d.wind, cq, cv,
                              free_index, ab, off)


class DragTerm(ForceTerm):
    """Air drag on the centre line (see the module docstring for the formulas).

    Parameters
    ----------
    n_el : int
        Number of elements.
    l : float [m]
        Reference element length.
    diameter : float [m]
        Yarn diameter ``d``.
    model : str
        ``"paper"`` or ``"crossflow"``.
    C_r : float [-]
        The paper's drag coefficient (``"paper"``).
    C_t : float [-]
        Tangential skin-friction coefficient (``"crossflow"``).
    air_density : float [kg/m^3]
    air_viscosity : float [m^2/s]
        Kinematic viscosity of air (``"crossflow"``: the Reynolds number).
    wind : (3,) [m/s]
        Uniform air velocity.
    n_gp : int
        Gauss points per element along the centre line (:data:`POINTS`).
    linear_density : float [kg/m]
        The yarn's mass per length: a dynamic Newton matrix leaves the drag's Jacobian out
        where it is below ``tangent_tol`` of the inertia (0: always in).
    tangent_tol : float [-]
    element : :class:`~yarn_env.physics.elements.ElementKind`
        Whose centre-line shape functions the drag is integrated with.
    """

    name = "drag"
    uses_velocity = True
    fused_slot = register_slot("drag", DragData, _force, _matrix)

    def __init__(self, n_el: int, l: float, diameter: float, model: str = "paper",
                 C_r: float = 0.34, C_t: float = 0.01, air_density: float = 1.2,
                 air_viscosity: float = 1.5e-5, wind=(0.0, 0.0, 0.0), n_gp: int = POINTS, *,
                 element, linear_density: float = 0.0, tangent_tol: float = TANGENT_TOL):
        if model not in MODELS:
            raise ValueError(f"drag model must be one of {sorted(MODELS)}, got {model!r}")
        self.n_el = int(n_el)
        self.l = float(l)
        self.diameter = float(diameter)
        self.model = model
        self.C_r = float(C_r)
        self.C_t = float(C_t)
        self.air_density = float(air_density)
        self.air_viscosity = float(air_viscosity)
        self.wind = np.ascontiguousarray(wind, dtype=float).reshape(3)
        rho, d = self.air_density, self.diameter
        if model == "paper":
            self.par = np.array([0.5 * self.C_r * rho * d, 0.0, 0.0, EPS_VELOCITY])
        else:
            self.par = np.array([0.5 * rho * d, 0.5 * rho * np.pi * d * self.C_t,
                                 d / self.air_viscosity, EPS_VELOCITY])
        # the kernels' (paper, crossflow): the parameters of the model in use, None for the other
        self._laws = (self.par, None) if model == "paper" else (None, self.par)
        self.node_dof = element.node_dof
        xg, wg = gauss_legendre_01(n_gp)
        x = xg * self.l
        self.S = np.ascontiguousarray(element.centre_shape(x, self.l))
        self.sx = np.ascontiguousarray(element.centre_slope(x, self.l))
        self.w = np.ascontiguousarray(wg * self.l)          # line weights [m]
        ne = 2 * self.node_dof
        self._ke = np.zeros((self.n_el, ne, ne))
        self.linear_density = float(linear_density)
        self.tangent_tol = float(tangent_tol)
        # a correction's slope over its size: 1.5 / l for the Hermite functions' position
        # part, with margin for the slope coordinates
        self.slope = 6.0 / self.l

    def fused_data(self):
        return DragData(self.S, self.sx, self.w, *self._laws, self.wind, self.linear_density,
                        self.slope, self.tangent_tol)

    def tangent_ratio(self, q, v, cq, cv) -> float:
        """How much the drag's Jacobian moves the Newton matrix ``M + cv C + cq K``, as a
        fraction of the inertia (:func:`~yarn_env.physics.drag_kernels.drag_tangent_ratio`;
        inf without ``linear_density``)."""
        if self.linear_density <= 0.0:
            return np.inf
        return float(dk.drag_tangent_ratio(q, v, self.n_el, self.S, self.sx, self.w, *self._laws,
                                           self.wind, float(cq), float(cv), self.linear_density,
                                           self.slope))

    def add_force(self, q, v, t, out):
        dk.drag_force(q, v, self.n_el, self.S, self.sx, self.w, *self._laws, self.wind, out)

    def add_jacobian(self, q, v, t, cq, cv, band):
        if cq == 0.0 and cv == 0.0:
            return
        if cv != 0.0 and self.tangent_ratio(q, v, cq, cv) <= self.tangent_tol:
            return
        dk.drag_add_jacobian(q, v, self.n_el, self.S, self.sx, self.w, *self._laws, self.wind,
                             float(cq), float(cv), band.free_index, band.ab, band.off)

    def dissipation(self, q, v, t):
        """``-Q . v`` [W]; never negative in still air."""
        return float(dk.drag_power(q, v, self.n_el, self.S, self.sx, self.w, *self._laws,
                                   self.wind))

    def element_jacobians(self, q, v):
        """``(dQ/dq, dQ/dv)`` of every element, each ``(n_el, n_e, n_e)`` (for tests).

        Element by element through :func:`~yarn_env.physics.drag_kernels.drag_add_jacobian`
        into a band that holds the element's ``n_e`` coordinates, all free."""
        s = self.node_dof
        ne = 2 * s
        free_index = np.arange(ne)
        off = 2 * (ne - 1)
        ab = np.empty((3 * (ne - 1) + 1, ne))   # kl = ku = n_e - 1: every entry of the block
        rows = off + np.arange(ne)[:, None] - np.arange(ne)[None, :]
        out = []
        for cq, cv in ((1.0, 0.0), (0.0, 1.0)):
            for e in range(self.n_el):
                ab[:] = -0.0         # -0.0 + x = x for every x: -ab is the matrix exactly
                dk.drag_add_jacobian(q[s * e: s * e + ne], v[s * e: s * e + ne], 1, self.S,
                                     self.sx, self.w, *self._laws, self.wind, cq, cv, free_index,
                                     ab, off)
                self._ke[e] = -ab[rows, np.arange(ne)[None, :]]
            out.append(self._ke.copy())
        return out[0], out[1]


def build_drag(spec, scene, n_el: int, l: float, element) -> DragTerm:
    """The drag term of ``spec`` (a :class:`~yarn_env.scene.DragSpec`) for ``scene``'s yarn
    on ``element`` (an :class:`~yarn_env.physics.elements.ElementKind`)."""
    return DragTerm(n_el, l, scene.yarn.diameter, spec.model, C_r=spec.C_r, C_t=spec.C_t,
                    air_density=spec.air_density, air_viscosity=spec.air_viscosity,
                    wind=spec.wind, element=element, linear_density=scene.yarn.linear_density)


@dataclass(frozen=True)
class DragSpec:
    """Air drag.

    ``model = "paper"``: eqs. 20-23 with ``C_r``; ``"crossflow"``: normal drag with
    a Reynolds-dependent cylinder coefficient plus tangential skin friction
    ``C_t``. ``air_density`` [kg/m^3], ``air_viscosity`` (kinematic) [m^2/s],
    ``wind`` (3,) [m/s] uniform air velocity.
    """

    model: str
    C_r: float
    C_t: float
    air_density: float
    air_viscosity: float
    wind: tuple[float, float, float]

    @classmethod
    def parse(cls, t):
        s = "effects.drag"
        _check_keys(s, t, ("model", "C_r", "C_t", "air_density", "air_viscosity", "wind"))
        return cls(_choice(s, t, "model", MODELS, default="paper"),
                   _float(s, t, "C_r", default=0.34, lo=0, hi=10),
                   _float(s, t, "C_t", default=0.01, lo=0, hi=10),
                   _float(s, t, "air_density", default=1.2, lo=0, hi=100, unit="kg/m^3"),
                   _float(s, t, "air_viscosity", default=1.5e-5, lo=0, hi=1.0, lo_open=True,
                          unit="m^2/s"),
                   _vec3(s, t, "wind", default=(0.0, 0.0, 0.0), unit="m/s", bound=100.0))


register_effect("drag", DragSpec, build_drag, tag=lambda spec: f"drag:{spec.model}",
                title=lambda spec: f"drag ({spec.model})")
