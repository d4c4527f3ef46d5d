"""The Newton iteration of a generalized-alpha step as one compiled call.

:class:`~yarn_env.solvers.generalized_alpha.GeneralizedAlpha` solves each
step's equations ``r(x) = M_ff x - Q_f(q(x), v(x)) + inertia = 0`` for the
acceleration ``x``. For a model whose terms are all standard
(:class:`~yarn_env.physics.fused.FusedTerms`) the whole iteration runs here: residuals,
Newton matrices, their block LU (:mod:`yarn_env.linalg.block_lu`), the Levenberg-Marquardt
limit and the convergence tests, with no return to Python in between. The
rules are documented in :mod:`yarn_env.solvers.generalized_alpha`;
:func:`ga_prepare` sets up the step's equations and prediction. The step control
around them is :mod:`yarn_env.solvers.ga_advance`; ``tests/reference_newton.py``
holds the same rules in Python, and ``tests/solvers/test_integrators.py`` checks that
both take the same iterations to the same solution.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..linalg.block_lu import factor, solve
from ..physics.fused import (fused_iterate, fused_newton_matrix, fused_residual,
                             fused_tolerance)
from ..physics.kernels import OUTER


@njit(**OUTER)
def _correction(fac, r, dx, cq):
    """``dx = J^-1 r``; returns its size ``cq max |dx|`` [m, -] (inf if not finite)."""
    solve(fac, r, dx)
    big = 0.0
    for i in range(dx.shape[0]):
        a = abs(dx[i])
        if not (a <= big):
            if a != a:
                return np.inf
            big = a
    c = cq * big
    return c if c < np.inf else np.inf


@njit(**OUTER)
def _set_state(x, free, q, v, q_base, v_base, cq, cv):
    """``q[free] = q_base + cq x``, ``v[free] = v_base + cv x``."""
    for i in range(free.shape[0]):
        j = free[i]
        q[j] = q_base[i] + cq * x[i]
        v[j] = v_base[i] + cv * x[i]


@njit(**OUTER, inline="always")
def _refresh(x, free, q, v, q_base, v_base, cq, cv, data, mass_ab, ab, kl, ku, free_index, fac,
             ke_all, ke):
    """The Newton matrix at ``x`` and its factorization; False if it is singular."""
    _set_state(x, free, q, v, q_base, v_base, cq, cv)
    fused_newton_matrix(q, v, data, mass_ab, 1.0, cq, cv, free_index, ab, kl + ku, ke_all, ke)
    return factor(ab, kl, ku, fac)


@njit(**OUTER)
def _converged(corr, prev, tol):
    return corr <= tol or (corr <= 10.0 * tol and corr > 0.5 * prev)


@njit(**OUTER, inline="always")
def ga_newton(cq, cv, refresh_first, settings, sysm, lin, wk, data):
    """Newton on the step's acceleration ``x (n_free,)`` in place.

    Parameters
    ----------
    cq, cv : ``q = q_base + cq x``, ``v = v_base + cv x`` on the free coordinates;
        ``cq = h^2 beta'`` [s^2], ``cv = h gamma'`` [s]
    refresh_first : bool
        Build and factorize the Newton matrix at the prediction first; else the
        factorization in ``lin`` is used.
    settings : ``(max_iter, tol, max_corr, theta_refresh, lm_mu0, lm_tries)`` (the
        :class:`~yarn_env.solvers.generalized_alpha.GeneralizedAlpha` attributes)
    sysm, lin, wk : the structs of :mod:`~yarn_env.solvers.ga_advance`: the model's
        constant arrays ``(free, prescribed, drive, free_index, mass_ab, mass_csr, M_fd)`` (the
        mass in band layout and its nonzeros); the
        Newton matrix ``ab`` (LAPACK band layout, rebuilt here), ``kl, ku``, its factors
        ``fac`` (:class:`~yarn_env.linalg.block_lu.Factors`) and the element-matrix scratch
        ``ke_all, ke``; the work arrays ``(work, Q, q, v, x, alg_new, inertia, stats)``:
        ``work (6, n_free)`` rows 0-3 scratch and rows 4-5 ``q_base, v_base``, ``Q (n_dof,)``
        scratch, ``q, v (n_dof,)`` holding the prescribed coordinates at the end of the step
        (out: the state at the solution), ``x`` the prediction (out: the solution) [m/s^2,
        1/s^2], ``inertia (n_free,)`` the drive inertia ``M_fd a_drive`` [N] (zeros without
        a ramp), ``stats (2,)`` out: factorizations made, last correction [m, -]
    data : :meth:`~yarn_env.physics.fused.FusedTerms.data`

    Returns the number of corrections (>= 1), or 0 if the iteration failed
    (a matrix the block LU refuses, a non-finite correction, or no convergence in
    ``max_iter``).
    """
    free, free_index, mass_ab, mass_csr = sysm[0], sysm[3], sysm[4], sysm[5]
    ab, kl, ku, fac, ke_all, ke = lin
    work, Q, q, v, x, inertia, stats = wk[0], wk[1], wk[2], wk[3], wk[4], wk[6], wk[7]
    q_base, v_base = work[4], work[5]
    max_iter, tol, max_corr, theta_refresh, lm_mu0, lm_tries = settings
    r, dx, dxn, diag = work[0], work[1], work[2], work[3]
    nf = 0
    stats[0] = 0.0
    stats[1] = np.inf
    if refresh_first:
        if not _refresh(x, free, q, v, q_base, v_base, cq, cv, data, mass_ab, ab, kl, ku,
                        free_index, fac, ke_all, ke):
            return 0
        nf += 1
    fused_residual(x, free, q, v, q_base, v_base, cq, cv, mass_csr, inertia, Q, r, data)
    corr = _correction(fac, r, dx, cq)
    n = x.shape[0]
    prev = np.inf
    for it in range(1, max_iter + 2):
        stats[0] = nf
        stats[1] = corr
        if corr == np.inf:
            return 0
        if _converged(corr, prev, tol) and _converged(corr, prev,
                                                      fused_tolerance(q, v, data, tol)):
            for i in range(n):
                x[i] -= dx[i]
            _set_state(x, free, q, v, q_base, v_base, cq, cv)
            return min(it, max_iter)
        if it > max_iter:
            return 0
        prev = corr
        limited = corr > max_corr
        if limited:
            # Levenberg-Marquardt: shift the diagonal until the correction fits
            for i in range(n):
                diag[i] = ab[kl + ku, i]
            mu = lm_mu0
            c = corr
            fit = False
            for _ in range(lm_tries):
                for i in range(n):
                    ab[kl + ku, i] = diag[i] * (1.0 + mu)
                if not factor(ab, kl, ku, fac):
                    break
                c = _correction(fac, r, dx, cq)
                if c == np.inf:
                    stats[1] = c
                    return 0
                if c <= max_corr:
                    fit = True
                    break
                mu *= 10.0
            for i in range(n):
                ab[kl + ku, i] = diag[i]
            if not fit:
                f = max_corr / c
                for i in range(n):
                    dx[i] *= f
        # the axial forces of the next Newton matrix: linearized along the correction
        fused_iterate(q, v, dx, free_index, cq, cv, data, np.int64(2))
        for i in range(n):
            x[i] -= dx[i]
        fused_residual(x, free, q, v, q_base, v_base, cq, cv, mass_csr, inertia, Q, r, data)
        slow = limited
        if not limited:
            corr_new = _correction(fac, r, dxn, cq)
            if corr_new == np.inf:
                stats[1] = corr_new
                return 0
            theta = corr_new / corr
            slow = ((theta > theta_refresh or corr_new * theta ** (max_iter - it) > tol)
                    and not _converged(corr_new, corr, tol))
        if slow:
            if not _refresh(x, free, q, v, q_base, v_base, cq, cv, data, mass_ab, ab, kl, ku,
                            free_index, fac, ke_all, ke):
                stats[0] = nf
                stats[1] = np.inf
                return 0
            nf += 1
            corr_new = _correction(fac, r, dxn, cq)
        dx, dxn = dxn, dx
        corr = corr_new
    return 0


@njit(**OUTER)
def ga_prepare(q0, v0, acc, alg, acc_prev, prev_scale, predict_ratio, h, am, af, gamma, beta,
               free, q_base, v_base, x):
    """The equations of a step of size ``h`` [s] from ``(q0, v0, acc, alg)`` and its prediction.

    Writes ``q_base, v_base (n_free,)`` of :func:`ga_newton` and the start ``x``:
    the last acceleration ``acc`` or the coasting ``x`` (``q = q0 + h v0``): ``acc``
    when its estimated error ``|acc - acc_prev| h / h_prev`` is below ``predict_ratio``
    times that of the coasting start, ``|acc - x_coast|`` (``prev_scale = h / h_prev``,
    0 when there is no usable history ``acc_prev``). The drift ``x_coast`` passes
    through ``x``.
    """
    n = free.shape[0]
    x_coast = x
    bp = beta * (1.0 - af) / (1.0 - am)
    for i in range(n):
        hist = (af * acc[i] - am * alg[i]) / (1.0 - am)
        drift = (0.5 - beta) * alg[i] + beta * hist
        j = free[i]
        q_base[i] = q0[j] + h * v0[j] + h * h * drift
        v_base[i] = v0[j] + h * ((1.0 - gamma) * alg[i] + gamma * hist)
        x_coast[i] = drift * (-1.0 / bp)
    use_acc = False
    if prev_scale > 0.0:
        da = 0.0
        dv = 0.0
        for i in range(n):
            a = (acc[i] - acc_prev[i]) * prev_scale
            b = acc[i] - x_coast[i]
            da += a * a
            dv += b * b
        use_acc = da < predict_ratio ** 2 * dv
    if use_acc:
        for i in range(n):
            x[i] = acc[i]
