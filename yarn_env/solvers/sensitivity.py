"""Derivatives of a generalized-alpha trajectory with respect to the gripper's velocities.

Every accepted step solves ``R(x) = M_ff x + inertia - Q_f(q(x), v(x), t) = 0`` for the
acceleration ``x`` of the free coordinates, with ``q``, ``v`` linear in ``x`` and in the
state the step starts from (:mod:`~yarn_env.solvers.ga_kernel`; a backward Euler step of
the start after a jump has the same form with other coefficients). By the implicit
function theorem the step's derivative is one solve with the step's Jacobian
``J = M_ff - cq dQ_f/dq_f - cv dQ_f/dv_f``::

    J dx = dQ_f/dq dq_base + dQ_f/dv dv_base       (dq_base, dv_base: from the step's start)

so a tangent ``(dq, dv, dacc, dalg)`` per parameter, carried along the accepted steps of a
run, gives the derivative of the final state (forward mode: ``P`` parameters cost ``P``
right-hand sides of one factorization per step). The gripper's velocity enters through its
prescribed coordinates: their velocity derivative is the caller's (``dv_drive``), their
position derivative its integral over the steps (exact: between two commands the gripper
moves at a constant velocity).

``dQ/dq`` and ``dQ/dv`` are taken by central differences of the model's force, all nodes
of one colour at once (an element couples its two nodes only, so nodes three apart never
share a force entry: ``3 x (coordinates a node)`` evaluations a derivative and a sign): the
exact derivative of the discrete force to about 1e-8, contact and friction included, where
the Newton matrix of the step drops parts that do not pay in convergence (the rod's twist
Hessian, the damping's ``dQ/dq``, the mixed Newton's stresses).

Scope: generalized-alpha, a gripper whose velocity jumps (``gripper.ramp = 0``), no end
held by a body and no terms with internal variables; :func:`check_supported` says which
is missing. The trajectory is the one the step control chose; the derivative is that of
this sequence of steps (where a perturbation changes the step control's choices, the
run is not differentiable there).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ..errors import UsageError
from ..physics.model import node_coordinates

__all__ = ["TangentRun", "check_supported", "force_jacobians", "node_colours"]

#: central-difference steps of the coordinates and of the velocities (m or -, m/s)
FD_Q, FD_V = 1e-7, 1e-6


def check_supported(model, integrator) -> None:
    """Raise :class:`~yarn_env.errors.UsageError` naming what a tangent run cannot
    differentiate in ``model`` stepped by ``integrator``."""
    from .generalized_alpha import GeneralizedAlpha
    if not isinstance(integrator, GeneralizedAlpha):
        raise UsageError(f"solver.integrator = {integrator.name!r}: gradients need "
                         "'generalized-alpha' (the implicit step)")
    if model.aux_terms:
        names = [term.name for term, _ in model.aux_terms]
        raise UsageError(f"the terms {names} have internal variables: gradients are "
                         "taken for models without them")
    if model.carry is not None and model.carry[0].size:
        raise UsageError("[ends]: an end held by a body; gradients are taken for a "
                         "gripper and free, pinned or clamped ends")


def node_colours(model, n_colours: int = 3) -> list[np.ndarray]:
    """``n_colours`` lists of full coordinate indices, each with the same coordinate of every
    ``n_colours``-th node stacked as ``(coordinates a node, nodes of the colour)``."""
    per_node = np.array([node_coordinates(n, model.n_nodes, model.node_dof,
                                          model.element.extra_dof)
                         for n in range(model.n_nodes)])        # (n_nodes, k)
    return [per_node[c::n_colours].T for c in range(n_colours)]


def force_jacobians(model, q, v, t, colours=None):
    """``(dQ/dq, dQ/dv)`` of the free rows, each ``(n_free, n_dof)`` [N/m, N s/m], at
    ``q, v (n_dof,)``, time ``t`` [s], by coloured central differences."""
    colours = node_colours(model) if colours is None else colours
    free = model.free
    out = []
    for base, other, eps, which in ((q, v, FD_Q, 0), (v, q, FD_V, 1)):
        jac = np.zeros((free.size, model.n_dof))
        x = base.copy()
        for colour in colours:
            for idx in colour:                       # one coordinate of every node of a colour
                x[idx] = base[idx] + eps
                fp = (model.force(x, other, t) if which == 0 else model.force(other, x, t))[free]
                x[idx] = base[idx] - eps
                fm = (model.force(x, other, t) if which == 0 else model.force(other, x, t))[free]
                x[idx] = base[idx]
                d = (fp - fm) / (2.0 * eps)
                for j in idx:
                    rows = _neighbour_rows(model, j)
                    jac[rows, j] = d[rows]
        out.append(jac)
    return out[0], out[1]


def _neighbour_rows(model, j: int) -> np.ndarray:
    """Free rows that coordinate ``j`` can reach: the coordinates of its node and the two
    neighbours (cached on the model)."""
    cache = model.__dict__.setdefault("_tangent_rows", {})
    if j not in cache:
        nd, k, N = model.node_dof, model.element.extra_dof, model.n_nodes
        node = j // nd if j < nd * N else (j - nd * N) // k
        full = [c for m in (node - 1, node, node + 1) if 0 <= m < N
                for c in node_coordinates(m, N, nd, k)]
        rows = model.free_index[full]
        cache[j] = np.sort(rows[rows >= 0])
    return cache[j]


class TangentRun:
    """Tangents of a run's state with respect to ``P`` parameters, carried step by step.

    Call :meth:`start` with the initial state, then :meth:`step` after every accepted step
    (``integrator.advance(..., on_step=run.step)``), with :meth:`set_drive_rate` whenever
    the gripper's command changes.

    Attributes
    ----------
    dq, dv : (n_dof, P) derivatives of the coordinates and velocities [m or -, per parameter]
    dacc, dalg : (n_free, P) of the free coordinates' acceleration and algorithmic one
    steps : int, the steps carried
    """

    def __init__(self, model, integrator, n_params: int):
        check_supported(model, integrator)
        self.model, self.integrator, self.P = model, integrator, int(n_params)
        self.colours = node_colours(model)
        n, nf = model.n_dof, model.free.size
        self.dq, self.dv = np.zeros((n, self.P)), np.zeros((n, self.P))
        self.dacc, self.dalg = np.zeros((nf, self.P)), np.zeros((nf, self.P))
        self.dv_drive = np.zeros((model.drive.size, self.P))
        self._M_ff = model.M.toarray()[np.ix_(model.free, model.free)]
        self.steps = 0
        self._prev = None

    def start(self, state) -> None:
        """Start from ``state`` (its derivatives zero: the start does not depend on the
        parameters)."""
        if state.acc is None or state.alg is None:
            raise ValueError("start() needs a prepared state (integrator.prepare first)")
        self._prev = state.copy()

    def set_drive_rate(self, dv_drive) -> None:
        """The derivative ``(3, P)`` of the gripper's velocity [m/s per parameter] from now on."""
        dv_drive = np.asarray(dv_drive, dtype=float)
        if dv_drive.shape != self.dv_drive.shape:
            raise ValueError(f"dv_drive: shape {dv_drive.shape}, expected {self.dv_drive.shape}")
        self.dv_drive[...] = dv_drive
        self.dv[self.model.drive] = dv_drive

    def _kind(self, s1, h):
        """``(euler, cq, cv)``: whether the step of size ``h`` that ended in ``s1`` was a
        backward Euler step of the start (it sets ``alg = acc``), and its coefficients of
        ``x`` in ``q`` and ``v``."""
        ig = self.integrator
        am, af, g, b = ig.alpha_m, ig.alpha_f, ig.gamma, ig.beta
        euler = np.array_equal(s1.alg, s1.acc) and h < ig.start_euler * ig.dt * (1 + 1e-12)
        if euler:          # backward Euler: q1 = q0 + h v0 + h^2 x, v1 = v0 + h x
            return True, h * h, h
        return False, h * h * b * (1 - af) / (1 - am), h * g * (1 - af) / (1 - am)

    def step(self, state) -> None:
        """Carry the tangents over the accepted step that ended in ``state``."""
        s0, s1 = self._prev, state
        model, ig, f = self.model, self.integrator, self.model.free
        h = s1.t - s0.t
        euler, cq, cv = self._kind(s1, h)
        am, af, g, b = ig.alpha_m, ig.alpha_f, ig.gamma, ig.beta
        if euler:
            dq_base = self.dq[f] + h * self.dv[f]
            dv_base = self.dv[f].copy()
            q_base = s0.q[f] + h * s0.v[f]
            v_base = s0.v[f]
        else:
            hist = (af * self.dacc - am * self.dalg) / (1 - am)
            drift = (0.5 - b) * self.dalg + b * hist
            dq_base = self.dq[f] + h * self.dv[f] + h * h * drift
            dv_base = self.dv[f] + h * ((1 - g) * self.dalg + g * hist)
            hist0 = (af * s0.acc - am * s0.alg) / (1 - am)
            q_base = s0.q[f] + h * s0.v[f] + h * h * ((0.5 - b) * s0.alg + b * hist0)
            v_base = s0.v[f] + h * ((1 - g) * s0.alg + g * hist0)
        x = s1.acc
        # the recorded step must be a solution of the equations reconstructed here
        gap = max(np.abs(q_base + cq * x - s1.q[f]).max(), np.abs(v_base + cv * x - s1.v[f]).max())
        scale = max(1.0, np.abs(s1.q[f]).max())
        if gap > 1e-9 * scale + 1e-6 * ig.newton_tol:
            raise RuntimeError(f"step at t = {s1.t:.6g} s: the state is {gap:.3g} from the "
                               "generalized-alpha equations reconstructed for it")
        # the prescribed coordinates: the gripper moved at its commanded velocity
        d = model.drive
        self.dq[d] += h * self.dv_drive
        self.dv[d] = self.dv_drive
        Kq, Kv = force_jacobians(model, s1.q, s1.v, s1.t, self.colours)
        J = self._M_ff - cq * Kq[:, f] - cv * Kv[:, f]
        pres = model.prescribed
        rhs = (Kq[:, f] @ dq_base + Kv[:, f] @ dv_base
               + Kq[:, pres] @ self.dq[pres] + Kv[:, pres] @ self.dv[pres])
        dx = sla.solve(J, rhs, check_finite=False)
        self.dq[f] = dq_base + cq * dx
        self.dv[f] = dv_base + cv * dx
        if euler:
            self.dalg = dx.copy()
        else:
            self.dalg = (af * self.dacc - am * self.dalg + (1 - af) * dx) / (1 - am)
        self.dacc = dx
        self.steps += 1
        self._prev = state.copy()
