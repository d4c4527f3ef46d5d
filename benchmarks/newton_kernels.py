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
- the model's whole force and Newton matrix (``Model.force``, ``Model.newton_matrix``:
  all terms in one compiled call each, plus the Python call around it).

These are the numbers of the README's "Speed" section ("The limit"); the ``flop`` column is
the count that section gives for one call (8 elements), and ``Gflop/s`` their ratio.
"""
import argparse
import sys

import gymnasium as gym
import numpy as np
from timing import best_of_rounds

import yarn_env  # noqa: F401  (registers the environment)
from yarn_env.linalg import block_lu
from yarn_env.physics import cable_kernels as ck
from yarn_env.physics import drag_kernels as dk

#: flop per call at 8 elements, as counted in the README ("The limit")
FLOP_8 = {"joint force": 7.6e3, "drag force": 3.0e3, "block LU factor": 8e3,
          "Model.newton_matrix (all terms)": 48e3}


def _state(overrides):
    """The environment's model and the state ``(q, v)`` after 40 random actions."""
    env = gym.make("yarn_env/YarnPiecing-v0", overrides=tuple(overrides))
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(40):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        if terminated or truncated:
            env.reset()
    u = env.unwrapped
    return u.model, u.state.q.copy(), u.state.v.copy()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2000, help="calls per round (default 2000)")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="SECTION.KEY=VALUE", help="scene override (repeatable)")
    args = ap.parse_args(argv)
    model, q, v = _state(args.overrides)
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
    fac = block_lu.Factors(model.free_index, model.n_nodes).arrays
    ab = band.ab.copy()
    b = np.ones(band.n)
    x = np.zeros(band.n)
    block_lu.factor(ab, band.kl, band.ku, fac)
    rows = {
        "joint force": lambda: ck.viscoelastic_force(q, v, n_el, ax, bd, el.EA, el.EI, kv.etaA,
                                                     kv.etaI, kv.delta2, out),
        "drag force": lambda: dk.drag_force(q, v, n_el, d.S, d.sx, d.w, d.paper, d.crossflow,
                                            d.wind, out),
        "joint Newton matrix": lambda: ck.viscoelastic_tangents(q, v, n_el, ax, bd, el.EA,
                                                                el.EI, kv.etaA, kv.etaI,
                                                                kv.delta2, cq, cv, ke, nm),
        "block LU factor": lambda: block_lu.factor(ab, band.kl, band.ku, fac),
        "  general block size (mb = 0)": lambda: block_lu.block_lu_factor(ab, band.kl, band.ku,
                                                                         *fac[:6], 0),
        "block LU solve": lambda: block_lu.solve(fac, b, x),
        "  general block size (mb = 0) ": lambda: block_lu.block_lu_solve(*fac[:6], b, x, 0),
        "Model.force (all terms)": lambda: model.force(q, v, 0.0, out),
        "Model.newton_matrix (all terms)": lambda: model.newton_matrix(band, q, v, 0.0, 1.0,
                                                                       cq, cv),
    }
    print(f"{n_el} elements, {model.n_dof} coordinates, state after 40 random actions")
    print(f"{'kernel':<32} {'us/call':>8} {'flop':>8} {'Gflop/s':>8}")
    for name, fn in rows.items():
        us = best_of_rounds(fn, args.repeat)
        flop = FLOP_8.get(name) if n_el == 8 else None
        rate = f"{flop / us / 1e3:8.2f}" if flop else f"{'':>8}"
        print(f"{name:<32} {us:8.2f} {'' if flop is None else f'{flop:.0f}':>8} {rate}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
