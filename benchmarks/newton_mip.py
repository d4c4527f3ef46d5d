"""Newton on one generalized-alpha step with the exact and with the mixed integration point matrix.

Usage::

    python benchmarks/newton_mip.py [--times 0.0301 0.0333 0.0412 0.0425 0.0463] [--seed 3]

Drives ``paper_piecing``'s yarn at dt 1e-3 s with uniform random gripper velocities (a new
one every 10 ms, seed ``--seed``, as ``benchmarks/env_step_cost.py``) up to each of
``--times``, then solves the next step of 1e-3 s by dense Newton with a fresh Newton matrix at
every correction, from the integrator's prediction: once with the exact matrix and once with
the axial forces of its geometric part as iterates of their own
(:meth:`yarn_env.physics.model.Model.newton_iterate`: from the last accepted state, then along
the linearized strains). Prints the size of each correction [m, -] and the largest axial force
[N] at the prediction and at the solution. Uses the Python step of ``tests/reference_newton.py``
for the step's equations (run from the repository's root).
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from tests.reference_newton import ReferenceGeneralizedAlpha  # noqa: E402
from yarn_env.physics.model import build_model  # noqa: E402
from yarn_env.scene import load_scene  # noqa: E402

H = 1e-3


def axial_force(model, q, v, system) -> float:
    """Largest |axial force| [N] (elastic + viscous) at ``q, v`` over the axial points."""
    model.newton_iterate(q, v, system.x_coast, system.cq, system.cv, 1, **system.aux)
    total = sum(t._nm for t in model.terms if getattr(t, "_nm", None) is not None)
    model.newton_iterate(q, v, system.x_coast, system.cq, system.cv, 0, **system.aux)
    return float(np.abs(total).max())


def newton(model, integ, system, state, x0, mixed: bool, n: int = 6) -> tuple[list, np.ndarray]:
    """Corrections ``cq max |dx|`` of ``n`` dense Newton steps from ``x0``; the last iterate."""
    x = x0.copy()
    if mixed:
        model.newton_iterate(state.q, state.v, x, system.cq, system.cv, 1, **system.aux)
    sizes = []
    for _ in range(n):
        r = system.residual(x).copy()
        integ._refresh(model, system, x, H)
        q, v = system.at(x)
        dx = np.linalg.solve(integ._band.to_dense(), r)
        sizes.append(system.cq * float(np.abs(dx).max()))
        if mixed:
            model.newton_iterate(q, v, dx, system.cq, system.cv, 2, **system.aux)
        x = x - dx
    model.newton_iterate(state.q, state.v, x, system.cq, system.cv, 0, **system.aux)
    return sizes, x


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--times", type=float, nargs="+", default=[0.0301, 0.0333, 0.0412, 0.0425, 0.0463],
                    help="times [s] at which the next step is solved")
    ap.add_argument("--seed", type=int, default=3, help="seed of the random commands (default 3)")
    args = ap.parse_args(argv)
    scene = load_scene("paper_piecing", ["solver.dt=1e-3"])
    print("t [s]   matrix  corrections [m, -]                                 "
          "axial force [N]: prediction / solution")
    for t_end in args.times:
        model = build_model(scene)
        integ = ReferenceGeneralizedAlpha(dt=H, newton_tol=scene.solver.newton_tol,
                                          max_iter=scene.solver.newton_max_iter)
        state = model.initial_state()
        integ.prepare(model, state)
        rng = np.random.default_rng(args.seed)
        k = 0
        while True:
            model.set_drive_velocity(state, scene.gripper.v_max * rng.uniform(-1.0, 1.0, 3))
            if (k + 1) * 0.01 >= t_end:
                break
            integ.advance(model, state, (k + 1) * 0.01)
            k += 1
        integ.advance(model, state, t_end)
        system = integ._system(model, state, H)
        x0 = integ._start_value(system, state, H).copy()
        for mixed in (False, True):
            sizes, x = newton(model, integ, system, state, x0, mixed)
            forces = ""
            if mixed:
                n_pred = axial_force(model, *[a.copy() for a in system.at(x0)], system)
                n_sol = axial_force(model, *[a.copy() for a in system.at(x)], system)
                forces = f"{n_pred:.3g} / {n_sol:.3g}"
            print(f"{t_end:.4f}  {'mixed' if mixed else 'exact':6s}  "
                  + " ".join(f"{c:8.1e}" for c in sizes) + f"   {forces}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
