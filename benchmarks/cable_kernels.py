"""Time per call of the ANCF cable kernels (:mod:`yarn_env.physics.cable`).

Usage::

    python benchmarks/cable_kernels.py [--repeat N]

Prints a table: microseconds per call from Python (the fastest of 7 rounds of N calls,
after a warm-up that compiles) of each kernel for 4, 8, 16 and 32 elements of the
Case 1 yarn at a deformed state (the default quadrature): the elastic and Kelvin-Voigt
terms' kernels, and the two terms' joint force and Newton matrices
(``cable_kernels.viscoelastic_force`` / ``_tangents``, the ones a model with both evaluates).
"""
import argparse
import sys

import numpy as np
from timing import best_of_rounds

from yarn_env.physics import cable as cb
from yarn_env.physics import cable_kernels as ck

L, D, E, RHO, ETA = 0.32, 0.00092, 1.03e8, 6.142e-4, 3.7e8   # scenes/paper_drop.toml


def _state(n_el, rng):
    l = L / n_el
    q = np.zeros(6 * (n_el + 1))
    q[0::6] = np.arange(n_el + 1) * l
    q[3::6] = 1.0
    return q + 1e-3 * rng.standard_normal(q.size), rng.standard_normal(q.size)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2000, help="calls per round (default 2000)")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    EA, EI = E * np.pi * D**2 / 4, E * np.pi * D**4 / 64
    etaA, etaI = ETA * np.pi * D**2 / 4, ETA * np.pi * D**4 / 64
    print(f"{'elements':>8} {'force':>8} {'tangent':>8} {'energy':>8} {'kv_force':>9} "
          f"{'kv_tang':>8} {'ve_force':>9} {'ve_tang':>8}   [us per call]")
    for n_el in (4, 8, 16, 32):
        qd = cb.CableQuadrature(L / n_el)
        ax, bd = qd.ax, qd.bd
        q, v = _state(n_el, rng)
        out = np.zeros_like(q)
        ke = np.zeros((n_el, 12, 12))
        nm = np.full((n_el, ax[0].shape[0]), np.nan)    # no Newton iterate: exact matrices
        t = [best_of_rounds(lambda: cb.cable_elastic_force(q, n_el, ax, bd, EA, EI, out), args.repeat),
             best_of_rounds(lambda: cb.cable_elastic_tangents(q, n_el, ax, bd, EA, EI, ke), args.repeat),
             best_of_rounds(lambda: cb.cable_elastic_energy(q, n_el, ax, bd, EA, EI), args.repeat),
             best_of_rounds(lambda: cb.cable_kv_force(q, v, n_el, ax, bd, etaA, etaI, out), args.repeat),
             best_of_rounds(lambda: cb.cable_kv_tangents(q, v, n_el, ax, bd, etaA, etaI, 1.0, 0.5, ke),
                   args.repeat),
             best_of_rounds(lambda: ck.viscoelastic_force(q, v, n_el, ax, bd, EA, EI, etaA, etaI, -1.0,
                                                 out), args.repeat),
             best_of_rounds(lambda: ck.viscoelastic_tangents(q, v, n_el, ax, bd, EA, EI, etaA, etaI, -1.0,
                                                    1.0, 0.5, ke, nm), args.repeat)]
        print(f"{n_el:>8} {t[0]:>8.2f} {t[1]:>8.2f} {t[2]:>8.2f} {t[3]:>9.2f} {t[4]:>8.2f} "
              f"{t[5]:>9.2f} {t[6]:>8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
