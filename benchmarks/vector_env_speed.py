"""Env steps per second of the native vector env against SyncVectorEnv and one env.

Usage::

    python benchmarks/vector_env_speed.py [--steps 20] [--n 1 4 16] [--threads 1 2] [--scene paper_piecing]

For each N, in this one process and under the same seeded uniform random
actions (``--steps`` control steps per env, autoresets included): the native
vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``,
:mod:`yarn_env.piecing.vector_env`) and gymnasium's ``SyncVectorEnv`` of N
``gymnasium.make`` envs (``vectorization_mode="sync"``); and once the single
env (``gymnasium.make``) stepped ``--steps`` times. The native vector env runs
once for each of ``--threads`` (its ``threads=`` argument: the yarns advanced
side by side on that many threads; counts above N are skipped). Prints a table
of env steps (N x steps), wall time, steps/s and the ratio to the single env, and
whether the native and sync runs returned the same rewards and flags (they
must: same seeds, same trajectories). Each row is warmed by one step first
(numba's cache load and compilation are not timed). ``cpu s`` is the process's
CPU time: ``cpu s / wall s`` is the cores the run got (on a loaded machine
fewer than its threads).

Last, for the largest N on one thread, the shares of the CPU time (each
thread's CPU clock around the calls): in the compiled calls that release the GIL
(:func:`yarn_env.solvers.ga_advance.ga_advance` and the contact check
:func:`yarn_env.piecing.contact_kernels.check_intervals`), in the rest of the
pool's jobs (:func:`yarn_env.piecing.vector_env.step_all`: Python that holds the
GIL) and outside them (the calling thread alone: actions, infos, autoresets);
and the speed-up on 2 threads that they allow, the jobs sharing two cores and
one GIL, the rest serial: a measure that the machine's load does not change.
And the cost of batching one step's infos per env,
:func:`yarn_env.piecing.vector_env.add_info` against gymnasium's
``VectorEnv._add_info`` (the rule it follows) in the same process.
"""
from __future__ import annotations

import argparse
import threading
import time

import gymnasium as gym
import numpy as np

import yarn_env  # noqa: F401  (registers the environment)

ENV_ID = "yarn_env/YarnPiecing-v0"


def run_vector(mode: str, n: int, steps: int, scene: str, seed: int = 0, threads: int | None = None) -> dict:
    """Step a vector env of ``n`` envs ``steps`` times (the native one on ``threads``
    threads); wall time and the returned batches."""
    kwargs = {} if threads is None else {"threads": threads}
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode=mode, scene=scene, **kwargs)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (steps, n, 3)).astype(np.float32)
    envs.reset(seed=seed)
    envs.step(np.zeros((n, 3), np.float32))  # warm
    envs.reset(seed=seed)
    rewards, flags = [], []
    start, cpu = time.perf_counter(), time.process_time()
    for a in actions:
        _, r, term, trunc, _ = envs.step(a)
        rewards.append(r)
        flags.append(term | trunc)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    envs.close()
    return {"steps": n * steps, "wall_s": wall, "cpu_s": cpu, "rewards": np.array(rewards),
            "flags": np.array(flags)}


def nogil_share(n: int, steps: int, scene: str) -> dict:
    """CPU seconds, for ``n`` envs on one thread: in the GIL-free compiled calls, in the
    pool's jobs (``step_all``, which holds them) and in all."""
    from yarn_env.piecing import contact_kernels, vector_env
    from yarn_env.solvers import ga_advance
    spent = {"ga_advance": 0.0, "check_intervals": 0.0, "step_all": 0.0}
    lock = threading.Lock()
    originals = {"ga_advance": (ga_advance, ga_advance.ga_advance),
                 "check_intervals": (contact_kernels, contact_kernels.check_intervals),
                 "step_all": (vector_env, vector_env.step_all)}

    def timed(name, f):
        def call(*args):
            t0 = time.thread_time()
            try:
                return f(*args)
            finally:
                with lock:
                    spent[name] += time.thread_time() - t0
        return call

    for name, (module, f) in originals.items():
        setattr(module, name, timed(name, f))
    try:
        envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", scene=scene,
                            threads=1)
        actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, 3)).astype(np.float32)
        envs.reset(seed=0)
        envs.step(np.zeros((n, 3), np.float32))  # warm
        envs.reset(seed=0)
        spent.update(dict.fromkeys(spent, 0.0))
        cpu = time.process_time()
        for a in actions:
            envs.step(a)
        cpu = time.process_time() - cpu
        envs.close()
    finally:
        for name, (module, f) in originals.items():
            setattr(module, name, f)
    return {"cpu_s": cpu, **spent}


def run_single(steps: int, scene: str, seed: int = 0) -> dict:
    env = gym.make(ENV_ID, scene=scene)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (steps, 3)).astype(np.float32)
    env.reset(seed=seed)
    env.step(np.zeros(3, np.float32))  # warm
    env.reset(seed=seed)
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    wall = time.perf_counter() - start
    env.close()
    return {"steps": steps, "wall_s": wall}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20, help="control steps per env (default 20)")
    ap.add_argument("--n", type=int, nargs="+", default=[1, 4, 16], help="numbers of envs (default 1 4 16)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                    help="threads of the native vector env (default 1 2)")
    ap.add_argument("--scene", default="paper_piecing", help="scene (default paper_piecing)")
    args = ap.parse_args(argv)
    single = run_single(args.steps, args.scene)
    base = single["steps"] / single["wall_s"]
    rows = [("single env (gymnasium.make)", 1, 1, single["steps"], single["wall_s"], None, base, "")]
    for n in args.n:
        try:
            sync = run_vector("sync", n, args.steps, args.scene)
        except AttributeError:
            # gymnasium's SyncVectorEnv cannot batch an info key that is None in some envs
            # and a dict in others: info["contact"] once one env touches the hook
            sync = None
        for threads in sorted({min(t, n) for t in args.threads}):
            native = run_vector("vector_entry_point", n, args.steps, args.scene, threads=threads)
            same = "" if sync is None else (
                "same" if np.array_equal(native["rewards"], sync["rewards"])
                and np.array_equal(native["flags"], sync["flags"]) else "DIFFERENT")
            rows.append(("native vector env", n, threads, native["steps"], native["wall_s"], native["cpu_s"],
                         native["steps"] / native["wall_s"], same))
        if sync is None:
            print(f"N = {n}: SyncVectorEnv failed (it cannot batch info['contact'], None in some "
                  "envs and a dict in others): no sync row")
        else:
            rows.append(("SyncVectorEnv", n, 1, sync["steps"], sync["wall_s"], sync["cpu_s"],
                         sync["steps"] / sync["wall_s"], ""))
    print(f"{args.scene}, uniform random actions, {args.steps} control steps per env")
    print(f"{'env':30s} {'N':>3s} {'threads':>7s} {'steps':>6s} {'wall s':>8s} {'cpu s':>7s} {'steps/s':>8s} "
          f"{'x single':>9s}  native == sync")
    for name, n, threads, steps, wall, cpu, rate, same in rows:
        cpu_text = f"{cpu:7.2f}" if cpu is not None else f"{'':7s}"
        print(f"{name:30s} {n:3d} {threads:7d} {steps:6d} {wall:8.2f} {cpu_text} {rate:8.1f} "
              f"{rate / base:9.2f}  {same}")
    n = max(args.n)
    share = nogil_share(n, args.steps, args.scene)
    total = share["cpu_s"]
    free = share["ga_advance"] + share["check_intervals"]   # in the jobs, without the GIL
    held = share["step_all"] - free                          # in the jobs, with the GIL
    serial = total - share["step_all"]                       # the calling thread's own
    # 2 threads: the jobs share 2 cores and 1 GIL, the rest runs alone
    bound = total / (serial + max(share["step_all"] / 2, held))
    print(f"N = {n}, 1 thread: {total:.2f} s CPU, of it GIL-free compiled calls {free / total:.0%} "
          f"(ga_advance {share['ga_advance']:.2f} s, check_intervals {share['check_intervals']:.2f} s), "
          f"Python in the pool's jobs {held / total:.0%}, outside them {serial / total:.0%}: "
          f"at most {bound:.2f} x on 2 threads")
    info_us, gym_us = info_cost(n, args.scene)
    print(f"N = {n}: batching one step's infos {info_us:.1f} us per env (vector_env.add_info) "
          f"against {gym_us:.1f} us by gymnasium's VectorEnv._add_info ({gym_us / info_us:.2f} x)")


def info_cost(n, scene, repeat=200):
    """Per env [us]: :func:`yarn_env.piecing.vector_env.add_info` and gymnasium's
    ``VectorEnv._add_info`` on the infos of one step of ``n`` envs (the best of 5 rounds)."""
    from gymnasium.vector import VectorEnv

    from yarn_env.piecing.vector_env import add_info
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", scene=scene)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    infos = envs.step_each(list(range(n)), rng.uniform(-1, 1, (n, 3)))[4]
    envs.close()

    class _Gym(VectorEnv):
        num_envs = n

    gym_env = _Gym()

    def best(fn):
        out = []
        for _ in range(5):
            start = time.perf_counter()
            for _ in range(repeat):
                vector = {}
                for i, info in enumerate(infos):
                    vector = fn(vector, info, i)
            out.append((time.perf_counter() - start) / repeat / n * 1e6)
        return min(out)

    return best(lambda v, info, i: add_info(v, info, i, n)), best(gym_env._add_info)


if __name__ == "__main__":
    main()
