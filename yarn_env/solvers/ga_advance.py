"""Generalized-alpha's step control as one compiled call: many steps, no Python between them.

:func:`ga_advance` advances a state to a target time with the rules of
:class:`~yarn_env.solvers.generalized_alpha.GeneralizedAlpha` (documented there):
the steps after a jump of the gripper's velocity start small and grow, backward
Euler first (``start_h``, ``start_grow``, ``start_euler``, ``jump_tol``), a step
whose Newton iteration fails (:func:`~yarn_env.solvers.ga_kernel.ga_newton`) is
halved, a shortened step grows back after ``grow_after`` accepted steps, a step
does not straddle the end of a gripper ramp, the Jacobian serves several steps
(``jacobian_reuse``) and the prediction uses the acceleration history
(:func:`~yarn_env.solvers.ga_kernel.ga_prepare`); every accepted state is checked
for a blow-up. The caller gets control back when the target is reached, when its
record buffers are full, when it asked to stop after every step (a Python
``on_step``) or every attempt (terms with internal variables, which Python
prepares for each attempt), or on a failure.

The arguments are a few small structs:

- ``cfg (N_CFG,)`` float64 settings (indices ``C_*``), constant over a run;
- ``clk (N_CLK,)`` float64 and ``cnt (N_CNT,)`` int64 controller state
  (indices ``K_*`` and ``N_*``), kept between calls;
- ``sysm`` the model's constant arrays, ``lin`` the Newton matrix and its
  factors, ``wk`` work arrays, ``st`` the state's arrays (updated in place),
  ``rec`` the record buffers ``(t (cap,), q (cap, n_dof), v (cap, n_dof))``;
  ``data`` the fused terms (:meth:`~yarn_env.physics.fused.FusedTerms.data`).

:func:`ga_advance` releases Python's GIL (``nogil``): advances of independent
states run on threads side by side (:mod:`yarn_env.piecing.advance_pool`).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..physics.fused import fused_clock, fused_iterate, fused_step_ok
from ..physics.kernels import OUTER, copy_into, prescribed_motion, state_extremes
from .ga_kernel import ga_newton, ga_prepare

# -- cfg: settings ----------------------------------------------------------------
(C_DT, C_AM, C_AF, C_GAMMA, C_BETA, C_TOL, C_MAX_CORR, C_THETA, C_LM_MU0, C_PREDICT,
 C_JUMP_TOL, C_L, C_MAX_SPEED, C_MAX_GRAD, C_MAX_ITER, C_REUSE, C_MAX_CUTS, C_LM_TRIES,
 C_GROW_AFTER, C_START_H, C_START_GROW, C_START_BE) = range(22)
N_CFG = 22
# -- clk: controller floats ----------------------------------------------------
#: time [s], target [s], current step [s], the Jacobian's step (nan: none), time and
#: step of the acceleration history, end of the gripper ramp [s] (-inf: none), the last
#: failed step and its correction (for the error message)
K_T, K_TARGET, K_H, K_BAND_H, K_PREV_T, K_PREV_H, K_DRIVE_UNTIL, K_FAIL_H, K_FAIL_CORR = range(9)
N_CLK = 9
# -- cnt: controller integers --------------------------------------------------
#: halvings in force, accepted steps since the last change, the Jacobian's age, history
#: present (0/1), a gripper velocity of the last step present (0/1), a new advance
#: (0/1: the jump cuts are still to be set), accepted and rejected steps, Newton
#: corrections, factorizations, records written, blow-up code (1 coordinates or
#: velocity not finite, 2 speed, 3 gradient), the step growing after a jump (0/1)
(N_CUTS, N_STREAK, N_AGE, N_HAS_PREV, N_HAS_VDRIVE, N_FRESH, N_STEPS, N_REJECTED, N_NEWTON,
 N_FACT, N_REC, N_BLOW, N_RAMP) = range(13)
N_CNT = 13

#: return codes of :func:`ga_advance`
DONE, PAUSED, NO_CONVERGENCE, BLOW_UP = 0, 1, 2, 3
#: ``stop`` of :func:`ga_advance`: run on, return after every accepted step, after every attempt
RUN, EVERY_STEP, EVERY_ATTEMPT = 0, 1, 2


@njit(**OUTER)
def ga_plan(cfg, clk, cnt, v, drive, v_drive):
    """The next step's size [s], or 0 when the target is reached.

    On a new advance (``cnt[N_FRESH]``) first looks for a jump of the gripper's
    velocity: the element at the gripper turns by about ``|dv| dt / l`` in a step
    of ``dt``. Above ``jump_tol`` the step starts at ``start_h`` and grows by
    ``start_grow`` per step (``N_RAMP``), backward Euler below ``start_euler dt``; with
    ``start_h = 0`` it starts with at most ``max_cuts // 2`` halvings that keep the
    turn below ``jump_tol``.
    """
    dt = cfg[C_DT]
    t, target = clk[K_T], clk[K_TARGET]
    if cnt[N_FRESH]:
        cnt[N_FRESH] = 0
        cuts = 0
        start = False
        cnt[N_RAMP] = 0
        if cnt[N_HAS_VDRIVE] and drive.shape[0] == v_drive.shape[0]:
            s = 0.0
            for i in range(drive.shape[0]):
                d = v[drive[i]] - v_drive[i]
                s += d * d
            turn = np.sqrt(s) * dt / cfg[C_L]
            if turn > cfg[C_JUMP_TOL] and cfg[C_START_H] > 0.0:
                start = True
            while turn > cfg[C_JUMP_TOL] and cuts < int(cfg[C_MAX_CUTS]) // 2:
                turn /= 2
                cuts += 1
        cnt[N_STREAK] = 0
        if start:
            cnt[N_CUTS] = 0
            cnt[N_RAMP] = 1
            cnt[N_HAS_PREV] = 0
            clk[K_H] = min(cfg[C_START_H], dt, target - t)
        else:
            cnt[N_CUTS] = cuts
            clk[K_H] = min(dt / 2.0 ** cuts, target - t)
    if not (target - t > 1e-12 * max(1.0, abs(target))):
        return 0.0
    remaining = target - t
    if clk[K_DRIVE_UNTIL] > t:
        remaining = min(remaining, clk[K_DRIVE_UNTIL] - t)
    h = min(clk[K_H], remaining)
    if remaining - h < 1e-9 * dt:
        h = remaining
    return h


@njit(**OUTER, inline="always")
def _attempt(h, cfg, clk, cnt, sysm, lin, wk, st, data):
    """One step of size ``h`` from the state ``st`` into ``wk``'s ``qn, vn, x, alg``
    (backward Euler while the step grows after a jump and is below ``start_euler dt``);
    returns the Newton corrections (0: failed)."""
    free, prescribed, drive, free_index, M_fd = sysm[0], sysm[1], sysm[2], sysm[3], sysm[6]
    carry, M_fc, carry_acc = sysm[7], sysm[8], sysm[9]
    work, qn, vn, x, alg_new, inertia, stats = wk[0], wk[2], wk[3], wk[4], wk[5], wk[6], wk[7]
    q, v, acc, alg, acc_prev, drive_acc, drive_target, v_drive = st
    am, af, g, b = cfg[C_AM], cfg[C_AF], cfg[C_GAMMA], cfg[C_BETA]
    t = clk[K_T]
    # the prescribed coordinates over the step (the gripper-ramp rule)
    copy_into(qn, q)
    copy_into(vn, v)
    ramping = prescribed_motion(q, v, prescribed, drive, drive_acc, drive_target, t, h,
                                clk[K_DRIVE_UNTIL], qn, vn, carry, carry_acc)
    inertia[:] = 0.0
    if ramping:
        for r in range(M_fd.shape[0]):
            s = 0.0
            for i in range(drive.shape[0]):
                s += M_fd[r, i] * drive_acc[i]
            inertia[r] = s
    # the ends held by bodies accelerate with them (a spinning bobbin's centripetal part)
    for r in range(M_fc.shape[0] if M_fc.shape[1] else 0):
        s = 0.0
        for i in range(M_fc.shape[1]):
            s += M_fc[r, i] * carry_acc[i]
        inertia[r] += s
    euler = cnt[N_RAMP] == 1 and h < cfg[C_START_BE] * cfg[C_DT]
    if euler:
        # backward Euler: q1 = q0 + h v1, v1 = v0 + h x, from the coasting start x = 0
        for i in range(free.shape[0]):
            j = free[i]
            work[4, i] = q[j] + h * v[j]
            work[5, i] = v[j]
            x[i] = 0.0
        cq, cv, h_mark = h * h, h, -h
    else:
        use_prev = cnt[N_HAS_PREV] == 1 and abs(clk[K_PREV_T] - t) <= 1e-9 * h
        ga_prepare(q, v, acc, alg, acc_prev,
                   h / clk[K_PREV_H] if use_prev else 0.0, cfg[C_PREDICT], h, am, af, g, b, free,
                   work[4], work[5], x)
        bp = b * (1 - af) / (1 - am)
        cq, cv, h_mark = h * h * bp, h * g * (1 - af) / (1 - am), h
    refresh = clk[K_BAND_H] != h_mark or cnt[N_AGE] >= int(cfg[C_REUSE])
    # the terms' time-dependent data (moving bodies) at the step's end
    fused_clock(t, t + h, data)
    # mixed integration point Newton: the Newton matrices' geometric parts start from the
    # stresses of the last accepted state, not of the prediction
    fused_iterate(q, v, x, free_index, cq, cv, data, np.int64(1))
    settings = (int(cfg[C_MAX_ITER]), cfg[C_TOL], cfg[C_MAX_CORR], cfg[C_THETA], cfg[C_LM_MU0],
                int(cfg[C_LM_TRIES]))
    it = ga_newton(cq, cv, refresh, settings, sysm, lin, wk, data)
    fused_iterate(q, v, x, free_index, cq, cv, data, np.int64(0))
    made = int(stats[0])
    if made:
        cnt[N_FACT] += made
        clk[K_BAND_H] = h_mark
        cnt[N_AGE] = 0
    if it == 0:
        return 0
    if euler:   # the generalized-alpha history starts consistent: alg = acc = x
        copy_into(alg_new, x)
        return it
    for i in range(x.shape[0]):
        alg_new[i] = (af * acc[i] - am * alg[i] + (1 - af) * x[i]) / (1 - am)
    return it


@njit(**OUTER)
def _blow_up(cfg, qn, vn, node_dof):
    """0 if the state is finite and physical, else the code of :data:`N_BLOW`."""
    finite, vmax, gmax = state_extremes(qn, vn, node_dof)
    if not finite:
        return 1
    if vmax > cfg[C_MAX_SPEED]:
        return 2
    if gmax > cfg[C_MAX_GRAD]:
        return 3
    return 0


@njit(**OUTER, nogil=True)
def ga_advance(cfg, clk, cnt, sysm, lin, wk, st, rec, data, node_dof, stop):
    """Advance ``st`` to ``clk[K_TARGET]``; returns :data:`DONE`, :data:`PAUSED`
    (``stop`` reached or the records full), :data:`NO_CONVERGENCE` (at the smallest
    step; ``clk[K_FAIL_H]``, ``clk[K_FAIL_CORR]``) or :data:`BLOW_UP` (``cnt[N_BLOW]``;
    the offending state in ``wk``'s ``qn, vn``). The state is the last accepted one.

    Every accepted step appends ``t, q, v`` to ``rec`` while it has room.
    """
    drive = sysm[2]
    work, Q, qn, vn, x, alg_new, inertia, stats = wk
    q, v, acc, alg, acc_prev, drive_acc, drive_target, v_drive = st
    rec_t, rec_q, rec_v = rec
    dt = cfg[C_DT]
    reuse = int(cfg[C_REUSE])
    while True:
        h = ga_plan(cfg, clk, cnt, v, drive, v_drive)
        if h == 0.0:
            return DONE
        it = _attempt(h, cfg, clk, cnt, sysm, lin, wk, st, data)
        if it > 0:
            blow = _blow_up(cfg, qn, vn, node_dof)
            if blow:
                cnt[N_BLOW] = blow
                return BLOW_UP
            if not fused_step_ok(q, qn, data):
                it = 0      # too long a step near a body (contact): cut like a failed one
        if it == 0:
            cnt[N_REJECTED] += 1
            if cnt[N_RAMP]:
                # a step that fails while the start grows ends the start: from here the
                # step is halved and grows back as after any rejection, its halvings
                # counted from dt (the floor dt / 2^max_cuts holds for both)
                cnt[N_RAMP] = 0
                cnt[N_CUTS] = int(np.ceil(np.log2(cfg[C_DT] / h) - 1e-9))
            cnt[N_CUTS] += 1
            clk[K_FAIL_H] = h
            clk[K_FAIL_CORR] = stats[1]
            if cnt[N_CUTS] > int(cfg[C_MAX_CUTS]):
                return NO_CONVERGENCE
            clk[K_H] = h / 2
            clk[K_BAND_H] = np.nan
            cnt[N_STREAK] = 0
            if stop == EVERY_ATTEMPT:
                return PAUSED
            continue
        # accept: the history, the state, the counters
        cnt[N_NEWTON] += it
        cnt[N_AGE] += 1
        if it > 4:
            cnt[N_AGE] = reuse  # refresh at the next step
        t = clk[K_T]
        t1 = t + h
        until = clk[K_DRIVE_UNTIL]
        if until > t and t1 >= until - 1e-12 * max(1.0, abs(until)):
            drive_acc[:] = 0.0
            clk[K_DRIVE_UNTIL] = -np.inf
        copy_into(acc_prev, acc)
        copy_into(acc, x)
        copy_into(alg, alg_new)
        copy_into(q, qn)
        copy_into(v, vn)
        clk[K_PREV_T] = t1
        clk[K_PREV_H] = h
        cnt[N_HAS_PREV] = 1
        for i in range(drive.shape[0]):
            v_drive[i] = v[drive[i]]
        cnt[N_HAS_VDRIVE] = 1
        clk[K_T] = t1
        cnt[N_STEPS] += 1
        k = cnt[N_REC]
        if k < rec_t.shape[0]:
            rec_t[k] = t1
            copy_into(rec_q[k], q)
            copy_into(rec_v[k], v)
            cnt[N_REC] = k + 1
        cnt[N_STREAK] += 1
        if cnt[N_RAMP]:
            clk[K_H] = min(dt, clk[K_H] * cfg[C_START_GROW])
            cnt[N_STREAK] = 0
            if clk[K_H] >= dt:
                cnt[N_RAMP] = 0
                cnt[N_CUTS] = 0
        elif clk[K_H] < dt and cnt[N_STREAK] >= int(cfg[C_GROW_AFTER]):
            # grow back only after a few accepted steps: doubling after every
            # success makes a hard phase reject every other try
            cnt[N_CUTS] = max(0, cnt[N_CUTS] - 1)
            clk[K_H] = min(dt, 2 * clk[K_H])
            cnt[N_STREAK] = 0
        if stop != RUN or (rec_t.shape[0] > 0 and cnt[N_REC] == rec_t.shape[0]):
            return PAUSED
