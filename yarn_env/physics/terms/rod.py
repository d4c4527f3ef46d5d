"""Force terms of the ANCF rod element (:mod:`yarn_env.physics.rod`): the cable's centre
line with a material director per node.

- :class:`RodFrameTerm`: the twist energy ``GJ / (2 l) Theta^2`` of every element and the
  director's penalty (:mod:`yarn_env.physics.rod_kernels`).
- :class:`RodBendingDampingTerm`: Kelvin-Voigt damping of the curvature's rate in the
  material frame, ``etaI |beta|^2`` per unit length (the ``"continuum"`` reading of the
  paper's eq. 28 for the bending part of ``e11``): zero for every rigid motion, every real
  bending rate damped, in and out of the bending plane.

The centre line's elastic term and the axial Kelvin-Voigt term are the cable's
(:mod:`yarn_env.physics.terms.cable`), on the first ``6 n_nodes`` coordinates.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .. import rod_kernels as rk
from ..fused import register_slot
from ..kernels import INLINE
from .base import ForceTerm


class RodFrameData(NamedTuple):
    """The compiled part of :class:`RodFrameTerm`: ``dbase`` the directors' first
    coordinate, ``GJ_l = GJ / l`` [N m], ``kp`` the penalty weight per node and element
    [N], ``ke (18, 18)`` scratch."""

    dbase: int
    GJ_l: float
    ct: float
    kp: float
    iL: float
    ke: np.ndarray


@njit(**INLINE)
def _frame_force(q, v, n_el, d, out):
    rk._frame_force(q, v, n_el, d.dbase, d.GJ_l, d.ct, d.kp, d.iL, out)


@njit(**INLINE)
def _frame_matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    if cq != 0.0 or (cv != 0.0 and d.ct != 0.0):
        rk._frame_matrix(q, n_el, d.dbase, d.GJ_l, d.ct, d.kp, d.iL, cq, cv, free_index, ab,
                         off, d.ke)


class RodDampingData(NamedTuple):
    """The compiled part of :class:`RodBendingDampingTerm`: ``dbase``, the bending points'
    Hermite derivatives ``sx, sxx (p, 4)``, the nodes' linear weights ``NA, NB (p,)`` there,
    ``cw (p,)`` = ``etaI`` times the weights [N m^2 s], ``ke (18, 18)`` scratch,
    ``no_index`` an empty index array (the force pass's unused band arguments)."""

    dbase: int
    sx: np.ndarray
    sxx: np.ndarray
    NA: np.ndarray
    NB: np.ndarray
    cw: np.ndarray
    ke: np.ndarray
    no_index: np.ndarray


@njit(**INLINE)
def _damping_force(q, v, n_el, d, out):
    rk._damping_pass(q, v, n_el, d.dbase, d.sx, d.sxx, d.NA, d.NB, d.cw, out, d.no_index,
                     0.0, 0.0, d.ke, 0, d.ke, np.int64(0))


@njit(**INLINE)
def _damping_matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    if cv != 0.0 or cq != 0.0:
        rk._damping_pass(q, v, n_el, d.dbase, d.sx, d.sxx, d.NA, d.NB, d.cw, d.cw, free_index,
                         cq, cv, ab, off, d.ke, np.int64(1))


class RodFrameTerm(ForceTerm):
    """Twist and director penalty of the rod element.

    Parameters
    ----------
    n_el : int; dbase : int, the directors' first coordinate (``6 n_nodes``)
    l : float [m]; GJ : float [N m^2] torsional stiffness; K : float [N], the director
        penalty's stiffness per unit length (see :data:`yarn_env.physics.rod.PENALTY_RATE`)
    eta_J : float [N m^2 s], a Kelvin-Voigt damping of the twist rate; 0 in every scene (the
        paper's eq. 28 damps e11 only; docs/model.md, "Elements": what a twist damping does
        to Case 2)
    length : float [-], the directors' length (:data:`yarn_env.physics.rod.DIRECTOR_LENGTH`)
    """

    name = "twist"
    fused_slot = register_slot("rod_frame", RodFrameData, _frame_force, _frame_matrix)

    def __init__(self, n_el: int, dbase: int, l: float, GJ: float, K: float,
                 eta_J: float = 0.0, length: float = 1.0):
        self.n_el = int(n_el)
        self.dbase = int(dbase)
        self.l = float(l)
        self.GJ = float(GJ)
        self.K = float(K)
        self.eta_J = float(eta_J)
        self.length = float(length)
        self.uses_velocity = self.eta_J != 0.0
        self._ke = np.zeros((18, 18))

    def fused_data(self):
        return RodFrameData(self.dbase, self.GJ / self.l, self.eta_J / self.l,
                            0.5 * self.K * self.l, 1.0 / self.length, self._ke)

    def add_force(self, q, v, t, out):
        d = self.fused_data()
        rk.frame_force(q, v, self.n_el, d.dbase, d.GJ_l, d.ct, d.kp, d.iL, out)

    def add_jacobian(self, q, v, t, cq, cv, band):
        d = self.fused_data()
        if cq == 0.0 and (cv == 0.0 or d.ct == 0.0):
            return
        rk.frame_matrix(q, self.n_el, d.dbase, d.GJ_l, d.ct, d.kp, d.iL, float(cq), float(cv),
                        band.free_index, band.ab, band.off, self._ke)

    def potential_energy(self, q):
        d = self.fused_data()
        z = np.zeros(q.size)
        return float(rk.frame_force(q, z, self.n_el, d.dbase, d.GJ_l, d.ct, d.kp, d.iL, z.copy())[0])

    def dissipation(self, q, v, t):
        d = self.fused_data()
        return float(rk.frame_force(q, v, self.n_el, d.dbase, d.GJ_l, d.ct, d.kp, d.iL,
                                    np.zeros(q.size))[1])

    def twist(self, q) -> np.ndarray:
        """The elements' twist angles ``Theta (n_el,)`` [rad]."""
        out = np.empty(self.n_el)
        rk.twist_angles(q, self.n_el, self.dbase, out)
        return out


class RodBendingDampingTerm(ForceTerm):
    """Kelvin-Voigt damping ``etaI beta`` of the material-frame curvature rate.

    Parameters
    ----------
    n_el : int; dbase : int; l : float [m]; etaI : float [N m^2 s]; points : int, Gauss
    points per element
    """

    name = "viscosity"
    uses_velocity = True
    fused_slot = register_slot("rod_damping", RodDampingData, _damping_force, _damping_matrix)

    def __init__(self, n_el: int, dbase: int, l: float, etaI: float, points: int):
        from ..cable import shape_derivatives
        self.n_el = int(n_el)
        self.dbase = int(dbase)
        self.etaI = float(etaI)
        t, w = np.polynomial.legendre.leggauss(int(points))
        x = 0.5 * l * (t + 1.0)
        sx, sxx = shape_derivatives(x, l)
        self._data = RodDampingData(self.dbase, np.ascontiguousarray(sx), np.ascontiguousarray(sxx),
                                    np.ascontiguousarray(1.0 - x / l), np.ascontiguousarray(x / l),
                                    np.ascontiguousarray(self.etaI * 0.5 * l * w), np.zeros((18, 18)),
                                    np.zeros(0, dtype=np.int64))

    def fused_data(self):
        return self._data

    def add_force(self, q, v, t, out):
        d = self._data
        rk.damping_force(q, v, self.n_el, d.dbase, d.sx, d.sxx, d.NA, d.NB, d.cw, out)

    def add_jacobian(self, q, v, t, cq, cv, band):
        if cv == 0.0 and cq == 0.0:
            return
        d = self._data
        rk.damping_matrix(q, v, self.n_el, d.dbase, d.sx, d.sxx, d.NA, d.NB, d.cw,
                          band.free_index, float(cq), float(cv), band.ab, band.off, d.ke)

    def dissipation(self, q, v, t):
        d = self._data
        return float(rk.damping_power(q, v, self.n_el, d.dbase, d.sx, d.sxx, d.NA, d.NB, d.cw))
