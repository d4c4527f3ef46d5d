"""Cost per call of the kernels one environment sub-step is made of.

Usage::

    python benchmarks/newton_kernels.py [--repeat 2000] [--set SECTION.KEY=VALUE ...]

On the environment's model (``yarn_env/YarnPiecing-v0`` with its defaults or ``--set``
overrides: ``paper_piecing``, 8 cable elements) at the state after 40 uniform random actions
(seed 0), the best of 7 rounds of ``--repeat`` calls [us per call] of

- the compiled parts of the force: the cable's joint elastic and Kelvin-Voigt pass
  (``cable_kernels.viscoelastic_force``) and the drag (``drag_kernels.drag_force``);
- the joint part's Newton element matrices (``cable_kernels.viscoelastic_tangents``);
- the block LU of the band Newton matrix and one solve (``linalg.block_lu``), each also
  through its general path (``mb = 0``: the block size read at run time, not compiled as
  :data:`~yarn_env.linalg.block_lu.FIXED_BLOCK`), the baseline of the fixed-size path;
- what the compiled Newton iteration calls (:mod:`yarn_env.solvers.ga_kernel`): the
  generalized-alpha residual (``fused.fused_residual``: all forces and the mass product) and
  the Newton matrix of all terms (``fused.fused_newton_matrix``: the mass, the element
  matrices and their scatter into the band, the drag's bound);
- the model's whole force and Newton matrix from Python (``Model.force``,
  ``Model.newton_matrix``).

Each compiled kernel is timed twice: called from a compiled loop (``in loop``: what it costs
inside the compiled step) and from Python (``from Python``: numba's dispatch of its
arguments on top: 0.3-6 us, the most for the kernels that take the model's nested
tuples). These are the numbers of docs/speed.md ("The
limit"); the ``flop`` column is the count that section gives for one call (8 elements), and
``Gflop/s`` their ratio to the in-loop time.
"""
import argparse
import sys

import gymnasium as gym
import numpy as np
from numba import njit
from timing import best_of_rounds

import yarn_env  # noqa: F401  (registers the environment)
from yarn_env.linalg import block_lu
from yarn_env.physics import cable_kernels as ck
from yarn_env.physics import drag_kernels as dk
from yarn_env.physics import fused

#: flop per call at 8 elements, as counted in docs/speed.md ("The limit")
FLOP_8 = {"joint force": 7.6e3, "drag force": 3.0e3, "block LU factor": 8e3,
          "residual (all terms, mass)": 11e3, "Newton matrix (all terms)": 48e3}


def compiled_loop(kernel, n_args: int):
    """A compiled ``loop(n, args)`` that calls ``kernel(*args)`` ``n`` times (``args`` a tuple
    of ``n_args``; written out, as numba calls no closure with ``*args``)."""
    names = "".join(f"a{i}, " for i in range(n_args))
    namespace = {"kernel": kernel}
    exec(f"def loop(n, args):\n    {names}= args\n    for _ in range(n):\n        kernel({names})\n",
         namespace)
    return njit(namespace["loop"])


def _state(overrides):
    """The environment's model, the state ``(q, v)`` after 40 random actions and its
    integrator (whose structs hold the model's)."""
    env = gym.make("yarn_env/YarnPiecing-v0", overrides=tuple(overrides))
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(40):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        if terminated or truncated:
            env.reset()
    u = env.unwrapped
    return u.model, u.state.q.copy(), u.state.v.copy(), u.integrator


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2000, help="calls per round (default 2000)")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="SECTION.KEY=VALUE", help="scene override (repeatable)")
    args = ap.parse_args(argv)
    model, q, v, it = _state(args.overrides)
    n_el = model.n_el
    terms = {t.name: t for t in model.terms}
    el, kv, drag = terms["elastic"], terms["viscosity"], terms["drag"]
    ax, bd = el.quad.ax, el.quad.bd
    d = drag.fused_data()
    out = np.zeros_like(q)
    ke = np.zeros((n_el, 12, 12))
    nm = np.full((n_el, ax[0].shape[0]), np.nan)
    cq, cv = 1e-6, 1e-3                    # about beta h^2 and gamma h at dt 2e-3 s
    band = model.new_band()
    model.newton_matrix(band, q, v, 0.0, 1.0, cq, cv)
    fac = block_lu.Factors(model.free_index, model.n_nodes, model.block_offsets).arrays
    ab = band.ab.copy()
    b = np.ones(band.n)
    x = np.zeros(band.n)
    block_lu.factor(ab, band.kl, band.ku, fac)
    free, _, _, free_index, mass_ab, mass_csr, _ = it._sysm
    wq, wv = q.copy(), v.copy()
    xf, r, Q = np.zeros(band.n), np.empty(band.n), np.empty(model.n_dof)
    qb, vb = q[free].copy(), v[free].copy()
    fused.fused_iterate(wq, wv, xf, free_index, cq, cv, it._data, np.int64(1))
    # (name, compiled kernel and its arguments) or (name, a Python callable)
    rows = [
        ("joint force", ck.viscoelastic_force,
         (q, v, n_el, ax, bd, el.EA, el.EI, kv.etaA, kv.etaI, kv.delta2, out)),
        ("drag force", dk.drag_force, (q, v, n_el, d.S, d.sx, d.w, d.paper, d.crossflow, d.wind, out)),
        ("joint Newton matrix", ck.viscoelastic_tangents,
         (q, v, n_el, ax, bd, el.EA, el.EI, kv.etaA, kv.etaI, kv.delta2, cq, cv, ke, nm)),
        ("block LU factor", block_lu.factor, (ab, band.kl, band.ku, fac)),
        ("  general block size (mb = 0)", block_lu.block_lu_factor, (ab, band.kl, band.ku, *fac[:6], 0)),
        ("block LU solve", block_lu.solve, (fac, b, x)),
        ("  general block size (mb = 0) ", block_lu.block_lu_solve, (*fac[:6], b, x, 0)),
        ("residual (all terms, mass)", fused.fused_residual,
         (xf, free, wq, wv, qb, vb, cq, cv, mass_csr, np.zeros(band.n), Q, r, it._data)),
        ("Newton matrix (all terms)", fused.fused_newton_matrix,
         (wq, wv, it._data, mass_ab, 1.0, cq, cv, free_index, it._lin[0], band.kl + band.ku,
          it._lin[4], it._lin[5])),
        ("Model.force (all terms)", lambda: model.force(q, v, 0.0, out)),
        ("Model.newton_matrix (all terms)", lambda: model.newton_matrix(band, q, v, 0.0, 1.0, cq, cv)),
    ]
    print(f"{n_el} elements, {model.n_dof} coordinates, state after 40 random actions")
    print(f"{'kernel':<32} {'in loop':>8} {'from Python':>12} {'flop':>8} {'Gflop/s':>8}   [us per call]")
    for name, *call in rows:
        if len(call) == 2:
            kernel, kargs = call
            loop = compiled_loop(kernel, len(kargs))
            in_loop = best_of_rounds(lambda: loop(args.repeat, kargs), 1) / args.repeat
            python = best_of_rounds(lambda: kernel(*kargs), args.repeat)
        else:
            in_loop, python = None, best_of_rounds(call[0], args.repeat)
        flop = FLOP_8.get(name) if n_el == 8 else None
        rate = f"{flop / in_loop / 1e3:8.2f}" if flop and in_loop else f"{'':>8}"
        loop_text = f"{in_loop:8.2f}" if in_loop is not None else f"{'-':>8}"
        print(f"{name:<32} {loop_text} {python:12.2f} {'' if flop is None else f'{flop:.0f}':>8} {rate}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
