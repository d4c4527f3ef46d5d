"""Generalized-alpha's step control and Newton iteration in Python: the reference for
the compiled ones.

:class:`ReferenceGeneralizedAlpha` is :class:`~yarn_env.solvers.GeneralizedAlpha` with
its compiled advance (:mod:`yarn_env.solvers.ga_advance`, :mod:`yarn_env.solvers.ga_kernel`)
replaced by the same rules written as a Python loop on the model's term-by-term evaluation
(``Model.force``, ``Model.newton_matrix``) and LAPACK's band LU. ``tests/solvers/test_integrators.py``
checks that both take the same steps, corrections and factorizations to the same states.
The rules are documented once, in :mod:`yarn_env.solvers.generalized_alpha`.
"""
from __future__ import annotations

import numpy as np

from yarn_env.errors import BlowUpError, ConvergenceError
from yarn_env.physics.model import State
from yarn_env.solvers import GeneralizedAlpha, check_finite


class _StepFailed(Exception):
    def __init__(self, correction):
        self.correction = correction


class ReferenceGeneralizedAlpha(GeneralizedAlpha):
    """Generalized-alpha with the step control and Newton iteration in Python (slow; for tests)."""

    def reset(self):
        super().reset()
        self._band_h = None
        self._band_age = 0
        self._acc_prev = None
        self._acc_prev_t = None
        self._acc_prev_h = None
        self._v_drive = None

    def prepare(self, model, state):
        self._start(model, state)
        self._acc_prev = None
        self._v_drive = state.v[model.drive].copy()

    def _start(self, model, state):
        if self._model is not model:
            self._band_h = None
        super()._start(model, state)
        self._free = model.free_sel
        self._Q = np.empty(model.n_dof)

    def _needs_refresh(self, h) -> bool:
        return self._band_h != h or self._band_age >= self.jacobian_reuse

    def _restart(self, model, state):
        """The step control after a new advance: (halvings, growing start)
        (:mod:`yarn_env.solvers.generalized_alpha`: after a jump)."""
        v = state.v[model.drive]
        if self._v_drive is None or self._v_drive.shape != v.shape:
            return 0, False
        turn = float(np.linalg.norm(v - self._v_drive)) * self.dt / model.l
        if turn > self.jump_tol and self.start_h > 0.0:
            self._acc_prev = None
            return 0, True
        cuts = 0
        while turn > self.jump_tol and cuts < self.max_cuts // 2:
            turn /= 2
            cuts += 1
        return cuts, False

    def _step(self, model, state, h, euler):
        """One step of size ``h`` (backward Euler with ``euler``); returns the new state
        or raises _StepFailed."""
        am, af = self.alpha_m, self.alpha_f
        q, v, x, it = self._solve(model, state, h, euler)
        alg = x if euler else (af * state.acc - am * state.alg + (1 - af) * x) / (1 - am)
        self.newton_iterations += it
        self._band_age += 1
        if it > 4:
            self._band_age = self.jacobian_reuse  # refresh at the next step
        t1 = state.t + h
        ramp_over = state.ramping and t1 >= state.drive_until - 1e-12 * max(1.0, abs(state.drive_until))
        return State(t1, q, v, x,
                     model.advance_aux(state.q, state.aux, q, h) if model.aux_terms else state.aux,
                     alg,
                     np.zeros(3) if ramp_over else state.drive_acc,
                     -np.inf if ramp_over else state.drive_until,
                     state.drive_target)

    def advance(self, model, state, t_target, on_step=None, record=None):
        self._start(model, state)
        h_max = self.dt
        cuts, growing = self._restart(model, state)
        h = min(self.start_h if growing else h_max / 2 ** cuts, h_max, t_target - state.t)
        streak = 0
        while t_target - state.t > 1e-12 * max(1.0, abs(t_target)):
            remaining = t_target - state.t
            if state.ramping:
                remaining = min(remaining, state.drive_until - state.t)
            h_try = min(h, remaining)
            if remaining - h_try < 1e-9 * h_max:
                h_try = remaining
            try:
                new = self._step(model, state, h_try,
                                 growing and h_try < self.start_euler * h_max)
                try:
                    check_finite(model, new, self.steps + 1)
                except BlowUpError as blow:
                    raise BlowUpError(blow.quantity, blow.value, state.t, self.steps,
                                      state.q, state.v) from None
            except _StepFailed as fail:
                self.rejected += 1
                if growing:   # the start ends; halvings counted from dt
                    growing = False
                    cuts = int(np.ceil(np.log2(h_max / h_try) - 1e-9))
                cuts += 1
                if cuts > self.max_cuts:
                    raise ConvergenceError("Newton's method did not converge at the smallest step "
                                           f"h = {h_try:.3e} s", state.t, self.steps,
                                           fail.correction, state.q, state.v) from None
                h = h_try / 2
                self._band_h = None
                streak = 0
                continue
            self._acc_prev, self._acc_prev_t, self._acc_prev_h = state.acc, new.t, h_try
            self._v_drive = new.v[model.drive].copy()
            state.t, state.q, state.v = new.t, new.q, new.v
            state.acc, state.alg, state.aux = new.acc, new.alg, new.aux
            state.drive_acc, state.drive_until = new.drive_acc, new.drive_until
            self.steps += 1
            if record is not None:
                record.append(state)
            if on_step is not None:
                on_step(state)
            streak += 1
            if growing:
                h = min(h_max, h * self.start_grow)
                streak = 0
                if h >= h_max:
                    growing, cuts = False, 0
            elif h < h_max and streak >= self.grow_after:
                cuts = max(0, cuts - 1)
                h = min(h_max, 2 * h)
                streak = 0
        return True

    def _solve(self, model, state, h, euler):
        system = self._system(model, state, h, euler)
        mark = -h if euler else h   # the Newton matrices of the two schemes differ
        # the Newton matrices' axial forces start at the last accepted state
        model.newton_iterate(state.q, state.v, system.x_coast, system.cq, system.cv, 1,
                             **system.aux)
        try:
            x, it = self._newton(model, system, self._predict(model, system, state, h, euler),
                                 mark)
        finally:
            model.newton_iterate(state.q, state.v, system.x_coast, system.cq, system.cv, 0,
                                 **system.aux)
        q, v = system.at(x)
        return q, v, x, it

    def _refresh(self, model, system, x, h):
        """The Newton matrix at the iterate ``x`` of ``system`` for a step ``|h|``
        (``h < 0``: backward Euler)."""
        q, v = system.at(x)
        if h < 0:
            model.newton_matrix(self._band, q, v, system.t, 1.0, h * h, -h, **system.aux)
        else:
            bp = self.beta * (1 - self.alpha_f) / (1 - self.alpha_m)
            gp = self.gamma * (1 - self.alpha_f) / (1 - self.alpha_m)
            model.newton_matrix(self._band, q, v, system.t, 1.0, h * h * bp, h * gp,
                                **system.aux)
        if not self._band.factor():
            raise _StepFailed(np.inf)
        self._band_h = h
        self._band_age = 0
        self.factorizations += 1

    def _system(self, model, state, h, euler=False) -> "_StepSystem":
        """The step's equations in the unknown ``x = q''_{n+1}`` of the free coordinates
        (backward Euler with ``euler``: ``q_{n+1} = q_n + h v_{n+1}``, ``v_{n+1} = v_n + h x``)."""
        am, af, g, b = self.alpha_m, self.alpha_f, self.gamma, self.beta
        f = self._free
        hist = (af * state.acc - am * state.alg) / (1 - am)
        drift = (0.5 - b) * state.alg + b * hist
        aux = dict(aux=state.aux, q_n=state.q, h=h) if model.aux_terms else {}
        q = state.q.copy()
        v = state.v.copy()
        a_drive = model.advance_prescribed(state, q, v, h)
        if euler:
            return _StepSystem(model, f, q, v, state.t + h, q_base=state.q[f] + h * state.v[f],
                               v_base=state.v[f].copy(), cq=h * h, cv=h,
                               x_coast=np.zeros_like(state.acc),
                               inertia_p=model.M_fd @ a_drive if a_drive.any() else None,
                               out=self._Q, aux=aux)
        bp = b * (1 - af) / (1 - am)
        return _StepSystem(
            model, f, q, v, state.t + h,
            q_base=state.q[f] + h * state.v[f] + h * h * drift,
            v_base=state.v[f] + h * ((1 - g) * state.alg + g * hist),
            cq=h * h * bp, cv=h * g * (1 - af) / (1 - am),
            x_coast=drift * (-1.0 / bp),
            inertia_p=model.M_fd @ a_drive if a_drive.any() else None, out=self._Q, aux=aux)

    def _predict(self, model, system, state, h, euler=False) -> np.ndarray:
        """Start of Newton: the last acceleration where the motion is smooth,
        else the ``x`` that moves the free coordinates at their velocity.

        ``x_a = a_n`` (constant acceleration) is off by about ``|a_n - a_{n-1}|``,
        ``x_v`` (``q_{n+1} = q_n + h v_n``) by about ``|a_n - x_v|`` (2-norms);
        ``x_a`` is taken when its estimate is below ``predict_ratio`` times the
        other. In a whipping yarn the section gradients ``r_y, r_z`` carry
        modes near 1e4-1e6 rad/s that the step does not resolve; their
        accelerations alternate from step to step and, extrapolated, put strain
        rates of 10 1/s into the yarn: a viscous stress of 1e9 Pa (1e6 Pa in the
        solution) whose geometric stiffness makes the first Newton matrix
        indefinite. ``x_v`` is the limit of the scheme for those modes. The
        Newton matrix is built here, at the prediction, when the step needs one.
        The backward Euler steps start from their coasting ``x = 0``.
        """
        x = system.x_coast if euler else self._start_value(system, state, h)
        mark = -h if euler else h
        if self._needs_refresh(mark):
            self._refresh(model, system, x, mark)
        return x

    def _start_value(self, system, state, h) -> np.ndarray:
        """The prediction of :meth:`_predict`, without the Newton matrix."""
        x = system.x_coast
        if self._acc_prev is not None and abs(self._acc_prev_t - state.t) <= 1e-9 * h:
            d_a = (state.acc - self._acc_prev) * (h / self._acc_prev_h)
            d_v = state.acc - x
            if d_a @ d_a < self.predict_ratio ** 2 * (d_v @ d_v):
                x = state.acc
        return x

    def _newton(self, model, system, x, h):
        """Newton on ``x`` from the prediction; returns (x, iterations) or raises _StepFailed.

        The Jacobian is rebuilt at the current iterate after a limited
        correction and whenever the one in hand contracts the corrections too
        slowly (:meth:`_slow`), unless the correction in hand ends the iteration
        (:meth:`_converged`): Newton is full where the step is hard and
        modified where it is easy. A correction larger than ``max_correction``
        is limited (:meth:`_limit`). The iterate has converged when a
        correction is at most ``newton_tol`` [m, -]. Neither the residual nor a
        contraction estimate decides: the residual's entries span thirteen
        orders of magnitude (axial viscous forces to section moments) and grow
        near the solution of a whipping step while the iterate converges; the
        estimate ``corr theta / (1 - theta)`` from two corrections accepts
        iterates 100-1000 times off when the Jacobian changes along the
        iteration (found by a fresh Newton correction after acceptance).
        """
        r = system.residual(x)
        dx, corr = self._correction(system, r)
        prev = np.inf
        for it in range(1, self.max_iter + 1):
            if self._converged(corr, prev):
                return x - dx, it
            prev = corr
            limited = corr > self.max_correction
            if limited:
                dx = self._limit(system, r, dx, corr)
            model.newton_iterate(*system.at(x), dx, system.cq, system.cv, 2, **system.aux)
            x = x - dx
            r = system.residual(x)
            if not limited:
                dx_new, corr_new = self._correction(system, r)
            if limited or (self._slow(corr_new, corr, self.max_iter - it)
                           and not self._converged(corr_new, corr)):
                self._refresh(model, system, x, h)
                dx_new, corr_new = self._correction(system, r)
            dx, corr = dx_new, corr_new
        if self._converged(corr, prev):
            return x - dx, self.max_iter
        raise _StepFailed(corr)

    def _slow(self, corr, prev, left) -> bool:
        """Whether the Jacobian in hand contracts the corrections (``prev`` to
        ``corr``) too slowly: by less than ``theta_refresh``, or too slowly to
        reach ``newton_tol`` in the ``left`` iterations."""
        theta = corr / prev
        return theta > self.theta_refresh or corr * theta ** left > self.newton_tol

    def _converged(self, corr, prev) -> bool:
        """Whether the correction ``corr`` [m, -] ends the iteration (``prev``: the one before).

        ``corr <= newton_tol``, or round-off: within ``10 newton_tol`` a
        correction that no longer halves cannot be improved on (the residual's
        rounding, amplified by the soft section modes, sets a floor that a
        tight ``newton_tol`` can reach).
        """
        return corr <= self.newton_tol or (corr <= 10.0 * self.newton_tol and corr > 0.5 * prev)

    def _limit(self, system, r, dx, corr):
        """A correction of at most ``max_correction`` [m, -] for the residual ``r``.

        A linearized rotation of a gradient by more than a few degrees
        stretches it, and the stiff section modes answer. The Newton matrix is
        shifted by ``mu J_ii`` (Levenberg-Marquardt), ``mu`` growing tenfold
        from ``lm_mu0``, until the correction fits: the shift shortens the
        nearly singular directions (the spin of a free end's section) and keeps
        the well-determined ones at their Newton values. A correction that
        still does not fit is scaled down. The band is left with a shifted
        factorization; the caller rebuilds it.
        """
        band = self._band
        diag = band.ab[band.off].copy()
        mu = self.lm_mu0
        try:
            for _ in range(self.lm_tries):
                band.ab[band.off] = diag * (1.0 + mu)
                if not band.factor():
                    break
                dx, corr = self._correction(system, r)
                if corr <= self.max_correction:
                    return dx
                mu *= 10.0
        finally:
            band.ab[band.off] = diag
        return dx * (self.max_correction / corr)

    def _correction(self, system, r):
        """Newton correction of ``x`` for residual ``r`` and its size in coordinates [m, -]."""
        dx = self._band.solve(r)
        corr = system.cq * float(np.max(np.abs(dx)))
        if not np.isfinite(corr):
            raise _StepFailed(corr)
        return dx, corr


class _StepSystem:
    """The equations of one step: ``r(x) = M x - Q(q(x), v(x)) (+ drive inertia)`` on the
    free coordinates, with ``q = q_base + cq x``, ``v = v_base + cv x``.

    ``q, v`` are full-size work arrays that hold the prescribed coordinates at
    the end of the step; ``cq`` [s^2] and ``cv`` [s] are ``h^2 beta'`` and
    ``h gamma'``; ``x_coast`` is the ``x`` with ``q_{n+1} = q_n + h v_n``; ``aux`` the
    internal variables of the step (``aux, q_n, h`` of ``Model.force``; empty for a model
    without them).
    """

    def __init__(self, model, free, q, v, t, q_base, v_base, cq, cv, x_coast, inertia_p, out,
                 aux):
        self.model, self.free, self.q, self.v, self.t = model, free, q, v, t
        self.q_base, self.v_base, self.cq, self.cv = q_base, v_base, cq, cv
        self.x_coast = x_coast
        self.inertia_p = inertia_p
        self.aux = aux
        self._Q = out
        # views into q, v when the free coordinates are a slice (the usual case)
        self._views = (q[free], v[free]) if isinstance(free, slice) else None

    def at(self, x):
        """``q, v`` (the work arrays) at the iterate ``x``."""
        if self._views is None:
            self.q[self.free] = self.q_base + self.cq * x
            self.v[self.free] = self.v_base + self.cv * x
        else:
            qf, vf = self._views
            np.multiply(x, self.cq, out=qf)
            qf += self.q_base
            np.multiply(x, self.cv, out=vf)
            vf += self.v_base
        return self.q, self.v

    def residual(self, x) -> np.ndarray:
        """``r(x)`` [N, N m] on the free coordinates."""
        q, v = self.at(x)
        self.model.force(q, v, self.t, out=self._Q, **self.aux)
        r = self.model.mass.matvec(x) - self._Q[self.free]
        if self.inertia_p is not None:
            r += self.inertia_p
        return r
