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
analytic Jacobian ``M + h gamma' C + h^2 beta' K`` (a band matrix; block
tridiagonal over the nodes). For a model of standard terms the whole step is
one compiled call (:mod:`~yarn_env.solvers.ga_kernel`, block LU of
:mod:`~yarn_env.linalg.block_lu`); otherwise the Python loop below runs with LAPACK's
band LU. The rules are the same:

- the start is the last acceleration where the motion is smooth and the
  velocity-only prediction where the unresolved section modes make the
  acceleration history rough (:meth:`GeneralizedAlpha._predict`);
- the Jacobian is rebuilt at the current iterate whenever the one in hand
  contracts the corrections too slowly (full Newton where the step is hard,
  modified Newton where it is easy), and it may serve several steps
  (``jacobian_reuse``);
- a correction beyond ``max_correction`` is shortened by a
  Levenberg-Marquardt shift of the Newton matrix;
- the iteration has converged when a correction is at most ``newton_tol``
  in coordinate units.

A step whose Newton iteration does not converge in ``max_iter`` corrections
(or turns non-finite) is rejected and halved, and the step grows back after
``grow_after`` accepted steps; below ``dt / 2^max_cuts`` a
:class:`~yarn_env.errors.ConvergenceError` is raised. After a jump of the
gripper's velocity the step also starts small (``jump_tol``).
"""
from __future__ import annotations

import logging

import numpy as np

from ..linalg.block_lu import Factors
from ..errors import BlowUpError, ConvergenceError
from ..physics.fused import fused_residual
from ..physics.model import State
from .base import Integrator, check_finite
from .ga_kernel import ga_newton, ga_prepare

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
        Tolerance on the last Newton correction, in coordinate units (m for
        positions, - for gradients).
    max_iter : int
        Newton corrections per attempt.
    jacobian_reuse : int
        Steps a factorization may serve (1: refresh every step).
    max_cuts : int
        Halvings of the step allowed before giving up.

    Attributes
    ----------
    theta_refresh : float
        Contraction of the corrections up to which the Jacobian in hand is kept.
    max_correction : float [m, -]
        Largest Newton correction taken as it is.
    lm_mu0, lm_tries : float, int
        First relative shift of the Levenberg-Marquardt limit and its tenfold steps.
    predict_ratio : float
        How much closer the constant-acceleration start must be estimated to be.
    jump_tol : float [-]
        Turn of the gripper's element per step allowed after a velocity jump.
    grow_after : int
        Accepted steps before a shortened step doubles again.
    compiled : bool
        Run the Newton iteration as one compiled call
        (:mod:`~yarn_env.solvers.ga_kernel`) where the model's terms allow
        it (:attr:`~yarn_env.physics.model.Model.fused`), with a block-tridiagonal LU
        (:mod:`~yarn_env.linalg.block_lu`); False: the Python loop of :meth:`_newton`
        (same rules, LAPACK's band LU).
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
        self.max_correction = 0.1
        self.lm_mu0 = 1e-6
        self.lm_tries = 6
        self.predict_ratio = 0.1
        self.jump_tol = 0.01
        self.grow_after = 3
        self.compiled = True
        self.reset()

    def reset(self):
        super().reset()
        self._band = None
        self._band_h = None
        self._band_age = 0
        self._model = None
        self.newton_iterations = 0
        self.factorizations = 0
        self._acc_prev = None
        self._acc_prev_t = None
        self._acc_prev_h = None
        self._v_drive = None

    # ------------------------------------------------------------------
    def prepare(self, model, state):
        self._start(model, state)
        self._acc_prev = None
        self._v_drive = state.v[model.drive].copy()

    def _restart_cuts(self, model, state) -> int:
        """Halvings of the step after a jump of the gripper's velocity (0 without one).

        The free coordinates keep their velocities through the jump ``dv``
        [m/s] (:meth:`~yarn_env.physics.model.Model.set_drive_velocity`), so the
        element at the gripper turns by about ``|dv| h / l`` [-] in the first
        step and a kink runs into the yarn. The step starts small enough for
        that to stay below ``jump_tol`` (at most ``max_cuts // 2`` halvings) and
        grows back as after a rejected step.
        """
        v = state.v[model.drive]
        if self._v_drive is None or self._v_drive.shape != v.shape:
            return 0
        turn = float(np.linalg.norm(v - self._v_drive)) * self.dt / model.l
        cuts = 0
        while turn > self.jump_tol and cuts < self.max_cuts // 2:
            turn /= 2
            cuts += 1
        return cuts

    def _start(self, model, state):
        if self._model is not model:
            self._model = model
            self._band = model.new_band()
            self._band_h = None
            self._free = model.free_sel
            self._Q = np.empty(model.n_dof)
            n = self._band.n
            self._factors = Factors(model.free_index, model.n_nodes).arrays
            self._work = np.zeros((6, n))
            # writable like the arrays they stand for: a read-only array is another
            # numba type and would compile the step kernels twice
            self._no_inertia = np.zeros(n)
            self._no_history = np.zeros(0)
            self._stats = np.zeros(2)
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

    def _system(self, model, state, h) -> "_StepSystem":
        """The step's equations in the unknown ``x = q''_{n+1}`` of the free coordinates."""
        am, af, g, b = self.alpha_m, self.alpha_f, self.gamma, self.beta
        f = self._free
        hist = (af * state.acc - am * state.alg) / (1 - am)
        drift = (0.5 - b) * state.alg + b * hist
        if model.aux_terms:
            model.begin_step(state.q, state.aux, h)
        q = state.q.copy()
        v = state.v.copy()
        a_drive = model.advance_prescribed(state, q, v, h)
        bp = b * (1 - af) / (1 - am)
        return _StepSystem(
            model, f, q, v, state.t + h,
            q_base=state.q[f] + h * state.v[f] + h * h * drift,
            v_base=state.v[f] + h * ((1 - g) * state.alg + g * hist),
            cq=h * h * bp, cv=h * g * (1 - af) / (1 - am),
            x_coast=drift * (-1.0 / bp),
            inertia_p=model.M_fd @ a_drive if a_drive.any() else None, out=self._Q)

    def _predict(self, model, system, state, h) -> np.ndarray:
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
        """
        x = self._start_value(system, state, h)
        if self._needs_refresh(h):
            self._refresh(model, *system.at(x), system.t, h)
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

    def _needs_refresh(self, h) -> bool:
        return self._band_h != h or self._band_age >= self.jacobian_reuse

    def _step_compiled(self, model, state, h):
        """:meth:`_system`, :meth:`_predict` and :meth:`_newton` as compiled calls
        (:mod:`~yarn_env.solvers.ga_kernel`); returns ``(q, v, x, it)``."""
        am, af, g, b = self.alpha_m, self.alpha_f, self.gamma, self.beta
        if model.aux_terms:
            model.begin_step(state.q, state.aux, h)
        q = state.q.copy()
        v = state.v.copy()
        a_drive = model.advance_prescribed(state, q, v, h)
        band, fused, w = self._band, model.fused, self._work
        inertia = model.M_fd @ a_drive if a_drive.any() else self._no_inertia
        use_prev = self._acc_prev is not None and abs(self._acc_prev_t - state.t) <= 1e-9 * h
        x = np.empty(band.n)
        ga_prepare(state.q, state.v, state.acc, state.alg,
                   self._acc_prev if use_prev else self._no_history,
                   h / self._acc_prev_h if use_prev else 0.0, self.predict_ratio, h,
                   am, af, g, b, model.free, w[4], w[5], x)
        bp = b * (1 - af) / (1 - am)
        it = ga_newton(x, model.free, q, v, w[4], w[5], h * h * bp, h * g * (1 - af) / (1 - am),
                       inertia, model.mass.ab, model.mass.off, fused.data(), band.ab, band.kl,
                       band.ku, band.free_index, self._factors, w, fused._ke_all, fused._ke,
                       self._Q, self._needs_refresh(h), self.max_iter, self.newton_tol,
                       self.max_correction, self.theta_refresh, self.lm_mu0, self.lm_tries,
                       self._stats)
        made = int(self._stats[0])
        if made:
            self.factorizations += made
            self._band_h = h
            self._band_age = 0
        if it == 0:
            raise _StepFailed(float(self._stats[1]))
        return q, v, x, it

    def _newton(self, model, system, x, h):
        """Newton on ``x`` from the prediction; returns (x, iterations) or raises _StepFailed.

        The Jacobian is rebuilt at the current iterate after a limited
        correction and whenever the one in hand contracts the corrections too
        slowly (:meth:`_slow`): Newton is full where the step is hard and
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
            x = x - dx
            r = system.residual(x)
            if not limited:
                dx_new, corr_new = self._correction(system, r)
            if limited or self._slow(corr_new, corr, self.max_iter - it):
                self._refresh(model, *system.at(x), system.t, h)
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

    def _step(self, model, state, h):
        """One step of size ``h``; returns the new state or raises _StepFailed."""
        am, af = self.alpha_m, self.alpha_f
        if self.compiled and model.fused is not None:
            q, v, x, it = self._step_compiled(model, state, h)
        else:
            system = self._system(model, state, h)
            x, it = self._newton(model, system, self._predict(model, system, state, h), h)
            q, v = system.at(x)
        alg = (af * state.acc - am * state.alg + (1 - af) * x) / (1 - am)
        self.newton_iterations += it
        self._band_age += 1
        if it > 4:
            self._band_age = self.jacobian_reuse  # refresh at the next step
        t1 = state.t + h
        ramp_over = state.ramping and t1 >= state.drive_until - 1e-12 * max(1.0, abs(state.drive_until))
        return State(t1, q, v, x,
                     model.end_step(q, state.aux) if model.aux_terms else state.aux, alg,
                     np.zeros(3) if ramp_over else state.drive_acc,
                     -np.inf if ramp_over else state.drive_until,
                     state.drive_target)

    def advance(self, model, state, t_target, on_step=None):
        self._start(model, state)
        h_max = self.dt
        cuts = self._restart_cuts(model, state)
        h = min(h_max / 2 ** cuts, t_target - state.t)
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
            self._acc_prev, self._acc_prev_t, self._acc_prev_h = state.acc, new.t, h_try
            self._v_drive = new.v[model.drive].copy()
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


_ZEROS: dict[int, np.ndarray] = {}


def _zeros(n: int) -> np.ndarray:
    """A shared read-only zero vector of length ``n``."""
    z = _ZEROS.get(n)
    if z is None:
        z = _ZEROS[n] = np.zeros(n)
        z.flags.writeable = False
    return z


class _StepSystem:
    """The equations of one step: ``r(x) = M x - Q(q(x), v(x)) (+ drive inertia)`` on the
    free coordinates, with ``q = q_base + cq x``, ``v = v_base + cv x``.

    ``q, v`` are full-size work arrays that hold the prescribed coordinates at
    the end of the step; ``cq`` [s^2] and ``cv`` [s] are ``h^2 beta'`` and
    ``h gamma'``; ``x_coast`` is the ``x`` with ``q_{n+1} = q_n + h v_n``.
    """

    def __init__(self, model, free, q, v, t, q_base, v_base, cq, cv, x_coast, inertia_p, out):
        self.model, self.free, self.q, self.v, self.t = model, free, q, v, t
        self.q_base, self.v_base, self.cq, self.cv = q_base, v_base, cq, cv
        self.x_coast = x_coast
        self.inertia_p = inertia_p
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
        model = self.model
        if model.fused is not None:   # one compiled call (yarn_env.physics.fused)
            r = np.empty(x.size)
            inertia = self.inertia_p if self.inertia_p is not None else _zeros(x.size)
            fused_residual(x, model.free, self.q, self.v, self.q_base, self.v_base, self.cq,
                           self.cv, model.mass.ab, model.mass.off, inertia, self._Q, r,
                           model.fused.data())
            return r
        q, v = self.at(x)
        self.model.force(q, v, self.t, out=self._Q)
        r = self.model.mass.matvec(x) - self._Q[self.free]
        if self.inertia_p is not None:
            r += self.inertia_p
        return r
