"""3D whips against the paper's element converged: the free end's error by element and mesh.

Usage::

    python benchmarks/damping_3d.py [--reference-elements 128] [--reference-dt 1.25e-4]
        [--plot docs/damping_3d.png]

Two whips: Case 2 (``scenes/paper_piecing.toml``, Table 3) and a second one of the Case 1
polyester yarn with another schedule (:data:`WHIP2`). For each, the beam element at
``--reference-elements`` and ``--reference-dt`` is the reference; every variant of
:data:`VARIANTS` runs at the scene's step (2e-3 s) and the table prints the free end's
distance from the reference at every report time [mm] and the largest. ``--plot`` draws
the free end's path (x-y and x-z) of the reference, the rod and the cable's rates.
"""
from __future__ import annotations

import argparse

import numpy as np

from yarn_env.scene import load_scene
from yarn_env.runtime.simulate import simulate

CASE2 = ["run.report_times=[0.0,0.02,0.04,0.06,0.08,0.1,0.12,0.13,0.14,0.16,0.18]"]
#: the Case 1 polyester yarn (Table 1) whipped with another schedule
WHIP2 = ["yarn.E_L=1.03e8", "yarn.diameter=0.00092", "yarn.linear_density=6.142e-4",
         "effects.viscosity.eta=3.7e8",
         "gripper.schedule=[{velocity=[0.0,2.0,1.0],duration=0.06},"
         "{velocity=[0.0,-3.0,2.0],duration=0.06},{velocity=[1.0,0.0,-2.0],duration=0.06}]",
         "run.report_times=[0.0,0.03,0.06,0.09,0.12,0.15,0.18]"]
#: (label, overrides)
VARIANTS = [("rod 8", ['model.element="rod"', "model.elements=8"]),
            ("rod 10", ['model.element="rod"', "model.elements=10"]),
            ("rod 16", ['model.element="rod"', "model.elements=16"]),
            ("rod 32", ['model.element="rod"', "model.elements=32"]),
            ("cable vector 8", ['model.element="cable"', "model.elements=8"]),
            ("cable vector 32", ['model.element="cable"', "model.elements=32"]),
            ("cable objective 32", ['model.element="cable"', "model.elements=32",
                                    'effects.viscosity.bending="objective"']),
            ("beam 8 (the paper's)", ['model.element="beam"', "model.elements=8"])]


def free_end(whip, overrides):
    """Report times [s] and the free end (n, 3) [mm]."""
    scene = load_scene("scenes/paper_piecing.toml", overrides=[*whip, *overrides])
    tr = simulate(scene)
    return tr.report_times, 1000.0 * tr.snapshots[:, 0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference-elements", type=int, default=128)
    ap.add_argument("--reference-dt", type=float, default=1.25e-4)
    ap.add_argument("--plot", default=None, help="write the free-end paths to this PNG")
    args = ap.parse_args(argv)
    ref_over = ['model.element="beam"', f"model.elements={args.reference_elements}",
                f"solver.dt={args.reference_dt}"]
    paths = {}
    for name, whip in (("Case 2", CASE2), ("whip 2", WHIP2)):
        times, ref = free_end(whip, ref_over)
        paths[name] = {"reference": ref}
        print(f"\n{name}: free end's distance [mm] from the beam at {args.reference_elements} "
              f"elements, dt {args.reference_dt:g} s, at t = "
              + ", ".join(f"{t:g}" for t in times[1:]))
        print(f"{'variant':22s} {'max':>6s}  per report time")
        for label, over in VARIANTS:
            _, got = free_end(whip, over)
            paths[name][label] = got
            err = np.linalg.norm(got - ref, axis=1)[1:]
            print(f"{label:22s} {err.max():6.1f}  " + " ".join(f"{e:6.1f}" for e in err))
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(2, 2, figsize=(10, 8))
        for row, (name, runs) in enumerate(paths.items()):
            for col, (i, j, lab) in enumerate(((0, 1, "y"), (0, 2, "z"))):
                ax = axes[row, col]
                for label in ("reference", "rod 8", "rod 32", "cable vector 32",
                              "cable objective 32"):
                    p = runs[label]
                    style = {"reference": dict(color="k", lw=2.5)}.get(label, dict(lw=1.2))
                    ax.plot(p[:, i], p[:, j], marker="o", ms=3,
                            label="beam converged" if label == "reference" else label, **style)
                ax.set_xlabel("x [mm]")
                ax.set_ylabel(f"{lab} [mm]")
                ax.set_title(f"{name}: free end, x-{lab}")
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"\nwritten {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
