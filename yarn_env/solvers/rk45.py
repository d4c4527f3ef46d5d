"""Explicit Dormand-Prince RK45 (scipy's ``RK45`` stepper), the paper's ODE45.

The baseline the paper used. The cross-section modes of the fully
parameterized element sit near 1e6 rad/s, so the step control of an explicit
method is held to microseconds: use it on short horizons only. Before a run
:meth:`RK45.check_horizon` estimates the stable step from the model's
eigenvalues (:func:`explicit_step_estimate`) and refuses a run that would take
more than :attr:`RK45.max_steps` steps (a viscous yarn: about 1e-10 s).
Only the state at the end of each advance is kept, so memory stays flat.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.integrate import RK45 as _DormandPrince

from ..errors import BlowUpError, SimulationError
from ..physics.kernels import prescribed_motion
from .base import Integrator, check_finite

#: the real-axis stability boundary of Dormand-Prince 5(4): stable for h |lambda| up to about 3.3
STABILITY_RADIUS = 3.3


def _rates(model, state):
    """``(dQ/dq, dQ/dv)`` on the free coordinates, each (n_free, n_free), by forward
    differences of :meth:`Model.force` (a one-off cost of ``2 n_free`` evaluations)."""
    f = model.free
    q, v = state.q.copy(), state.v.copy()
    Q0 = model.force(q, v, state.t, aux=state.aux)[f].copy()
    Q = np.empty(model.n_dof)
    n = f.size
    dq, dv = np.empty((n, n)), np.empty((n, n))
    for j, i in enumerate(f):
        for x, out in ((q, dq), (v, dv)):
            h = 1e-7 * max(1.0, abs(x[i]))
            old = x[i]
            x[i] = old + h
            model.force(q, v, state.t, out=Q, aux=state.aux)
            x[i] = old
            out[:, j] = (Q[f] - Q0) / h
    return dq, dv


def explicit_step_estimate(model, state) -> tuple[float, float]:
    """The largest stable RK45 step at ``state``.

    The free motion ``y = [q_f, v_f]`` has the Jacobian ``J = [[0, I], [M^-1
    dQ/dq, M^-1 dQ/dv]]``; Dormand-Prince is stable for ``h |lambda| <~ 3.3``.

    Returns
    -------
    (h, lam) : (float [s], float [1/s])
        ``h = 3.3 / lam``, ``lam`` the largest ``|lambda|`` of ``J``.
    """
    dq, dv = _rates(model, state)
    n = dq.shape[0]
    J = np.zeros((2 * n, 2 * n))
    J[:n, n:] = np.eye(n)
    M = model.mass.to_dense()
    J[n:, :n] = np.linalg.solve(M, dq)
    J[n:, n:] = np.linalg.solve(M, dv)
    if 2 * n <= 1200:
        lam = float(np.max(np.abs(np.linalg.eigvals(J))))
    else:  # pragma: no cover - large meshes: ARPACK for the largest eigenvalue only
        from scipy.sparse.linalg import eigs
        lam = float(np.max(np.abs(eigs(J, k=1, which="LM", return_eigenvectors=False))))
    return STABILITY_RADIUS / max(lam, 1e-300), lam


class RK45(Integrator):
    """Adaptive explicit RK45 on ``y = [q_f, v_f]``.

    Parameters
    ----------
    rtol, atol : float
        scipy's tolerances.
    max_step : float [s]
    max_steps : int
        The most steps :meth:`check_horizon` lets a run take (1e6: about 12 minutes
        at 0.7 ms a step, Case 1's cost on 2 cores).
    """

    name = "rk45"
    order = 5
    reports_every_step = False

    def __init__(self, rtol=1e-6, atol=1e-9, max_step=1e-3, max_steps=1_000_000):
        super().__init__()
        self.rtol = float(rtol)
        self.atol = float(atol)
        self.max_step = float(max_step)
        self.max_steps = int(max_steps)
        self.nfev = 0

    def check_horizon(self, model, state, t_end: float) -> float:
        """Refuse (:class:`SimulationError`) a run to ``t_end`` [s] that needs more
        than ``max_steps`` stable steps; return the estimated step [s]."""
        h, lam = explicit_step_estimate(model, state)
        h = min(h, self.max_step)
        steps = (t_end - state.t) / h
        if steps > self.max_steps:
            Q = np.empty(model.n_dof)
            start = time.perf_counter()
            for _ in range(5):
                model.force(state.q, state.v, state.t, out=Q, aux=state.aux)
            per_step = 7 * (time.perf_counter() - start) / 5   # 6-7 evaluations a step
            raise SimulationError(
                f"rk45: the stiffest mode of this model (|lambda| = {lam:.2g} 1/s) holds the "
                f"explicit step to about {h:.2g} s, so {t_end - state.t:g} s needs about "
                f"{steps:.2g} steps (about {steps * per_step / 3600:.2g} h here; the limit is "
                f"{self.max_steps:.0e}); use solver.integrator = \"generalized-alpha\" (implicit, "
                "steps of solver.dt) or a much shorter run.t_end", state.t, self.steps)
        return h

    def advance(self, model, state, t_target, on_step=None, record=None):
        """See :meth:`Integrator.advance`; ``record`` needs room for two steps (the
        end of a ramp and the target)."""
        if record is not None:
            if record.capacity - record.n < 2:
                raise ValueError("rk45 writes up to two steps per advance: clear the record")
            report = on_step

            def on_step(s):
                record.append(s)
                if report is not None:
                    report(s)
        if state.ramping and state.drive_until < t_target:
            self._advance(model, state, state.drive_until, on_step)
        self._advance(model, state, t_target, on_step)
        return True

    def _advance(self, model, state, t_target, on_step=None):
        f, p = model.free, model.prescribed
        nf = f.size
        t0 = state.t
        q = state.q.copy()
        v = state.v.copy()
        Q = np.empty(model.n_dof)
        na = state.aux.size
        ramp = state.ramping
        a_d = np.array(state.drive_acc, dtype=float) if ramp else np.zeros(3)
        target = np.array(state.drive_target, dtype=float)
        until = float(state.drive_until)
        inertia_p = model.M_fd @ a_d if ramp else None
        q0, v0 = state.q.copy(), state.v.copy()
        carry_acc = np.zeros(3 * model.carry[0].size)   # no end is held by a body here

        def prescribed(tau, q, v):
            """The prescribed coordinates ``tau`` [s] into the advance (the gripper-ramp rule)."""
            prescribed_motion(q0, v0, p, model.drive, a_d, target, t0, tau, until, q, v,
                              model.carry, carry_acc)

        def rhs(t, y):
            q[f] = y[:nf]
            v[f] = y[nf:2 * nf]
            prescribed(t - t0, q, v)
            dy = np.empty_like(y)
            aux = y[2 * nf:]
            if na:
                dy[2 * nf:] = model.aux_rate(q, aux)
            model.force(q, v, t, out=Q, aux=aux)
            dy[:nf] = y[nf:2 * nf]
            rhs_f = Q[f] if inertia_p is None else Q[f] - inertia_p
            dy[nf:2 * nf] = model.mass.solve(rhs_f)
            return dy

        y0 = np.concatenate([state.q[f], state.v[f], state.aux])
        if t_target <= t0:
            return
        # the stepper keeps only its current state (solve_ivp would keep every step)
        solver = _DormandPrince(rhs, t0, y0, t_target, rtol=self.rtol, atol=self.atol,
                                max_step=self.max_step)
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                self.nfev += solver.nfev
                raise BlowUpError("RK45 step size (" + str(message) + ")", float("nan"), solver.t,
                                  self.steps, state.q, state.v)
            self.steps += 1
        self.nfev += solver.nfev
        y = solver.y
        state.t = float(t_target)
        state.q[f] = y[:nf]
        state.v[f] = y[nf:2 * nf]
        state.aux = y[2 * nf:].copy()
        prescribed(t_target - t0, state.q, state.v)
        if ramp and t_target >= until - 1e-12 * max(1.0, abs(until)):
            state.drive_acc = np.zeros(3)
            state.drive_until = -np.inf
        state.acc = None
        check_finite(model, state, self.steps)
        if on_step is not None:
            on_step(state)
