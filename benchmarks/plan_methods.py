"""Planning for moved cells: the cross-entropy search against the gradient search.

Usage::

    python benchmarks/plan_methods.py [--methods cem gradient] [--refine]

Ten variants of ``scenes/piecing_contact.toml`` (the cell of docs/agents.md, "A moved cell
under contact"): the eye moved by 1 cm along +-x, +-y, +-z and two diagonals, and the yarn
20 % softer and stiffer. Each is planned by ``yarn-env plan --json --check-draws 0
--method M`` with the default settings, one process at a time; the table prints whether
the plan pieces the cell as written (the environment's judgement), the schedules
simulated and the wall time.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: the bundled eye centre of piecing_contact.toml [m]
EYE = np.array([0.2845, 0.0171, 0.0870])
_D = 0.01 / np.sqrt(2.0)
MOVES = {"+x": (0.01, 0, 0), "-x": (-0.01, 0, 0), "+y": (0, 0.01, 0), "-y": (0, -0.01, 0),
         "+z": (0, 0, 0.01), "-z": (0, 0, -0.01), "+y+z": (0, _D, _D), "+x-z": (_D, 0, -_D)}


def variants() -> dict[str, list[str]]:
    """``{name: --set overrides}`` of the ten cells."""
    out = {k: ["hook.position=[" + ", ".join(f"{x:.6f}" for x in EYE + np.array(v)) + "]"]
           for k, v in MOVES.items()}
    out["E -20 %"] = ["yarn.E_L=1.944e8"]
    out["E +20 %"] = ["yarn.E_L=2.916e8"]
    return out


def plan(method: str, overrides: list[str], extra: list[str]) -> dict:
    cmd = [sys.executable, "-m", "yarn_env", "plan", str(ROOT / "scenes/piecing_contact.toml"),
           "--json", "--check-draws", "0", "--method", method, *extra]
    for o in overrides:
        cmd += ["--set", o]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    try:
        j = json.loads(r.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        return {"success": None, "evaluations": None, "wall": wall, "error": r.stderr[-300:]}
    refined = j.get("refined")
    return {"success": j["success"], "contact": j["contact"], "evaluations": j["evaluations"],
            "wall": wall, "refined": None if refined is None else refined["success"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--methods", nargs="+", default=["cem", "gradient"])
    ap.add_argument("--refine", action="store_true",
                    help="plan with --refine (every schedule scored at two resolutions too)")
    args = ap.parse_args(argv)
    extra = ["--refine"] if args.refine else []
    rows = {}
    for name, over in variants().items():
        rows[name] = {m: plan(m, over, extra) for m in args.methods}
        print(name, {m: (r["success"], r["evaluations"], round(r["wall"], 1))
                     for m, r in rows[name].items()}, file=sys.stderr, flush=True)
    head = " | ".join(f"{m}: pieced / schedules / wall [s]" for m in args.methods)
    print(f"| cell | {head} |")
    print("|---|" + "---|" * len(args.methods))
    for name, r in rows.items():
        cells = " | ".join(f"{'yes' if r[m]['success'] else 'no'} / {r[m]['evaluations']} / "
                           f"{r[m]['wall']:.0f}" for m in args.methods)
        print(f"| {name} | {cells} |")
    for m in args.methods:
        won = sum(bool(r[m]["success"]) for r in rows.values())
        wall = sum(r[m]["wall"] for r in rows.values())
        both = sum(bool(r[m]["success"] and r[m]["refined"]) for r in rows.values())
        print(f"{m}: {won} of {len(rows)} pieced, {wall:.0f} s in all"
              + (f"; {both} pieced at both resolutions" if args.refine else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
