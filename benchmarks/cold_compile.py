"""Cold numba compilation: the first ``simulate`` of ``paper_drop`` and the first env step.

Usage::

    python benchmarks/cold_compile.py [TREE[@VAR=VALUE,...] ...] [--runs 2] [--top 12]

Each run is a fresh Python process with an empty ``NUMBA_CACHE_DIR`` (a temporary directory)
that simulates ``paper_drop`` to 0.01 s and then makes ``yarn_env/YarnPiecing-v0``, resets
it (seed 0) and takes one step. With TREEs (checkouts of this repository) each process
imports ``yarn_env`` from one of them (``PYTHONPATH=TREE``) and the runs go round the trees
in turn (TREE 1, TREE 2, TREE 1, TREE 2, ...), so that a busy machine slows all of them
alike; without, the installed ``yarn_env``. ``TREE@VAR=VALUE,...`` sets environment
variables for that tree's runs (``.@YARN_ENV_WARMUP=0``: this checkout without the warm-up
process of :mod:`yarn_env.runtime.warmup`, ``=1``: with it even on a busy machine; its compile time
is not in the CPU column).

Prints, per run, the process's wall time (its start and interpreter included), its CPU
time, the simulate and env parts and the number of numba compilations; then, per tree, the
dispatchers with the most compile time of their own (callees' compilations excluded; the
mean over the runs) and those compiled for more than one signature.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict

#: what a run compiles: the first simulate and the first env step of a fresh process
_CHILD = r'''
import json, resource, sys, time
from numba.core import event
from numba.core.dispatcher import Dispatcher

own, total, stack, count = {}, {}, [], [0]

class Listener(event.Listener):
    def on_start(self, ev):
        stack.append([time.perf_counter(), 0.0])

    def on_end(self, ev):
        t0, callees = stack.pop()
        dt = time.perf_counter() - t0
        if stack:
            stack[-1][1] += dt
        d = ev.data.get("dispatcher")
        f = d.py_func if d is not None else None
        name = f"{(f.__module__ or '?').rsplit('.', 1)[-1]}.{f.__qualname__}" if f else "?"
        own[name] = own.get(name, 0.0) + dt - callees
        total[name] = total.get(name, 0.0) + dt
        count[0] += 1

event.register("numba:compile", Listener())
t0 = time.perf_counter()
import gymnasium as gym
import numpy as np
import yarn_env
from yarn_env.scene import load_scene
from yarn_env.runtime.simulate import simulate
t1 = time.perf_counter()
simulate(load_scene("paper_drop", ["run.t_end=0.01", "run.report_times=[0.01]"]))
t2 = time.perf_counter()
env = gym.make("yarn_env/YarnPiecing-v0")
env.reset(seed=0)
env.step(np.zeros(3, np.float32))
t3 = time.perf_counter()
ru = resource.getrusage(resource.RUSAGE_SELF)
import gc
multi = sorted(f"{(o.py_func.__module__ or '?').rsplit('.', 1)[-1]}.{o.py_func.__qualname__}"
               f" x{len(o.overloads)}" for o in gc.get_objects()
               if isinstance(o, Dispatcher) and len(o.overloads) > 1)
json.dump(dict(package=yarn_env.__file__, imports=t1 - t0, simulate=t2 - t1, env=t3 - t2,
               cpu=ru.ru_utime + ru.ru_stime, own=own, total=total, multi=multi,
               compiles=count[0]), sys.stdout)
'''


def parse_tree(spec: str) -> tuple[str, dict]:
    """``TREE[@VAR=VALUE,...]`` as ``(TREE, {VAR: VALUE})``."""
    path, _, extra = spec.partition("@")
    env = {}
    for item in filter(None, extra.split(",")):
        var, eq, value = item.partition("=")
        if not eq or not var:
            raise ValueError(f"TREE {spec!r}: expected VAR=VALUE after '@', got {item!r}")
        env[var] = value
    return path, env


def run_once(spec: str | None) -> dict:
    """One cold run in a fresh process (``spec``: ``TREE[@VAR=VALUE,...]``; None: installed)."""
    env = dict(os.environ)
    tree = None
    if spec is not None:
        tree, extra = parse_tree(spec)
        env.update(extra)
        env["PYTHONPATH"] = os.path.abspath(tree)
    with tempfile.TemporaryDirectory(prefix="yarn_env_cold_") as cache:
        env["NUMBA_CACHE_DIR"] = cache
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True,
                             text=True, cwd=tree or None)
        wall = time.perf_counter() - start
    if out.returncode != 0:
        raise RuntimeError(f"the cold run for {tree or 'the installed package'} failed:\n"
                           f"{out.stderr[-3000:]}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["wall"] = wall
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trees", nargs="*",
                    help="checkouts to compare (default: the installed yarn_env)")
    ap.add_argument("--runs", type=int, default=2, help="cold runs per tree (default 2)")
    ap.add_argument("--top", type=int, default=12, help="dispatchers listed per tree (default 12)")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error(f"--runs must be at least 1, got {args.runs}")
    trees = args.trees or [None]
    for spec in args.trees:
        try:
            tree, _ = parse_tree(spec)
        except ValueError as exc:
            ap.error(str(exc))
        if not os.path.isdir(os.path.join(tree, "yarn_env")):
            ap.error(f"TREE {tree!r} has no yarn_env package")
    label = {t: (t or "installed") for t in trees}
    w = max(8, *(len(x) for x in label.values()))
    results = defaultdict(list)
    print(f"{'tree':<{w}} {'run':>3} {'wall s':>7} {'cpu s':>6} {'import':>6} {'simulate':>8} "
          f"{'env':>5} {'compiles':>8}")
    for r in range(args.runs):
        for tree in trees:
            res = run_once(tree)
            results[tree].append(res)
            print(f"{label[tree]:<{w}} {r + 1:>3} {res['wall']:7.1f} {res['cpu']:6.1f} "
                  f"{res['imports']:6.1f} {res['simulate']:8.1f} {res['env']:5.1f} "
                  f"{res['compiles']:8d}", flush=True)
    if len(trees) > 1 or args.runs > 1:
        print(f"\n{'tree':<{w}} {'mean wall s':>11} {'min':>6} {'max':>6} {'mean cpu s':>10}")
        for tree in trees:
            walls = [x["wall"] for x in results[tree]]
            cpus = [x["cpu"] for x in results[tree]]
            print(f"{label[tree]:<{w}} {sum(walls) / len(walls):11.1f} {min(walls):6.1f} "
                  f"{max(walls):6.1f} {sum(cpus) / len(cpus):10.1f}")
    for tree in trees:
        runs = results[tree]
        own, total = defaultdict(float), defaultdict(float)
        for x in runs:
            for k, v in x["own"].items():
                own[k] += v / len(runs)
                total[k] += x["total"][k] / len(runs)
        print(f"\n{label[tree]} ({runs[0]['package']}): compile time per dispatcher [s], "
              f"mean of {len(runs)}")
        print(f"  {'own':>6} {'with callees':>12}  dispatcher")
        for k, v in sorted(own.items(), key=lambda kv: -kv[1])[:args.top]:
            print(f"  {v:6.2f} {total[k]:12.2f}  {k}")
        if runs[0]["multi"]:
            print("  more than one signature: " + ", ".join(runs[0]["multi"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
