"""Locking of the beam element in large deflection: the heavy elastica, formulation x elements.

Usage::

    python benchmarks/locking.py [--elements 4,8,16,32,64] [--formulations tied,nodal,lobatto,ecm]
                                 [--nu 0.3] [--repeats 3] [--case1]

The paper's 24-coordinate element (``model.element = "beam"``) with the Case 1 yarn
(``scenes/cantilever.toml`` with ``E_L = 1.03e8`` Pa, ``E_T = E_L``),
clamped horizontally and sagging under its own weight (``q L^3 / EI = 54.5``), solved
by ``yarn_env.solvers.static.solve_static`` (20 load steps). The reference is the
inextensible elastica ``EI theta'' = -q (L - s) cos(theta)``, ``theta(0) = 0``,
``theta'(L) = 0``, solved here with scipy's ``solve_bvp`` (tip (0.07415, -0.29198) m).
Prints one row per formulation and mesh: the tip, its distance to the elastica
[mm], the Newton iterations and the best wall time of the static solve [s] over
``--repeats`` runs (after one untimed run that compiles the kernels).

``--case1`` adds the dynamic check: Case 1 (``scenes/paper_drop.toml``, 0.6 s) with
each formulation at 8 and 16 elements, the distance of the free end at 0.6 s to
a 64-element ``"tied"`` run [mm] and the best wall time of ``simulate``.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_bvp

from yarn_env.scene import load_scene
from yarn_env.runtime.simulate import simulate
from yarn_env.solvers.static import solve_static

SCENES = Path(__file__).resolve().parent.parent / "scenes"
SCENE = SCENES / "cantilever.toml"


def elastica_tip(length: float, q: float, EI: float) -> np.ndarray:
    """Tip ``(x, z)`` [m] of the inextensible clamped-free elastica under a uniform load ``q`` [N/m]."""
    def rhs(s, y):          # y = [theta, theta', x, z]
        return np.vstack([y[1], -q * (length - s) * np.cos(y[0]) / EI, np.cos(y[0]), -np.sin(y[0])])

    def bc(a, b):
        return np.array([a[0], b[1], a[2], a[3]])

    s = np.linspace(0.0, length, 2001)
    guess = np.zeros((4, s.size))
    guess[2] = s
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=200000)
    if sol.status != 0:
        raise RuntimeError(f"elastica reference did not converge: {sol.message}")
    return np.array([sol.y[2, -1], sol.y[3, -1]])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--elements", default="4,8,16,32,64")
    p.add_argument("--formulations", default="tied,nodal,lobatto,ecm")
    p.add_argument("--nu", type=float, default=0.3, help="nu_LT = nu_TT (the issue's case: 0.3)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--case1", action="store_true", help="also Case 1 (dynamic) at 8 and 16 elements")
    a = p.parse_args(argv)
    base = ['model.element="beam"', "yarn.E_L=1.03e8", f"yarn.nu_LT={a.nu}", f"yarn.nu_TT={a.nu}",
            "static.load_steps=20", "static.tol=1e-10"]
    y = load_scene(SCENE, base).yarn
    EI = y.E_L * np.pi * y.diameter**4 / 64
    ref = elastica_tip(y.length, y.linear_density * 9.81, EI)
    print(f"heavy elastica, q L^3 / EI = {y.linear_density * 9.81 * y.length**3 / EI:.1f}, "
          f"nu = {a.nu}; elastica tip ({ref[0]:.5f}, {ref[1]:.5f}) m")
    print(f"{'formulation':<12}{'elements':>9}{'tip x [m]':>11}{'tip z [m]':>11}"
          f"{'error [mm]':>12}{'Newton it':>11}{'wall [s]':>10}")
    for form in a.formulations.split(","):
        for n in (int(v) for v in a.elements.split(",")):
            scene = load_scene(SCENE, base + [f"model.elements={n}", f'model.formulation="{form}"'])
            res = solve_static(scene)                     # compiles on the first call
            best = np.inf
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                res = solve_static(scene)
                best = min(best, time.perf_counter() - t0)
            tip = res.positions[-1, [0, 2]]
            err = float(np.linalg.norm(tip - ref))
            print(f"{form:<12}{n:>9}{tip[0]:>11.4f}{tip[1]:>11.4f}{err * 1e3:>12.2f}"
                  f"{res.iterations:>11}{best:>10.3f}", flush=True)
    if a.case1:
        case1(a.formulations.split(","), a.repeats)
    return 0


def case1(formulations, repeats: int) -> None:
    """Print Case 1's free-end distance at 0.6 s to a 64-element "tied" run, and wall times."""
    path = SCENES / "paper_drop.toml"
    run = lambda n, form: simulate(load_scene(path, ['model.element="beam"', f"model.elements={n}",
                                                     f'model.formulation="{form}"']))
    ref = run(64, "tied").snapshots[-1, 0]
    print(f"\nCase 1, free end at 0.6 s against 64 elements 'tied' ({ref[0]:.4f}, {ref[2]:.4f}) m")
    print(f"{'formulation':<12}{'elements':>9}{'error [mm]':>12}{'steps':>7}{'wall [s]':>10}")
    for form in formulations:
        for n in (8, 16):
            tr = run(n, form)                              # compiles on the first call
            best = min(run(n, form).wall_time_s for _ in range(repeats))
            err = float(np.linalg.norm(tr.snapshots[-1, 0] - ref))
            print(f"{form:<12}{n:>9}{err * 1e3:>12.2f}{tr.steps:>7}{best:>10.3f}", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
