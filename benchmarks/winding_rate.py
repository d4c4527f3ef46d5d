"""The winding environment's speed and what it winds, by Newton tolerance, in one process.

Usage::

    python benchmarks/winding_rate.py [--episodes 3] [--tol 1e-5 1e-6 1e-7] [--set SECTION.KEY=VALUE ...]

Each row plays the scripted baseline (the scene's ``[gripper] schedule``) in
``yarn_env/YarnWinding-v0`` on ``--episodes`` seeded draws (seeds 0, 1, ...) with
``solver.newton_tol`` set to the row's value, after one warm-up episode, and prints the
control steps per second, per control step the physics sub-steps and the rejected ones, per
sub-step the Newton corrections, and the winding at the end of the first episode (turns,
advance per turn, tension): a tolerance that changes those is not a speed-up.
"""
import argparse
import time

import numpy as np

from yarn_env.policies.schedules import ScheduleAgent
from yarn_env.winding.env import WindingEnv


def play(env, seed: int):
    """One scripted episode: ``(control steps, last info)``."""
    phases = [(ph.velocity, ph.duration) for ph in env.scene.gripper.schedule]
    agent = ScheduleAgent(phases, env.control_dt, env.v_max)
    env.reset(seed=seed)
    k, info = 0, {}
    while True:
        _, _, terminated, truncated, info = env.step(agent.action_at(k))
        k += 1
        if terminated or truncated:
            return k, info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--tol", type=float, nargs="+", default=[1e-5, 1e-6, 1e-7])
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args(argv)
    print("| newton_tol [m] | control steps/s | sub-steps / step | rejected / step | "
          "Newton / sub-step | result | turns | advance [mm] | tension [N] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for tol in args.tol:
        env = WindingEnv(overrides=[*args.overrides, f"solver.newton_tol={tol!r}"])
        play(env, 0)                                  # warm-up (compilation, caches)
        steps = sub = rejected = newton = 0
        first = None
        t0 = time.perf_counter()
        for seed in range(args.episodes):
            ig = env.integrator
            k, info = play(env, seed)
            steps += k
            sub += ig.steps
            rejected += ig.rejected
            newton += ig.newton_iterations
            first = first or info
        wall = time.perf_counter() - t0
        adv = first["min_advance"]
        print(f"| {tol:g} | {steps / wall:.1f} | {sub / steps:.1f} | {rejected / steps:.2f} | "
              f"{newton / max(sub, 1):.1f} | {first.get('reason', '')} | {first['turns']:.3f} | "
              f"{'-' if adv is None else f'{1e3 * adv:.3f}'} | {first['tension']:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
