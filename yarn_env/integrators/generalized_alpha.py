"""Implicit generalized-alpha integrator (Chung & Hulbert 1993).

The form of Arnold & Bruls (2007) is used: equilibrium is enforced at the end
of the step, ``M q''_{n+1} = Q(q_{n+1}, v_{n+1}, t_{n+1})``, and an
algorithmic acceleration ``a`` carries the numerical damping::

    q_{n+1} = q_n + h v_n + h^2 (1/2 - beta) a_n + h^2 beta a_{n+1}
    v_{n+1} = v_n + h (1 - gamma) a_n + h gamma a_{n+1}
    (1 - alpha_m) a_{n+1} + alpha_m a_n = (1 - alpha_f) q''_{n+1} + alpha_f q''_n

with ``alpha_m = (2 rho - 1)/(rho + 1)``, ``alpha_f = rho/(rho + 1)``,
``gamma = 1/2 + alpha_f - alpha_m``, ``beta = (gamma + 1/2)^2 / 4``: second
order, unconditionally stable for linear problems, and damping frequencies
far above ``1/h`` by the factor ``rho_inf`` per step.

The nonlinear step is solved by Newton's method on ``q''_{n+1}`` with the
analytic Jacobian ``M + h gamma' C + h^2 beta' K`` factorized as a band
matrix. The factorization is reused over steps while Newton converges fast
(modified Newton); a slow or diverging iteration first refreshes it, then
halves the step; below ``dt / 2^max_cuts`` a
:class:`~yarn_env.errors.ConvergenceError` is raised.
"""
from __future__ import annotations

import logging

import numpy as np

from ..errors import BlowUpError, ConvergenceError
from ..model import State
from .base import Integrator, check_finite

log = logging.getLogger(__name__)


class _StepFailed(Exception):
    def __init__(self, correction):
        self.correction = correction


class GeneralizedAlpha(Integrator):
    """Generalized-alpha with Newton on the analytic band Jacobian.

    Parameters
    ----------
    dt : float [s]
        Nominal step.
    rho_inf : float in [0, 1]
        Spectral radius at infinite frequency.
    newton_tol : float
        Tolerance on the estimated error of the Newton iterate, in coordinate
        units (m for positions, - for gradients).
    max_iter : int
        Newton iterations per attempt.
    jacobian_reuse : int
        Steps a factorization may serve (1: refresh every step).
    max_cuts : int
        Halvings of the step allowed before giving up.
    """

    name = "generalized-alpha"
    order = 2

    def __init__(self, dt=1e-3, rho_inf=0.8, newton_tol=1e-8, max_iter=12, jacobian_reuse=20,
                 max_cuts=10):
        super().__init__()
        if not 0.0 <= rho_inf <= 1.0:
            raise ValueError(f"rho_inf = {rho_inf!r}: expected a value in [0, 1]")
        self.dt = float(dt)
        self.rho_inf = float(rho_inf)
        self.alpha_m = (2 * rho_inf - 1) / (rho_inf + 1)
        self.alpha_f = rho_inf / (rho_inf + 1)
        self.gamma = 0.5 + self.alpha_f - self.alpha_m
        self.beta = 0.25 * (self.gamma + 0.5) ** 2
        self.newton_tol = float(newton_tol)
        self.max_iter = int(max_iter)
        self.jacobian_reuse = int(jacobian_reuse)
        self.max_cuts = int(max_cuts)
        self.theta_refresh = 0.3
        self.max_correction = 0.02
        self.max_backtracks = 3
        self.grow_after = 3
        self.reset()

    def reset(self):
        super().reset()
        self._band = None
        self._band_h = None
        self._band_age = 0
        self._model = None
        self.newton_iterations = 0
        self.factorizations = 0

    # ------------------------------------------------------------------
    def prepare(self, model, state):
        self._start(model, state)

    def _start(self, model, state):
        if self._model is not model:
            self._model = model
            self._band = model.new_band()
            self._band_h = None
            self._free = model.free_sel
            self._Q = np.empty(model.n_dof)
        if state.acc is None:
            model.use_aux(state.aux)
            Q = model.force(state.q, state.v, state.t)
            state.acc = model.mass.solve(Q[model.free])
        if state.alg is None:
            state.alg = state.acc.copy()

    def _refresh(self, model, q, v, t, h):
        bp = self.beta * (1 - self.alpha_f) / (1 - self.alpha_m)
        gp = self.gamma * (1 - self.alpha_f) / (1 - self.alpha_m)
        model.newton_matrix(self._band, q, v, t, 1.0, h * h * bp, h * gp)
        if not self._band.factor():
            raise _StepFailed(np.inf)
        self._band_h = h
        self._band_age = 0
        self.factorizations += 1

    def _step(self, model, state, h):
        """One step of size ``h``; returns the new state or raises _StepFailed."""
        am, af, g, b = self.alpha_m, self.alpha_f, self.gamma, self.beta
        f = self._free
        bp = b * (1 - af) / (1 - am)
        gp = g * (1 - af) / (1 - am)
        acc_n, alg_n = state.acc, state.alg
        hist = (af * acc_n - am * alg_n) / (1 - am)
        q_base = state.q[f] + h * state.v[f] + h * h * ((0.5 - b) * alg_n + b * hist)
        v_base = state.v[f] + h * ((1 - g) * alg_n + g * hist)

        t1 = state.t + h
        if model.aux_terms:
            model.begin_step(state.q, state.aux, h)
        q = state.q.copy()
        v = state.v.copy()
        a_drive = model.advance_prescribed(state, q, v, h)
        inertia_p = model.M_fd @ a_drive if a_drive.any() else None
        x = acc_n.copy()            # predictor: the last acceleration
        Q = self._Q
        fresh = False
        if self._band_h != h or self._band_age >= self.jacobian_reuse:
            q[f] = q_base + h * h * bp * x
            v[f] = v_base + h * gp * x
            self._refresh(model, q, v, t1, h)
            fresh = True
        def residual(x):
            q[f] = q_base + h * h * bp * x
            v[f] = v_base + h * gp * x
            model.force(q, v, t1, out=Q)
            r = model.mass.matvec(x) - Q[f]
            if inertia_p is not None:
                r += inertia_p
            return r, float(np.max(np.abs(r)))

        r, r_norm = residual(x)
        prev = None
        it = 0
        while True:
            if not np.isfinite(r_norm):
                raise _StepFailed(np.inf)
            dx = self._band.solve(r)
            corr = h * h * bp * float(np.max(np.abs(dx)))
            if not np.isfinite(corr):
                raise _StepFailed(corr)
            if corr > self.max_correction:
                # damped Newton: a linearized rotation of a gradient beyond a
                # few degrees leaves the valley of the stiff section modes
                dx *= self.max_correction / corr
            theta = corr / prev if prev else None
            if corr <= self.newton_tol or (theta is not None and theta < 0.5
                                           and corr * theta / (1 - theta) <= self.newton_tol):
                x -= dx
                it += 1
                break
            # backtracking: the residual must not grow much (the soft
            # directions of a slender yarn make the full step overshoot)
            lam = 1.0
            for _ in range(self.max_backtracks + 1):
                x_new = x - lam * dx
                r_new, rn_new = residual(x_new)
                if rn_new <= 2.0 * r_norm:
                    break
                lam *= 0.5
            x, r, r_prev, r_norm = x_new, r_new, r_norm, rn_new
            it += 1
            growing = r_norm > 2.0 * r_prev
            if it >= self.max_iter or (fresh and growing):
                raise _StepFailed(corr)
            if (theta is not None and theta > self.theta_refresh) or growing or lam < 1.0:
                # slow convergence: a new Jacobian at the current iterate (full Newton)
                if not fresh or it > 1:
                    self._refresh(model, q, v, t1, h)
                    fresh = True
            prev = corr
        q[f] = q_base + h * h * bp * x
        v[f] = v_base + h * gp * x
        self.newton_iterations += it
        self._band_age += 1
        if it > 4:
            self._band_age = self.jacobian_reuse  # refresh at the next step
        ramp_over = state.ramping and t1 >= state.drive_until - 1e-12 * max(1.0, abs(state.drive_until))
        return State(t1, q, v, x,
                     model.end_step(q, state.aux) if model.aux_terms else state.aux,
                     (af * acc_n - am * alg_n + (1 - af) * x) / (1 - am),
                     np.zeros(3) if ramp_over else state.drive_acc,
                     -np.inf if ramp_over else state.drive_until,
                     state.drive_target)

    def advance(self, model, state, t_target, on_step=None):
        self._start(model, state)
        h_max = self.dt
        h = min(h_max, t_target - state.t)
        cuts = 0
        streak = 0
        while t_target - state.t > 1e-12 * max(1.0, abs(t_target)):
            remaining = t_target - state.t
            if state.ramping:
                remaining = min(remaining, state.drive_until - state.t)
            h_try = min(h, remaining)
            if remaining - h_try < 1e-9 * h_max:
                h_try = remaining
            try:
                new = self._step(model, state, h_try)
                try:
                    check_finite(model, new, self.steps + 1)
                except BlowUpError as blow:
                    # report the offending quantity with the last accepted state
                    raise BlowUpError(blow.quantity, blow.value, state.t, self.steps,
                                      state.q, state.v) from None
            except _StepFailed as fail:
                self.rejected += 1
                cuts += 1
                if cuts > self.max_cuts:
                    raise ConvergenceError("Newton's method did not converge at the smallest step "
                                           f"h = {h_try:.3e} s", state.t, self.steps,
                                           fail.correction, state.q, state.v) from None
                h = h_try / 2
                self._band_h = None
                streak = 0
                continue
            state.t, state.q, state.v = new.t, new.q, new.v
            state.acc, state.alg, state.aux = new.acc, new.alg, new.aux
            state.drive_acc, state.drive_until = new.drive_acc, new.drive_until
            self.steps += 1
            if on_step is not None:
                on_step(state)
            streak += 1
            if h < h_max and streak >= self.grow_after:
                # grow back only after a few accepted steps: doubling after every
                # success makes a hard phase reject every other try
                cuts = max(0, cuts - 1)
                h = min(h_max, 2 * h)
                streak = 0
