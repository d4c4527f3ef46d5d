"""Soak test: many environment steps in one process, memory and failures counted.

``python benchmarks/soak.py [--steps N] [--scene FILE] [--seed S]`` runs ``N``
steps of ``yarn_env/YarnPiecing-v0`` (default 200 000) under uniform random
actions, resetting at every episode end, and prints the resident memory (RSS)
at the start, at checkpoints and at the end, with the number of episodes,
non-finite observations or rewards, and exceptions raised by ``step`` or
``reset`` (each is caught, counted and followed by a reset).

Example::

    from yarn_env.tools.soak import soak
    result = soak(steps=5000)
    result.rss_mb[-1] - result.rss_mb[0], result.non_finite, result.exceptions
"""
from __future__ import annotations

import argparse
import collections
import resource
import sys
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SoakResult", "rss_mb", "soak", "main"]


def rss_mb() -> float:
    """Resident memory of this process [MiB] (``/proc/self/statm``; the peak RSS
    from ``getrusage`` where there is no ``/proc``)."""
    try:
        with open("/proc/self/statm") as fh:
            pages = int(fh.read().split()[1])
        return pages * resource.getpagesize() / 2**20
    except OSError:  # pragma: no cover - not Linux
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10


@dataclass
class SoakResult:
    """What a soak run saw.

    Attributes
    ----------
    steps, episodes : int
    checkpoints : list of int, the step counts at which ``rss_mb`` was read (0 first)
    rss_mb : list of float [MiB], resident memory at the checkpoints
    non_finite : int, steps whose observation or reward had a NaN or inf
    exceptions : int, exceptions raised by ``step`` or ``reset``
    reasons : dict, episode-end reason (its first word) -> count
    wall_s : float
    """

    steps: int = 0
    episodes: int = 0
    checkpoints: list = field(default_factory=list)
    rss_mb: list = field(default_factory=list)
    non_finite: int = 0
    exceptions: int = 0
    reasons: dict = field(default_factory=dict)
    wall_s: float = 0.0


def soak(steps: int = 200_000, scene=None, seed: int = 0, checkpoints: int = 10,
         progress: bool = False, print_fn=None) -> SoakResult:
    """Run ``steps`` random-action steps of the piecing environment in this process.

    Parameters
    ----------
    steps : int
    scene : str or Path, optional; default the bundled ``paper_piecing.toml``
    seed : int; seeds the actions and the episode resets (``seed``, ``seed + 1``, ...)
    checkpoints : int; RSS readings between start and end
    print_fn : callable(str), optional; called with a table row at every checkpoint
    """
    import gymnasium as gym

    import yarn_env  # noqa: F401  (registers the environment)
    kwargs = {} if scene is None else {"scene": scene}
    env = gym.make("yarn_env/YarnPiecing-v0", **kwargs)
    rng = np.random.default_rng(seed)
    result = SoakResult()
    reasons: collections.Counter = collections.Counter()
    marks = set(np.linspace(0, steps, checkpoints + 2).round().astype(int).tolist())
    start = time.perf_counter()

    def checkpoint(k):
        result.checkpoints.append(k)
        result.rss_mb.append(rss_mb())
        if print_fn is not None:
            print_fn(f"| {k:>9d} | {result.rss_mb[-1]:9.1f} | {result.episodes:>8d} | "
                     f"{result.non_finite:>10d} | {result.exceptions:>10d} | "
                     f"{time.perf_counter() - start:8.1f} |")

    def reset():
        while True:
            try:
                env.reset(seed=seed + result.episodes)
                return
            except Exception:  # noqa: BLE001 - a soak test counts every failure
                result.exceptions += 1
                result.episodes += 1

    if print_fn is not None:
        print_fn("| steps     | RSS [MiB] | episodes | non-finite | exceptions | wall [s] |")
        print_fn("|-----------|-----------|----------|------------|------------|----------|")
    reset()
    checkpoint(0)
    for k in range(1, steps + 1):
        try:
            obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        except Exception:  # noqa: BLE001
            result.exceptions += 1
            result.episodes += 1
            reset()
        else:
            if not (np.all(np.isfinite(obs)) and np.isfinite(reward)):
                result.non_finite += 1
            if terminated or truncated:
                reasons[str(info.get("reason", "")).split(":")[0]] += 1
                result.episodes += 1
                reset()
        if k in marks:
            checkpoint(k)
    env.close()
    result.steps = steps
    result.reasons = dict(reasons)
    result.wall_s = time.perf_counter() - start
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/soak.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=200_000, help="environment steps (default 200000)")
    ap.add_argument("--scene", default=None, help="scene file (default: the bundled piecing scene)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--checkpoints", type=int, default=10, help="RSS readings between start and end")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.checkpoints < 0 or args.seed < 0:
        ap.error("--steps must be >= 1, --checkpoints and --seed >= 0")
    res = soak(args.steps, args.scene, args.seed, args.checkpoints, print_fn=print)
    growth = res.rss_mb[-1] - res.rss_mb[1] if len(res.rss_mb) > 2 else float("nan")
    print(f"\n{res.steps} steps, {res.episodes} episodes ({res.reasons}), {res.non_finite} non-finite, "
          f"{res.exceptions} exceptions, {res.steps / res.wall_s:.1f} steps/s; RSS "
          f"{res.rss_mb[0]:.1f} -> {res.rss_mb[-1]:.1f} MiB ({growth:+.1f} MiB after the first checkpoint)")
    return 0 if res.non_finite == 0 and res.exceptions == 0 else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
