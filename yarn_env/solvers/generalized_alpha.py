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
tridiagonal over the nodes), the whole iteration one compiled call
(:mod:`~yarn_env.solvers.ga_kernel`, block LU of :mod:`~yarn_env.linalg.block_lu`)
on the model's fused terms (:class:`~yarn_env.physics.fused.FusedTerms`): every
term of a model it steps has a compiled slot. Its rules
(``tests/reference_newton.py`` holds the same iteration in Python, with LAPACK's
band LU, as the reference the tests compare it with):

- the start is the last acceleration where the motion is smooth and the
  velocity-only prediction where the unresolved section modes make the
  acceleration history rough (:func:`~yarn_env.solvers.ga_kernel.ga_prepare`);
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
        if model.fused is None:
            names = [type(term).__name__ for term in model.terms if term.fused_slot is None]
            raise ValueError("generalized-alpha steps models whose terms all have a compiled "
                             f"slot (yarn_env.physics.fused.SLOTS); without one: {names}")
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

    def _needs_refresh(self, h) -> bool:
        return self._band_h != h or self._band_age >= self.jacobian_reuse

    def _solve(self, model, state, h):
        """The step's equations, their prediction and Newton's iteration as compiled calls
        (:func:`~yarn_env.solvers.ga_kernel.ga_prepare`, :func:`~yarn_env.solvers.ga_kernel.ga_newton`);
        returns ``(q, v, x, it)`` or raises ``_StepFailed``."""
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

    def _step(self, model, state, h):
        """One step of size ``h``; returns the new state or raises _StepFailed."""
        am, af = self.alpha_m, self.alpha_f
        q, v, x, it = self._solve(model, state, h)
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
