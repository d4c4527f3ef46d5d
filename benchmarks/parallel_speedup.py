"""Serial against Ray workers: the wall time of whole commands, and that their results agree.

Usage::

    python benchmarks/parallel_speedup.py [--workers 2] [--episodes 10] [--demo-episodes 4]
        [--population 12] [--elites 3] [--iterations 5] [--scene scenes/piecing_random.toml]

Runs, each as a fresh process (so every wall time includes Python's start,
the numba cache load and, with workers, Ray's start and each worker's own
imports and cache load)::

    python -m agents.evaluate --agent table3 --scene SCENE --episodes E --json [--workers W]
    python -m agents.demos --scene SCENE --episodes D --population P --elites K
        --iterations I --out FILE [--workers W]

(the planner settings default to those of ``agents.evaluate --agent planner``).

and prints a table of wall times, the speed-up, and whether the per-episode
records (evaluate) and every array (demos) equal the serial run's, with the
machine's load average (a speed-up needs free cores).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def timed_command(args: list[str]) -> tuple[float, str]:
    """Run ``python -m ARGS``; (wall seconds, stdout). Raises on a non-zero exit."""
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
    return wall, proc.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scene", default="scenes/piecing_random.toml")
    ap.add_argument("--episodes", type=int, default=10, help="table3 evaluation episodes")
    ap.add_argument("--demo-episodes", type=int, default=4, help="planner demonstration episodes")
    ap.add_argument("--population", type=int, default=12)
    ap.add_argument("--elites", type=int, default=3)
    ap.add_argument("--iterations", type=int, default=5)
    args = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    rows = []
    ev = ["agents.evaluate", "--agent", "table3", "--scene", args.scene,
          "--episodes", str(args.episodes), "--json"]
    t1, out1 = timed_command(ev)
    tw, outw = timed_command(ev + ["--workers", str(args.workers)])
    same = json.loads(out1)["per_episode"] == json.loads(outw)["per_episode"]
    rows.append((f"agents.evaluate table3, {args.episodes} episodes", t1, tw, same))
    with tempfile.TemporaryDirectory() as tmp:
        demo = ["agents.demos", "--scene", args.scene, "--episodes", str(args.demo_episodes),
                "--population", str(args.population), "--elites", str(args.elites),
                "--iterations", str(args.iterations), "--force"]
        t1, _ = timed_command(demo + ["--out", str(Path(tmp) / "serial.npz")])
        tw, _ = timed_command(demo + ["--out", str(Path(tmp) / "ray.npz"),
                                      "--workers", str(args.workers)])
        a, b = np.load(Path(tmp) / "serial.npz"), np.load(Path(tmp) / "ray.npz")
        same = set(a.files) == set(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
        rows.append((f"agents.demos planner (population {args.population}, iterations "
                     f"{args.iterations}), {args.demo_episodes} episodes", t1, tw, same))
    w = max(len(r[0]) for r in rows)
    print(f"{os.cpu_count()} cores; 1-minute load average {load0:.1f} at the start, "
          f"{os.getloadavg()[0]:.1f} at the end (other work on the machine shows here)")
    print(f"{'command':<{w}}  serial [s]  {args.workers} workers [s]  speed-up  identical")
    for name, t1, tw, same in rows:
        print(f"{name:<{w}}  {t1:10.1f}  {tw:13.1f}  {t1 / tw:8.2f}  {'yes' if same else 'NO'}")
    return 0 if all(r[3] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
