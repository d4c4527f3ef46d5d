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
  (``jacobian_reuse``); not where the correction in hand already ends the
  iteration (a correction that no longer halves within ``10 newton_tol``, the
  rounding floor below): under random actions that saves one matrix in 13, with
  the same corrections;
- the geometric parts of the Newton matrices (the axial force times the second
  derivative of the strain) take the stresses as iterates of their own, the
  mixed integration point Newton of Magisano, Leonetti & Garcea (2017): they start
  at the last accepted state and follow the linearized strains of the corrections
  (:func:`~yarn_env.physics.fused.fused_iterate`). The converged step is the
  same; what changes is the path. A prediction stretches a turning yarn by the
  square of its turn, and the stiff axial force of that stretch (12-292 N at the
  prediction against 0.0015-0.17 N at the solution, ``benchmarks/newton_mip.py`` on
  random-action steps of the piecing scene) made the exact Newton matrix a poor model
  of the step: 4-5 corrections where the mixed one needs 2;
- a correction beyond ``max_correction`` is shortened by a
  Levenberg-Marquardt shift of the Newton matrix;
- the iteration has converged when a correction is at most ``newton_tol``
  in coordinate units.

A step whose Newton iteration does not converge in ``max_iter`` corrections
(or turns non-finite) is rejected and halved, and the step grows back after
``grow_after`` accepted steps; below ``dt / 2^max_cuts`` a
:class:`~yarn_env.errors.ConvergenceError` is raised.

After a jump of the gripper's velocity (the gripper's element would turn by more
than ``jump_tol`` in a step of ``dt``) the step starts at ``start_h`` and grows by
``start_grow`` per accepted step up to ``dt``, and its steps below ``start_euler dt``
are backward Euler steps (``q_{n+1} = q_n + h v_{n+1}``, ``v_{n+1} = v_n + h q''_{n+1}``)
whose acceleration starts the generalized-alpha history (``alg = acc``). The jump
excites the yarn's viscous modes (axial and section, rates 1e6-1e8 1/s with the
paper's ``eta``), which relax within microseconds; generalized-alpha answers such a
mode with ``-rho_inf`` per step and moves the yarn by about ``h |dv| / (1 + rho_inf)``
where the exact motion does not move, backward Euler relaxes it in one step
(L-stable) and moves it by ``m / c |dv|``. With ``start_h = 0`` the step is
halved instead until the turn is below ``jump_tol``. A step that fails while the
start grows ends the start: the step is halved and grows back as after any
rejected step, its halvings counted from ``dt``. This step control
runs compiled as well (:func:`~yarn_env.solvers.ga_advance.ga_advance`): an
advance is one call, with no Python between the steps unless the caller asks to
see every step (``on_step``) or the model has terms with internal variables
(``Model.aux_terms``: Python prepares them for every attempt).
"""
from __future__ import annotations

import logging
from operator import attrgetter

import numpy as np

from ..linalg.block_lu import Factors
from ..errors import BlowUpError, ConvergenceError
from . import ga_advance as ga
from .base import MAX_GRADIENT, MAX_SPEED, Integrator, blow_up_quantity

log = logging.getLogger(__name__)

#: the attributes in the ``cfg`` struct of :mod:`~yarn_env.solvers.ga_advance` and their places
_CFG = ((ga.C_DT, "dt"), (ga.C_AM, "alpha_m"), (ga.C_AF, "alpha_f"), (ga.C_GAMMA, "gamma"),
        (ga.C_BETA, "beta"), (ga.C_TOL, "newton_tol"), (ga.C_MAX_CORR, "max_correction"),
        (ga.C_THETA, "theta_refresh"), (ga.C_LM_MU0, "lm_mu0"), (ga.C_PREDICT, "predict_ratio"),
        (ga.C_JUMP_TOL, "jump_tol"), (ga.C_MAX_ITER, "max_iter"), (ga.C_REUSE, "jacobian_reuse"),
        (ga.C_MAX_CUTS, "max_cuts"), (ga.C_LM_TRIES, "lm_tries"), (ga.C_GROW_AFTER, "grow_after"),
        (ga.C_START_H, "start_h"), (ga.C_START_GROW, "start_grow"), (ga.C_START_BE, "start_euler"))
_cfg_values = attrgetter(*(name for _, name in _CFG))
#: the state's arrays that the compiled step control updates in place
_STATE_ARRAYS = ("q", "v", "acc", "alg", "drive_acc", "drive_target")
_F8 = np.dtype(np.float64)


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
        Turn of the gripper's element in a step of ``dt`` above which a velocity
        jump starts the step small.
    start_h : float [s]
        First step after a velocity jump (0: halvings of ``dt`` to ``jump_tol``).
    start_grow : float
        Growth of the step per accepted step after a jump, up to ``dt``.
    start_euler : float
        The steps after a jump below ``start_euler dt`` are backward Euler steps.
    grow_after : int
        Accepted steps before a shortened step doubles again.
    newton_iterations, factorizations : int
        Newton corrections and Jacobian factorizations so far.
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
        self.start_h = 1e-5
        self.start_grow = 2.0
        self.start_euler = 0.5
        self._model = None
        self._cfg_key = None
        self.reset()

    def reset(self):
        super().reset()
        self.newton_iterations = 0
        self.factorizations = 0
        self._clk = np.zeros(ga.N_CLK)
        self._cnt = np.zeros(ga.N_CNT, dtype=np.int64)
        self._clk[ga.K_BAND_H] = np.nan   # no Jacobian in hand

    def _settings(self, model) -> np.ndarray:
        """The ``cfg`` struct of :mod:`~yarn_env.solvers.ga_advance` from the attributes
        (built again when one of them, the model's element length or a blow-up bound has
        changed value since the last call)."""
        key = (_cfg_values(self), model.l, MAX_SPEED, MAX_GRADIENT)
        if key != self._cfg_key:
            cfg = np.empty(ga.N_CFG)
            for (i, _), value in zip(_CFG, key[0]):
                cfg[i] = value
            cfg[ga.C_L], cfg[ga.C_MAX_SPEED], cfg[ga.C_MAX_GRAD] = key[1:]
            self._cfg, self._cfg_key = cfg, key
        return self._cfg

    # ------------------------------------------------------------------
    def releases_gil(self, model) -> bool:
        """True unless ``model`` has terms with internal variables (Python prepares them
        for every attempt): :func:`~yarn_env.solvers.ga_advance.ga_advance` runs
        without the GIL."""
        return not model.aux_terms

    def prepare(self, model, state):
        self._start(model, state)
        self._cnt[ga.N_HAS_PREV] = 0
        self._v_drive[:] = state.v[model.drive]
        self._cnt[ga.N_HAS_VDRIVE] = 1

    def _start(self, model, state):
        if model.fused is None:
            names = [type(term).__name__ for term in model.terms if term.fused_slot is None]
            raise ValueError("generalized-alpha steps models whose terms all have a compiled "
                             f"slot (yarn_env.physics.fused.SLOTS); without one: {names}")
        if self._model is not model:
            self._model = model
            band = model.new_band()
            self._band = band
            n, fused = band.n, model.fused
            self._sysm = (model.free, model.prescribed, model.drive, band.free_index,
                          model.mass.ab, model.mass.nonzeros(), np.ascontiguousarray(model.M_fd),
                          model.carry, model.M_fc, np.zeros(3 * model.carry[0].size))
            factors = Factors(model.free_index, model.n_nodes, model.block_offsets)
            self._lin = (band.ab, band.kl, band.ku, factors.arrays, fused._ke_all, fused._ke)
            self._wk = (np.zeros((6, n)), np.empty(model.n_dof), np.empty(model.n_dof),
                        np.empty(model.n_dof), np.empty(n), np.empty(n), np.zeros(n), np.zeros(2))
            self._acc_prev = np.zeros(n)
            self._v_drive = np.zeros(model.drive.size)
            self._no_record = (np.zeros(0), np.zeros((0, model.n_dof)), np.zeros((0, model.n_dof)))
            self._data = None if model.aux_terms else fused.data()
            self._clk[ga.K_BAND_H] = np.nan
            self._cnt[ga.N_HAS_PREV] = 0
            self._cnt[ga.N_HAS_VDRIVE] = 0
        if state.acc is None:
            Q = model.force(state.q, state.v, state.t, aux=state.aux)
            state.acc = model.mass.solve(Q[model.free])
        if state.alg is None:
            state.alg = state.acc.copy()

    def advance(self, model, state, t_target, on_step=None, record=None):
        """Advance ``state`` in place to ``t_target`` [s] (see :class:`Integrator`).

        ``record`` (a :class:`~yarn_env.solvers.base.StepRecord`) receives every
        accepted step; when it is full the advance stops there and returns False
        (call again to go on). Returns True when ``t_target`` is reached.
        """
        self._start(model, state)
        for name in _STATE_ARRAYS:
            a = getattr(state, name)
            if a.dtype is not _F8 or not (flags := a.flags).c_contiguous or not flags.writeable:
                setattr(state, name, np.array(a, dtype=np.float64))
        clk, cnt = self._clk, self._cnt
        cfg = self._settings(model)
        clk[ga.K_T], clk[ga.K_TARGET], clk[ga.K_DRIVE_UNTIL] = state.t, t_target, state.drive_until
        cnt[ga.N_FRESH] = 1
        cnt[ga.N_STEPS], cnt[ga.N_REJECTED] = self.steps, self.rejected
        cnt[ga.N_NEWTON], cnt[ga.N_FACT] = self.newton_iterations, self.factorizations
        st = (state.q, state.v, state.acc, state.alg, self._acc_prev, state.drive_acc,
              state.drive_target, self._v_drive)
        rec = self._no_record if record is None else record.arrays
        cnt[ga.N_REC] = 0 if record is None else record.n
        aux = bool(model.aux_terms)
        stop = ga.EVERY_ATTEMPT if aux else (ga.EVERY_STEP if on_step is not None else ga.RUN)
        data = self._data
        try:
            while True:
                if aux:   # the terms' internal variables, prepared for each attempt
                    h = ga.ga_plan(cfg, clk, cnt, state.v, model.drive, self._v_drive)
                    if h == 0.0:
                        return True
                    q_n = state.q.copy()   # the step updates state.q in place
                    data = model.fused_data(state.aux, q_n, h)
                steps = cnt[ga.N_STEPS]
                code = ga.ga_advance(cfg, clk, cnt, self._sysm, self._lin, self._wk, st, rec, data,
                                     model.node_dof, stop)
                if code == ga.NO_CONVERGENCE:
                    raise ConvergenceError("Newton's method did not converge at the smallest step "
                                           f"h = {clk[ga.K_FAIL_H]:.3e} s", clk[ga.K_T],
                                           int(cnt[ga.N_STEPS]), clk[ga.K_FAIL_CORR], state.q, state.v)
                if code == ga.BLOW_UP:
                    # the offending quantity, with the last accepted state
                    quantity, value = blow_up_quantity(self._wk[2], self._wk[3], model.node_dof)
                    raise BlowUpError(quantity, value, clk[ga.K_T], int(cnt[ga.N_STEPS]),
                                      state.q, state.v)
                if cnt[ga.N_STEPS] > steps and (aux or on_step is not None):
                    self._sync(state, record)   # (without them, once at the end)
                    if aux:
                        state.aux = model.advance_aux(q_n, state.aux, state.q, h)
                    if on_step is not None:
                        on_step(state)
                if code == ga.DONE:
                    return True
                if record is not None and cnt[ga.N_REC] == record.capacity:
                    return False
        finally:
            self._sync(state, record)

    def _sync(self, state, record):
        """Copy the compiled controller's time, ramp end and counters to ``state`` and ``self``."""
        clk, cnt = self._clk.tolist(), self._cnt.tolist()   # as Python floats and ints
        state.t, state.drive_until = clk[ga.K_T], clk[ga.K_DRIVE_UNTIL]
        self.steps, self.rejected = cnt[ga.N_STEPS], cnt[ga.N_REJECTED]
        self.newton_iterations, self.factorizations = cnt[ga.N_NEWTON], cnt[ga.N_FACT]
        if record is not None:
            record.n = cnt[ga.N_REC]
