"""The yarn's invariants: energy by kind, linear and angular momentum, and the energy
budget of a run.

The budget covers the elastic and Kelvin-Voigt terms, gravity and drag; the
``"relaxation"`` reading's Maxwell branch (internal variables) is not in it.

Every coordinate of every element kind is a 3-vector (positions, gradients, the rod's
directors) and the mass is ``kron(m, I3)``, so with the mass ``m_IJ`` between the
3-vector coordinates ``e_I``:

- linear momentum ``p = int rho r_dot dV = sum_J w_J e_dot_J`` with ``w`` the load
  integral of the centre-line shape functions [kg, kg m] (0 for the directors);
- angular momentum about the origin ``L = int rho r x r_dot dV = sum_IJ m_IJ e_I x e_dot_J``
  [kg m^2/s] (the rod's directors add the section's spin, ``rho J`` times its rate).

Internal forces derived from a rotation-invariant energy, and damping that vanishes for
every rigid velocity field, change neither ``p`` nor ``L`` of a free yarn.

The budget: ``kinetic + strain + gravity + dissipated - work`` is constant, with
``dissipated`` the time integral of the dissipative terms' power and ``work`` that of the
gripper's (the force its prescribed coordinates exert on the yarn times their velocity),
both by the trapezoidal rule over the accepted steps, plus the kinetic energy that a
jump of the gripper's velocity gives the held end.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def energy_parts(model, q, v) -> dict:
    """``{"kinetic", "strain", "gravity"}`` [J] at ``q, v (n_dof,)``: ``1/2 v M v``, the
    potential of the conservative internal terms, and that of the loads (gravity); with
    contact also ``"contact"``, the normal law's potential."""
    out = {"kinetic": model.kinetic_energy(v), "strain": 0.0, "gravity": 0.0}
    for term in model.terms:
        kind = getattr(term, "energy_kind", "gravity" if term.is_load else "strain")
        out[kind] = out.get(kind, 0.0) + float(term.potential_energy(q))
    return out


def _vector_mass(model) -> np.ndarray:
    """The mass between the 3-vector coordinates ``(n_dof / 3, n_dof / 3)`` (dense)."""
    M = model.M.tocsr()
    return M[0::3][:, 0::3].toarray()


def _load_weights(model) -> np.ndarray:
    """``w (n_dof / 3,)``: ``int rho N_J dx`` of each 3-vector coordinate [kg, kg m]."""
    s = model.node_dof // 3
    w = np.zeros(model.n_dof // 3)
    we = model.element.load_integral(model.l, model.scene.yarn.linear_density)
    for e in range(model.n_el):
        w[s * e: s * e + we.size] += we
    return w


def momentum(model, q, v) -> dict:
    """``{"linear": (3,) [kg m/s], "angular": (3,) [kg m^2/s] about the origin}``."""
    E = q.reshape(-1, 3)
    V = v.reshape(-1, 3)
    cache = model.__dict__.setdefault("_budget_cache", {})
    if "mv" not in cache:
        cache["mv"] = _vector_mass(model)
        cache["w"] = _load_weights(model)
    P = cache["mv"] @ V
    return {"linear": cache["w"] @ V, "angular": np.cross(E, P).sum(axis=0)}


def centre_of_mass(model, q) -> np.ndarray:
    """``(3,)`` [m] of the yarn at ``q``."""
    cache = model.__dict__.setdefault("_budget_cache", {})
    if "w" not in cache:
        cache["mv"] = _vector_mass(model)
        cache["w"] = _load_weights(model)
    w = cache["w"]
    return w @ q.reshape(-1, 3) / (model.scene.yarn.linear_density * model.scene.yarn.length)


def dissipation_power(model, q, v, t: float = 0.0) -> float:
    """``sum -Q . v`` [W] of the dissipative terms (viscosity, drag)."""
    return float(sum(term.dissipation(q, v, t) for term in model.terms))


def gripper_reaction(model, state, Q=None) -> np.ndarray:
    """The generalized force the prescribed coordinates exert on the yarn, ``(M a - Q)_p``
    ``(n_prescribed,)`` [N, N m], at ``state`` (its ``acc`` the free coordinates'
    acceleration); zeros before the first step."""
    p = model.prescribed
    if p.size == 0 or state.acc is None:
        return np.zeros(p.size)
    if Q is None:
        aux = {"aux": state.aux} if model.aux_terms else {}
        Q = model.force(state.q, state.v, state.t, **aux)
    a_p = np.zeros(p.size)
    if state.ramping and model.drive.size:
        a_p[np.searchsorted(p, model.drive)] = state.drive_acc
    if model.carry[0].size:     # the ends held by bodies: their bodies' accelerations
        carried = (model.carry[0][:, None] + np.arange(3)).ravel()
        a_p[np.searchsorted(p, carried)] = model.carried(state.t, state.q.copy(), state.v.copy())
    cache = model.__dict__.setdefault("_budget_cache", {})
    if "M_pp" not in cache:
        cache["M_pp"] = model.M.tocsr()[p][:, p]
    # M_pf = M_fp^T (the model's coupling of the free and prescribed coordinates)
    return model.M_fp.T @ state.acc + cache["M_pp"] @ a_p - Q[p]


def gripper_power(model, state, Q=None) -> float:
    """Power [W] of the force the prescribed coordinates exert on the yarn,
    ``(M a - Q)_p . v_p`` (:func:`gripper_reaction`)."""
    if model.prescribed.size == 0 or state.acc is None:
        return 0.0
    return float(gripper_reaction(model, state, Q) @ state.v[model.prescribed])


def gripper_force(model, state, Q=None) -> np.ndarray:
    """``(3,)`` [N]: the force the gripper exerts on the yarn, the reaction on its node's
    position coordinates (zeros for a scene without a gripper or before the first step)."""
    end = model.scene.ends.gripper_end
    if end is None:
        return np.zeros(3)
    node = 0 if end == "start" else model.n_el
    pos = model.node_dof * node + np.arange(3)
    reaction = gripper_reaction(model, state, Q)
    return reaction[np.searchsorted(model.prescribed, pos)]


@dataclass
class EnergyBudget:
    """Running totals of a run: ``dissipated`` and ``work`` [J] since ``t = 0``.

    Call :meth:`start` with the initial state, :meth:`step` after every accepted step,
    and :meth:`jump` with the state before and the velocity after a jump of the
    gripper's velocity.
    """

    model: object
    dissipated: float = 0.0
    work: float = 0.0
    _t: float = 0.0
    _pd: float | None = None
    _pw: float | None = None

    def start(self, state) -> None:
        self._t = state.t
        self._pd = dissipation_power(self.model, state.q, state.v, state.t)
        self._pw = None

    def step(self, state) -> None:
        pd = dissipation_power(self.model, state.q, state.v, state.t)
        pw = gripper_power(self.model, state)
        h = state.t - self._t
        p0d = pd if self._pd is None else self._pd
        p0w = pw if self._pw is None else self._pw
        self.dissipated += 0.5 * h * (p0d + pd)
        self.work += 0.5 * h * (p0w + pw)
        self._t, self._pd, self._pw = state.t, pd, pw

    def jump(self, state, velocity) -> None:
        """The gripper's velocity jumps to ``velocity (3,)`` at ``state``: its kinetic
        energy change is work; the powers restart after it."""
        v = state.v.copy()
        v[self.model.drive] = velocity
        self.work += self.model.kinetic_energy(v) - self.model.kinetic_energy(state.v)
        self._pd = self._pw = None

    def snapshot(self, state) -> dict:
        """The budget's entries at ``state`` [J] (``energy`` of a snapshot)."""
        out = energy_parts(self.model, state.q, state.v)
        out.update(dissipated=float(self.dissipated), work=float(self.work))
        return out


def rigid_velocity(model, q, velocity, angular_velocity) -> np.ndarray:
    """The velocities ``(n_dof,)`` of a rigid motion of the yarn at ``q``: translation
    ``velocity (3,)`` [m/s] and rotation ``angular_velocity (3,)`` [rad/s] about its centre
    of mass; positions move with ``v + w x (r - c)``, every other 3-vector coordinate
    (gradients, directors) with ``w x e``."""
    w = np.asarray(angular_velocity, dtype=float)
    E = q.reshape(-1, 3)
    V = np.cross(w, E)
    c = centre_of_mass(model, q)
    s = model.node_dof
    pos = np.array([s * n // 3 for n in range(model.n_nodes)])
    V[pos] = np.asarray(velocity, dtype=float) + np.cross(w, E[pos] - c)
    return V.reshape(-1)
