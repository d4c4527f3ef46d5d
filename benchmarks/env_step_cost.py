"""What a control step under random gripper actions costs, and what cheaper stepping loses.

Usage::

    python benchmarks/env_step_cost.py [--control-steps 15] [--seed 3]

Drives the bundled piecing scene's yarn (the cable element, the scene's effects) with
uniform random gripper velocities (up to ``v_max`` per component, a new one every
``env.control_dt``), as the environment does under random actions, and prints one row per
stepping choice: generalized-alpha steps, Newton corrections and Jacobians per control step,
milliseconds per control step, and the largest node distance at the end to a run at
dt = 2.5e-5 s (the accuracy the choice keeps). ``start_h`` is the first step after a
velocity jump, the start of steps growing twofold, backward Euler below dt / 2
(:class:`yarn_env.solvers.GeneralizedAlpha`; 0: the former halvings of ``dt`` until the
gripper's element turns by less than ``jump_tol`` per step); ``dt`` and ``newton_tol``
are the scene's ``[solver]`` keys (the scene's value where the row shows ``-``).
"""
import argparse
import sys
import time

import numpy as np

from yarn_env.tools.bench import format_table
from yarn_env.physics.model import build_model
from yarn_env.scene import load_scene
from yarn_env.solvers import make_integrator

CHOICES = [  # dt [s], start_h [s] (0: halvings to jump_tol), newton_tol (None: the scene's)
    (1e-3, 0.0, 1e-6), (1e-3, 0.0, 1e-5), (2e-3, 0.0, 1e-5),         # halvings after a jump
    (1e-3, 1e-5, 1e-5), (1e-3, 3e-5, 1e-6), (1e-3, 3e-5, 1e-5),      # backward Euler start
    (1e-3, 1e-4, 1e-5), (2e-3, 1e-5, 1e-5), (2e-3, 3e-5, 1e-5), (2e-3, 3e-5, 3e-5),
    (5e-3, 3e-5, 1e-5),
]
REFERENCE = (2.5e-5, 0.0, 1e-8)   # fine steps, the halvings after a jump


def drive(dt, start_h, n_ctrl, seed, newton_tol=None):
    """Final node positions and the integrator's counters after ``n_ctrl`` random commands."""
    over = [f"solver.dt={dt!r}"]
    if newton_tol is not None:
        over.append(f"solver.newton_tol={newton_tol!r}")
    scene = load_scene("paper_piecing", over)
    model = build_model(scene)
    integ = make_integrator(scene.solver)
    integ.start_h = start_h
    state = model.initial_state()
    integ.prepare(model, state)
    rng = np.random.default_rng(seed)
    control_dt, v_max = 0.01, scene.gripper.v_max
    start = time.perf_counter()
    for k in range(n_ctrl):
        model.set_drive_velocity(state, v_max * rng.uniform(-1.0, 1.0, 3))
        integ.advance(model, state, (k + 1) * control_dt)
    wall = time.perf_counter() - start
    return model.positions(state.q), integ, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--control-steps", type=int, default=15, help="random commands (10 ms each)")
    ap.add_argument("--seed", type=int, default=3, help="seed of the random commands")
    args = ap.parse_args(argv)
    n = args.control_steps
    drive(1e-3, 1e-5, 2, args.seed)              # warm-up (numba)
    ref = drive(*REFERENCE[:2], n, args.seed, REFERENCE[2])[0]
    rows = []
    for dt, start_h, tol in CHOICES:
        pos, integ, wall = drive(dt, start_h, n, args.seed, tol)
        err = float(np.max(np.linalg.norm(pos - ref, axis=1)))
        rows.append((f"{dt:g}", f"{start_h:g}", "-" if tol is None else f"{tol:g}",
                     f"{integ.steps / n:.1f}", f"{integ.newton_iterations / n:.0f}",
                     f"{integ.newton_iterations / max(integ.steps, 1):.1f}",
                     f"{integ.factorizations / max(integ.steps, 1):.1f}",
                     f"{integ.factorizations / n:.0f}",
                     f"{1e3 * wall / n:.2f}", f"{1e3 * err:.2f}"))
    print(format_table(("dt [s]", "start_h [s]", "newton_tol", "steps/ctrl", "Newton/ctrl",
                        "Newton/step", "Jacobians/step", "Jacobians/ctrl", "ms/ctrl", "error [mm]"),
                       rows))
    print(f"{n} random commands, seed {args.seed}; error: largest node distance at the end to "
          f"dt = {REFERENCE[0]:g} s with halvings after a jump and newton_tol {REFERENCE[2]:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
