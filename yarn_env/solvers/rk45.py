"""Explicit Dormand-Prince RK45 (scipy's ``solve_ivp``), the paper's ODE45.

The baseline the paper used. The cross-section modes of the fully
parameterized element sit near 1e6 rad/s, so the step control of an explicit
method is held to microseconds: use it on short horizons only.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import BlowUpError
from .base import Integrator, check_finite


class RK45(Integrator):
    """Adaptive explicit RK45 on ``y = [q_f, v_f]``.

    Parameters
    ----------
    rtol, atol : float
        scipy's tolerances.
    max_step : float [s]
    """

    name = "rk45"
    order = 5

    def __init__(self, rtol=1e-6, atol=1e-9, max_step=1e-3):
        super().__init__()
        self.rtol = float(rtol)
        self.atol = float(atol)
        self.max_step = float(max_step)
        self.nfev = 0

    def advance(self, model, state, t_target, on_step=None):
        if state.ramping and state.drive_until < t_target:
            self._advance(model, state, state.drive_until, on_step)
        self._advance(model, state, t_target, on_step)

    def _advance(self, model, state, t_target, on_step=None):
        f, p = model.free, model.prescribed
        nf = f.size
        t0 = state.t
        q_p0 = state.q[p].copy()
        v_p = state.v[p].copy()
        q = state.q.copy()
        v = state.v.copy()
        Q = np.empty(model.n_dof)
        na = state.aux.size
        ramp = state.ramping
        a_d = state.drive_acc.copy() if ramp else np.zeros(3)
        inertia_p = model.M_fd @ a_d if ramp else None
        vd0 = state.v[model.drive].copy()
        qd0 = state.q[model.drive].copy()

        def rhs(t, y):
            q[f] = y[:nf]
            v[f] = y[nf:2 * nf]
            q[p] = q_p0 + (t - t0) * v_p
            if ramp:
                q[model.drive] = qd0 + (t - t0) * vd0 + 0.5 * (t - t0) ** 2 * a_d
                v[model.drive] = vd0 + (t - t0) * a_d
            dy = np.empty_like(y)
            if na:
                aux = y[2 * nf:]
                model.use_aux(aux)
                dy[2 * nf:] = model.aux_rate(q, aux)
            model.force(q, v, t, out=Q)
            dy[:nf] = y[nf:2 * nf]
            rhs_f = Q[f] if inertia_p is None else Q[f] - inertia_p
            dy[nf:2 * nf] = model.mass.solve(rhs_f)
            return dy

        y0 = np.concatenate([state.q[f], state.v[f], state.aux])
        if t_target <= t0:
            return
        sol = solve_ivp(rhs, (t0, t_target), y0, method="RK45", rtol=self.rtol, atol=self.atol,
                        max_step=self.max_step)
        self.nfev += sol.nfev
        if not sol.success:
            raise BlowUpError("RK45 step size (" + sol.message + ")", float("nan"), t0,
                              self.steps, state.q, state.v)
        self.steps += sol.t.size - 1
        state.t = float(t_target)
        state.q[f] = sol.y[:nf, -1]
        state.v[f] = sol.y[nf:2 * nf, -1]
        state.aux = sol.y[2 * nf:, -1].copy()
        model.use_aux(state.aux)
        state.q[p] = q_p0 + (t_target - t0) * v_p
        if ramp:
            dt_ = t_target - t0
            state.q[model.drive] = qd0 + dt_ * vd0 + 0.5 * dt_**2 * a_d
            state.v[model.drive] = vd0 + dt_ * a_d
            if t_target >= state.drive_until - 1e-12:
                state.v[model.drive] = state.drive_target
                state.drive_acc = np.zeros(3)
                state.drive_until = -np.inf
        state.acc = None
        check_finite(model, state, self.steps)
        if on_step is not None:
            on_step(state)
