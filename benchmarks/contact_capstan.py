"""The capstan law on the contact model: a table and a figure.

A yarn over a fixed drum (the scene of ``tests/physics/test_contact_physics.py``: the hanging side
free, the gripper side pulled at 3 cm/s) for wraps of pi/2, pi and 3 pi/2 and friction
0.1, 0.3, 0.5; the measured ``T_out / T_in`` against the capstan equation with the weight of
the wrapped arc, at 8 (half a turn only) and 32 elements.

    python benchmarks/contact_capstan.py [--plot docs/contact_capstan.png]
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_contact_physics import capstan_ratio  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", help="write the figure here (PNG)")
    args = ap.parse_args(argv)
    from tqdm import tqdm
    cases = [(t, mu, n) for n in (32, 8) for t in (0.5, 1.0, 1.5) for mu in (0.1, 0.3, 0.5)
             if n == 32 or t == 1.0]
    rows = []
    for turns, mu, n in tqdm(cases, desc="capstan runs"):
        try:
            ratio, ref = capstan_ratio(turns, mu, n)
        except ValueError:            # the yarn ran over the drum: no steady sliding
            ratio, ref = math.nan, math.nan
        rows.append((turns, mu, n, ratio, ref))
    print(f"{'wrap':>8} {'mu':>5} {'elements':>9} {'T_out/T_in':>11} {'capstan':>9} "
          f"{'e^(mu theta)':>13} {'error':>8}")
    for turns, mu, n, ratio, ref in rows:
        print(f"{turns:6.1f}pi {mu:5.2f} {n:9d} {ratio:11.4f} {ref:9.4f} "
              f"{math.exp(mu * turns * math.pi):13.4f} {ratio / ref - 1:+8.2%}")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for mu, color in zip((0.1, 0.3, 0.5), ("C0", "C1", "C2")):
            pts = [(t, r, f) for t, m, n, r, f in rows if m == mu and n == 32]
            ax.plot([p[0] * 180 for p in pts], [p[2] for p in pts], "-", color=color,
                    label=f"capstan equation, mu = {mu}")
            ax.plot([p[0] * 180 for p in pts], [p[1] for p in pts], "o", color=color,
                    label=f"simulated, 32 elements, mu = {mu}")
            pts8 = [(t, r) for t, m, n, r, f in rows if m == mu and n == 8]
            ax.plot([p[0] * 180 for p in pts8], [p[1] for p in pts8], "x", color=color,
                    markersize=9, label=f"simulated, 8 elements, mu = {mu}")
        ax.set_xlabel("wrap angle [deg]")
        ax.set_ylabel("T_out / T_in [-]")
        ax.set_yscale("log")
        ax.set_title("Yarn sliding over a drum: the capstan law\n(lines: the capstan equation "
                     "with the wrapped arc's weight, R = 30 mm at 180 deg, 10 mm else)",
                     fontsize=9)
        ax.legend(fontsize=7, ncol=1)
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"figure written to {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
