"""Frictional contact of the yarn with the scene's rigid bodies (``[effects.contact]``).

The yarn's whole centre line, with its radius, against every body of ``[[bodies]]`` and
the guide hook (``[hook]``): a smooth penalty normal law and regularized Coulomb
friction, inside the implicit step (force and Newton matrix in the compiled sum; the
slip is the iterate's velocity, not the last step's). The formulas are those of
:mod:`yarn_env.physics.contact_kernels`; the bodies' geometry is
:mod:`yarn_env.bodies`.

Scene keys (all optional)::

    [effects]
    contact = { friction = 0.3, stiffness = 1e8, smoothing = 5e-6, slip_velocity = 1e-4,
                damping = 1.0, newton_rtol = 1e-3, points = 0, travel = 0.5 }

- ``friction`` [-]: Coulomb's coefficient of the bodies that name none. 0.3: cotton yarns
  over polished steel guides read 0.2-0.35 by the capstan method (ASTM D3108's
  yarn-to-solid friction), for the paper's cotton yarn on the hook's steel wire.
- ``stiffness`` [N/m^2]: the normal force per length and per metre of penetration. The
  default keeps the penetration below 5 % of the Case 2 yarn's radius where the yarn
  slides on the hook's eye (``piecing_contact`` and twelve ``piecing_random`` cells under
  ``table3_pullback``: at most 4.0 % of the radius; 9.5 % with 3e7), up to 7 % where it
  strikes the support arm (which ends the episode).
- ``smoothing`` [m]: the depth over which the normal law's slope rises from 0 to
  ``stiffness`` (a continuous Newton matrix).
- ``slip_velocity`` [m/s]: below it friction is regularized (IPC's mollifier); a yarn
  that sticks creeps at most about 0.7 of it under 0.9 of the friction limit.
- ``damping`` [-]: the normal dashpot as a fraction of the critical one of the contact
  spring on the yarn's mass per length (no bouncing: a yarn that rests on a body does not
  ring on its contact spring, which would let it creep where friction should hold it).
- ``newton_rtol`` [-]: while a point is in contact, the Newton tolerance is at most this
  fraction of the deepest penetration (the solver's ``newton_tol`` elsewhere): a resting
  yarn is pressed in by nanometres, and its contact force must be resolved all the same.
- ``points`` [-]: sample points per element; 0 (default): one every half of the yarn's
  radius plus the smallest body feature (a wire's radius), at least 4, at most 256.
- ``travel`` [-]: a step that moves a point near a body by more than this fraction of
  (feature + yarn radius) along the body's normal is cut (no tunnelling through a wire).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from ...bodies.distance_kernels import _place_bodies, place_bodies
from ...scene_fields import _check_keys, _float, _int
from .. import contact_kernels as ck
from ..effects import register_effect
from ..fused import register_slot
from ..kernels import INLINE
from .base import ForceTerm

FRICTION = 0.3
STIFFNESS = 1e8
SMOOTHING = 5e-6
SLIP_VELOCITY = 1e-4
TRAVEL = 0.5
DAMPING = 1.0
NEWTON_RTOL = 1e-3
MIN_POINTS, MAX_POINTS = 4, 256
#: contact rows :meth:`ContactTerm.points` can report
MAX_ROWS = 4096


class ContactData(NamedTuple):
    """The compiled part of :class:`ContactTerm` (see
    :func:`~yarn_env.physics.contact_kernels.contact_force` for the fields up to ``buf``;
    ``P0, B0`` the bodies' rows and spheres at time 0, ``moving`` whether a body translates,
    ``clock (1,)`` the step the travel check takes the bodies' motion over [s])."""

    s: int
    S: np.ndarray
    w: np.ndarray
    hb: np.ndarray
    l3: float
    P: np.ndarray
    B: np.ndarray
    prm: np.ndarray
    cand: np.ndarray
    bounds: np.ndarray
    buf: np.ndarray
    P0: np.ndarray
    B0: np.ndarray
    moving: bool
    clock: np.ndarray


#: the fields of :class:`ContactData` the kernels of contact_kernels take (up to ``buf``)
_KERNEL_FIELDS = ContactData._fields.index("buf") + 1


@njit(**INLINE)
def _force(q, v, n_el, d, out):
    ck.contact_force(q, v, n_el, d.s, d.S, d.w, d.hb, d.l3, d.P, d.B, d.prm, d.cand, d.bounds,
                     d.buf, out)


@njit(**INLINE)
def _matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    ck.contact_matrix(q, v, n_el, d.s, d.S, d.w, d.hb, d.l3, d.P, d.B, d.prm, d.cand, d.bounds,
                      d.buf, cq, cv, free_index, ab, off, ke)


@njit(**INLINE)
def _tolerance(q, v, n_el, d, tol):
    return ck.contact_tolerance(q, v, n_el, d.s, d.S, d.w, d.hb, d.l3, d.P, d.B, d.prm, d.cand,
                                d.bounds, d.buf, tol)


@njit(**INLINE)
def _step_ok(q0, q1, n_el, d):
    return ck.contact_step_ok(q0, q1, n_el, d.s, d.S, d.hb, d.l3, d.P, d.B, d.prm, d.cand,
                              d.bounds, d.clock[0])


@njit(**INLINE)
def _clock(t0, t1, n_el, d):
    """The moving bodies placed at ``t1``; ``clock[0]`` the step ``t1 - t0`` [s]."""
    if d.moving:
        _place_bodies(d.P0, d.B0, t1, d.P, d.B)
        d.clock[0] = t1 - t0


@dataclass(frozen=True)
class ContactSpec:
    """Frictional contact with the bodies (see the module docstring for the keys)."""

    friction: float = FRICTION
    stiffness: float = STIFFNESS
    smoothing: float = SMOOTHING
    slip_velocity: float = SLIP_VELOCITY
    points: int = 0
    travel: float = TRAVEL
    damping: float = DAMPING
    newton_rtol: float = NEWTON_RTOL

    @classmethod
    def parse(cls, t):
        s = "effects.contact"
        _check_keys(s, t, ("friction", "stiffness", "smoothing", "slip_velocity", "points",
                           "travel", "damping", "newton_rtol"))
        return cls(_float(s, t, "friction", default=FRICTION, lo=0.0, hi=5.0),
                   _float(s, t, "stiffness", default=STIFFNESS, lo=0.0, hi=1e13, lo_open=True,
                          unit="N/m^2"),
                   _float(s, t, "smoothing", default=SMOOTHING, lo=0.0, hi=1e-2, lo_open=True,
                          unit="m"),
                   _float(s, t, "slip_velocity", default=SLIP_VELOCITY, lo=0.0, hi=1.0,
                          lo_open=True, unit="m/s"),
                   _int(s, t, "points", default=0, lo=0, hi=MAX_POINTS),
                   _float(s, t, "travel", default=TRAVEL, lo=0.0, hi=10.0, lo_open=True),
                   _float(s, t, "damping", default=DAMPING, lo=0.0, hi=100.0),
                   _float(s, t, "newton_rtol", default=NEWTON_RTOL, lo=0.0, hi=1.0,
                          lo_open=True))


def sample_count(l: float, yarn_radius: float, min_feature: float) -> int:
    """Sample points per element of length ``l`` [m]: one every ``(r + feature) / 2``."""
    if not np.isfinite(min_feature):
        return MIN_POINTS
    spacing = 0.5 * (yarn_radius + min_feature)
    return int(np.clip(np.ceil(l / spacing), MIN_POINTS, MAX_POINTS))


class ContactTerm(ForceTerm):
    """The contact force of the yarn's centre line on ``geometry``'s bodies.

    Parameters
    ----------
    n_el : int; l : float [m], the element length
    yarn_radius : float [m]
    geometry : :class:`~yarn_env.bodies.geometry.Geometry`
    spec : :class:`ContactSpec`
    element : :class:`~yarn_env.physics.elements.ElementKind`
    linear_density : float [kg/m], the yarn's (the normal dashpot's scale)
    """

    name = "contact"
    uses_velocity = True
    #: the budget's entry of its potential (:func:`~yarn_env.physics.budget.energy_parts`)
    energy_kind = "contact"
    fused_slot = register_slot("contact", ContactData, _force, _matrix, step_ok=_step_ok,
                               tolerance=_tolerance, clock=_clock)

    def __init__(self, n_el: int, l: float, yarn_radius: float, geometry, spec: ContactSpec,
                 *, element, linear_density: float):
        self.n_el, self.l = int(n_el), float(l)
        self.geometry = geometry
        self.spec = spec
        n_s = spec.points or sample_count(l, yarn_radius, geometry.min_feature())
        self.n_points = n_s
        x = np.arange(n_s + 1) / n_s * l
        self.S = np.ascontiguousarray(element.centre_shape(x, l))
        self.w = np.full(n_s + 1, l / n_s)
        half = self.S.shape[1] // 2
        self.hb = np.array([0, 1, half, half + 1], dtype=np.int64)
        self.node_dof = element.node_dof
        self.prm = np.array([yarn_radius, spec.stiffness, spec.smoothing, spec.slip_velocity,
                             spec.travel, spec.damping, linear_density, spec.newton_rtol])
        m = geometry.P.shape[0]
        # the rows the kernels read, with the moving bodies placed at the time of
        # the last clock (t = 0 until then); ``clock[0]``: the step the kernels' travel
        # check takes the bodies' motion over
        self.time_dependent = geometry.moving
        self.P, self.B = geometry.P.copy(), geometry.B.copy()
        self.clock = np.zeros(1)
        self.cand = np.zeros(max(m, 1), dtype=np.int64)
        self.bounds = np.zeros(max(m, 1) + 1, dtype=np.int64)
        # a row for every (sample point, body) pair
        self.buf = np.zeros(((n_el * n_s + 1) * max(geometry.n_bodies, 1), ck.N_ROW))

    def fused_data(self):
        return ContactData(self.node_dof, self.S, self.w, self.hb, self.l / 3.0,
                           self.P, self.B, self.prm, self.cand, self.bounds,
                           self.buf, self.geometry.P, self.geometry.B, self.time_dependent,
                           self.clock)

    def _args(self):
        """The kernels' arguments after the state: ``n_el``, then :meth:`fused_data`'s
        fields up to ``buf``."""
        return (self.n_el,) + tuple(self.fused_data())[:_KERNEL_FIELDS]

    def at(self, t: float) -> None:
        """Place the moving bodies at time ``t`` [s] (for the Python evaluations below)."""
        if self.time_dependent:
            place_bodies(self.geometry.P, self.geometry.B, float(t), self.P, self.B)
            self.clock[0] = 0.0

    def add_force(self, q, v, t, out):
        self.at(t)
        ck.contact_force(q, v, *self._args(), out)

    def add_jacobian(self, q, v, t, cq, cv, band):
        self.at(t)
        ne = 2 * self.node_dof
        ck.contact_matrix(q, v, *self._args(), float(cq), float(cv), band.free_index, band.ab,
                          band.off, np.zeros((ne, ne)))

    def potential_energy(self, q):
        """The normal law's potential [J] (static bodies: the normal force is conservative;
        moving ones as placed at the last evaluation's time)."""
        return float(ck.contact_force(q, np.zeros_like(q), *self._args(),
                                      np.zeros_like(q))[0])

    def dissipation(self, q, v, t):
        """Friction's and the normal damping's power drawn from the yarn [W] (on a spinning
        body it includes the body's work on the yarn, with the opposite sign)."""
        self.at(t)
        return float(ck.contact_force(q, v, *self._args(), np.zeros_like(q))[1])

    def step_ok(self, q0, q1) -> bool:
        """Whether a step from ``q0`` to ``q1`` keeps every point near a body within its
        travel limit (:func:`~yarn_env.physics.contact_kernels.contact_step_ok`)."""
        n_el, s, S, w, hb, l3, P, B, prm, cand, bounds, buf = self._args()
        return bool(ck.contact_step_ok(q0, q1, n_el, s, S, hb, l3, P, B, prm, cand, bounds,
                                       self.clock[0]))

    def points(self, q, v) -> np.ndarray:
        """The sample points in contact ``(k, 9)``: body index, point (3) [m], normal force
        [N], slip speed [m/s], penetration [m], element, sample (its arc length is
        ``(element + sample / n_points) l``)."""
        out = np.empty((MAX_ROWS, 9))
        n = ck.contact_points(q, v, *self._args(), out)
        return out[:n].copy()

    def contacts(self, q, v) -> list[dict]:
        """The contacts at ``q, v``, one dict per patch (:func:`patches`)."""
        return patches(self.points(q, v), self.geometry.names, self.n_points)


def patches(rows: np.ndarray, names, per_element: int) -> list[dict]:
    """The contacts of :meth:`ContactTerm.points` rows, one per run of consecutive sample
    points on one body: ``{"body", "point" (3,) [m] (force-weighted), "normal_force" [N],
    "slip_speed" [m/s] (force-weighted), "penetration" [m] (the run's deepest)}``."""
    out: list[dict] = []
    if len(rows) == 0:
        return out
    order = np.lexsort((rows[:, 8], rows[:, 7], rows[:, 0]))
    rows = rows[order]
    idx = rows[:, 7] * per_element + rows[:, 8]     # the sample's place along the yarn
    cut = np.flatnonzero((np.diff(rows[:, 0]) != 0) | (np.diff(idx) != 1)) + 1
    for run in np.split(rows, cut):
        f = run[:, 4]
        wsum = f.sum()
        wts = f / wsum if wsum > 0 else np.full(len(run), 1.0 / len(run))
        out.append({"body": names[int(run[0, 0])],
                    "point": [float(x) for x in wts @ run[:, 1:4]],
                    "normal_force": float(wsum),
                    "slip_speed": float(wts @ run[:, 5]),
                    "penetration": float(run[:, 6].max())})
    return out


def contact_term(model) -> "ContactTerm | None":
    """The model's contact term, or None."""
    return next((t for t in model.terms if isinstance(t, ContactTerm)), None)


def build_contact(spec: ContactSpec, scene, n_el: int, l: float, element) -> ContactTerm:
    """The contact term of ``scene``'s bodies (``[[bodies]]`` and ``[hook]``)."""
    from ...bodies.load import scene_geometry
    return ContactTerm(n_el, l, 0.5 * scene.yarn.diameter, scene_geometry(scene, spec.friction),
                       spec, element=element, linear_density=scene.yarn.linear_density)


register_effect("contact", ContactSpec, build_contact,
                tag=lambda spec: f"contact:mu={spec.friction:g}",
                title=lambda spec: f"contact (mu = {spec.friction:g})")
