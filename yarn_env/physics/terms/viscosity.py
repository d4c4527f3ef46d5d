"""Longitudinal viscosity of the yarn: three readings of the paper.

- ``"continuum"``: Kelvin-Voigt on the continuum strain rate of e11 over the
  whole section (eq. 28 taken literally). It damps stretching *and* bending:
  the bending strain ``-y kappa`` is part of e11.
- ``"axial"``: Kelvin-Voigt on the centre-line axial strain rate only
  (stretching is damped, bending is not): the paper's "viscosity in the
  longitudinal direction ... due to its tension".
- ``"relaxation"``: the internal-variable law of eqs. 15-16. A Maxwell branch
  in parallel with the elastic law carries the stress ``sigma_v = E_L (e - e_v)``
  with ``de_v/dt = (e - e_v) / tau``, ``tau = eta / E_L``, on the centre-line
  axial strain ``e``. It dissipates ``eta (de_v/dt)^2 >= 0``. The viscous
  strains ``e_v`` (one per axial integration point) are extra state.

All three come with exact Jacobians, so that the implicit integrator stays
stable with ``eta`` of 1e8 Pa s at millisecond steps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from ...scene_fields import _check_keys, _choice, _float
from .. import kernels
from ..effects import register_effect
from ..element import QuadratureSet
from ..fused import register_slot
from ..kernels import INLINE
from .base import ForceTerm

VISCOSITY_MODELS = ("continuum", "axial", "relaxation")
#: ``effects.viscosity.bending``: ``"material"`` the rod element's rate of curvature in the
#: material frame (objective: zero for every rigid motion, every bending rate damped);
#: the cable element's ``"vector"`` (the rate of the curvature vector, which brakes a
#: rigid rotation of a bent yarn: not objective) and ``"objective"`` (the rate of
#: ``|k|``, which leaves the turn of the bending plane undamped)
BENDING_RATES = ("material", "vector", "objective")
#: the bending rate of each element kind where a scene names none
DEFAULT_BENDING = {"rod": "material", "cable": "vector", "beam": "material"}


class KelvinVoigtData(NamedTuple):
    """The compiled part of :class:`KelvinVoigtTerm`: points ``sx``, weights ``w`` [m^3],
    ``eta`` [Pa s]."""

    sx: np.ndarray
    w: np.ndarray
    eta: float


@njit(**INLINE)
def _kv_force(q, v, n_el, d, out):
    kernels._fibre_force(q, v, n_el, d.sx, d.w, 0.0, None, d.eta, out)


@njit(**INLINE)
def _kv_matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    kernels._fibre_tangent(q, v, n_el, d.sx, d.w, 0.0, None, d.eta, cq, cv, free_index, ab, off, ke)


class FibreData(NamedTuple):
    """The compiled part of :class:`RelaxationTerm`: points ``sx``, weights ``w`` [m^3], the
    stress ``k e + b`` [Pa] of the axial strain ``e`` (``k`` [Pa], ``b (n_points,)`` [Pa])."""

    sx: np.ndarray
    w: np.ndarray
    k: float
    b: np.ndarray


@njit(**INLINE)
def _fibre_force(q, v, n_el, d, out):
    kernels._fibre_force(q, v, n_el, d.sx, d.w, d.k, d.b, 0.0, out)


@njit(**INLINE)
def _fibre_matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    if cq != 0.0:
        kernels._fibre_tangent(q, v, n_el, d.sx, d.w, d.k, d.b, 0.0, cq, cv, free_index, ab, off, ke)


class KelvinVoigtTerm(ForceTerm):
    """Stress ``eta de11/dt`` at the points of ``qs`` (volume or axis points).

    Parameters
    ----------
    n_el : int; qs : QuadratureSet (any element kind's: ``sx``, ``w``); eta : float [Pa s]; model : str
    """

    name = "viscosity"
    uses_velocity = True
    fused_slot = register_slot("kv", KelvinVoigtData, _kv_force, _kv_matrix)

    def __init__(self, n_el: int, qs: QuadratureSet, eta: float, model: str):
        self.n_el = n_el
        self.qs = qs
        self.eta = float(eta)
        self.model = model
        self._ke = np.zeros((3 * qs.sx.shape[1], 3 * qs.sx.shape[1]))

    def fused_data(self):
        return KelvinVoigtData(self.qs.sx, self.qs.w, self.eta)

    def add_force(self, q, v, t, out):
        kernels.kv_force(q, v, self.n_el, self.qs.sx, self.qs.w, self.eta, out)

    def add_jacobian(self, q, v, t, cq, cv, band):
        kernels.kv_jacobian(q, v, self.n_el, self.qs.sx, self.qs.w, self.eta, cq, cv,
                            band.free_index, band.ab, band.off, self._ke)

    def dissipation(self, q, v, t):
        Q = np.zeros_like(q)
        self.add_force(q, v, t, Q)
        return -float(Q @ v)


class RelaxationTerm(ForceTerm):
    """Maxwell branch on the centre-line axial strain (paper eqs. 15-16).

    State: ``aux (n_el * n_gp,)`` the viscous strains ``e_v`` [-], which live in
    :attr:`~yarn_env.physics.model.State.aux` and are passed to every method that needs
    them; the term itself holds only constants. Over an implicit step of size ``h`` the
    viscous strain is advanced exactly for a strain that varies linearly over the step::

        e_v(n+1) = exp(-x) e_v(n) + (1 - exp(-x)) e(n) + c (e(n+1) - e(n)),
        x = h / tau,  c = 1 - (1 - exp(-x)) / x

    so the stress is ``k e(n+1) + b`` with ``k = E_L (1 - c)``: an elastic-like
    fibre term for Newton (:meth:`part` with ``h``; :meth:`advance` gives ``e_v(n+1)``).
    An explicit integrator evaluates with ``k = E_L``, ``b = -E_L e_v`` (:meth:`part`
    without ``h``) and integrates :meth:`aux_rate`.
    """

    name = "viscosity"
    uses_velocity = False
    fused_slot = register_slot("fibre", FibreData, _fibre_force, _fibre_matrix)

    def __init__(self, n_el: int, qs: QuadratureSet, eta: float, E_L: float):
        self.n_el = n_el
        self.qs = qs
        self.eta = float(eta)
        self.E_L = float(E_L)
        self.tau = self.eta / self.E_L
        self.model = "relaxation"
        self.aux_size = n_el * qs.w.size
        self._ke = np.zeros((3 * qs.sx.shape[1], 3 * qs.sx.shape[1]))   # scratch

    # -- internal variables -------------------------------------------------
    def initial_aux(self, q0):
        return np.zeros(self.aux_size)

    def strain(self, q) -> np.ndarray:
        out = np.empty(self.aux_size)
        kernels.fibre_strain(q, self.n_el, self.qs.sx, out)
        return out

    def coefficients(self, h):
        """``(exp(-x), c)`` of a step ``h`` [s] (see the class docstring)."""
        x = h / self.tau if self.tau > 0 else math.inf
        if x < 1e-8:
            c = 0.5 * x
            ex = 1.0 - x
        elif math.isinf(x):
            c, ex = 1.0, 0.0
        else:
            ex = math.exp(-x)
            c = 1.0 - (1.0 - ex) / x
        return ex, c

    def part(self, aux, q_n=None, h=None) -> FibreData:
        """The compiled part for the viscous strains ``aux``: during an implicit step of
        size ``h`` [s] from ``q_n`` when ``h`` is given, else at ``aux`` itself."""
        if h is None:
            return FibreData(self.qs.sx, self.qs.w, self.E_L, -self.E_L * aux)
        ex, c = self.coefficients(h)
        e_n = self.strain(q_n)
        return FibreData(self.qs.sx, self.qs.w, float(self.E_L * (1.0 - c)),
                         -self.E_L * (ex * aux + (1.0 - ex - c) * e_n))

    def advance(self, q_n, aux_n, q_new, h) -> np.ndarray:
        """The viscous strains at the end of an implicit step ``h`` [s] from ``q_n`` to
        ``q_new`` that started at ``aux_n``."""
        ex, c = self.coefficients(h)
        e_n = self.strain(q_n)
        e1 = self.strain(q_new)
        return ex * aux_n + (1.0 - ex) * e_n + c * (e1 - e_n)

    def aux_rate(self, q, aux):
        return (self.strain(q) - aux) / self.tau

    # -- force --------------------------------------------------------------
    def fused_data(self, part=None):
        """``part`` (:meth:`part`): the term's compiled part depends on the state."""
        if part is None:
            raise TypeError("the relaxation term's part depends on the viscous strains: "
                            "pass part(aux, q_n, h)")
        return part

    def add_force(self, q, v, t, out, part=None):
        """Add ``Q`` at the viscous strains of ``part`` (:meth:`part`) into ``out``."""
        d = self.fused_data(part)
        kernels.fibre_force(q, self.n_el, d.sx, d.w, d.k, d.b, out)

    def add_jacobian(self, q, v, t, cq, cv, band, part=None):
        if cq == 0.0:
            return
        d = self.fused_data(part)
        kernels.fibre_tangent(q, self.n_el, d.sx, d.w, d.k, d.b, cq, band.free_index, band.ab,
                              band.off, self._ke)

    def stress(self, q, aux) -> np.ndarray:
        """Viscous stress ``E_L (e - e_v)`` [Pa] at the points."""
        return self.E_L * (self.strain(q) - aux)


def build_viscosity(spec, scene, n_el: int, l: float, n_ax: int) -> ForceTerm:
    """The beam element's viscosity term of a :class:`~yarn_env.scene.ViscositySpec`
    (``n_ax`` Gauss points along the axis)."""
    radius = scene.yarn.diameter / 2
    if spec.model == "continuum":
        return KelvinVoigtTerm(n_el, QuadratureSet.build(l, radius, n_ax, "disk"), spec.eta, "continuum")
    axis = QuadratureSet.build(l, radius, n_ax, "axis")
    if spec.model == "axial":
        return KelvinVoigtTerm(n_el, axis, spec.eta, "axial")
    return RelaxationTerm(n_el, axis, spec.eta, scene.yarn.E_L)


@dataclass(frozen=True)
class ViscositySpec:
    """Longitudinal viscosity ``eta`` [Pa s] with one of :data:`VISCOSITY_MODELS`;
    ``bending`` (one of :data:`BENDING_RATES`, or None for the element's
    :data:`DEFAULT_BENDING`): the rate of curvature the ``"continuum"`` reading damps
    (``"material"``: in the rod's material frame; the cable's ``"vector"``: of the
    curvature vector, not objective; ``"objective"``: of its length, which leaves the
    turn of the bending plane undamped). The beam damps ``e11`` itself (objective)."""

    eta: float
    model: str
    bending: str | None = None

    @classmethod
    def parse(cls, t):
        s = "effects.viscosity"
        _check_keys(s, t, ("eta", "model", "bending"))
        return cls(_float(s, t, "eta", lo=0, hi=1e12, unit="Pa s"),
                   _choice(s, t, "model", VISCOSITY_MODELS, default="axial"),
                   (_choice(s, t, "bending", BENDING_RATES) if "bending" in t else None))

    def bending_for(self, element: str) -> str:
        """The bending rate in force on ``element`` (a kind's name)."""
        return DEFAULT_BENDING.get(element, "material") if self.bending is None else self.bending


register_effect("viscosity", ViscositySpec,
                lambda spec, scene, n_el, l, element: element.viscosity_term(spec, scene, n_el, l),
                tag=lambda spec: f"viscosity:{spec.model}",
                title=lambda spec: f"viscosity ({spec.model}, eta = {spec.eta:.3g} Pa s)")
