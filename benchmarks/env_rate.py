"""Environment steps per second under uniform random actions, with the stepping counts.

Usage::

    python benchmarks/env_rate.py [--steps 400] [--split] [--set SECTION.KEY=VALUE ...]

``gym.make("yarn_env/YarnPiecing-v0")`` with its defaults (or ``--set`` overrides), 30 warm-up
steps, then ``--steps`` steps of uniform random actions (seed 0), resetting at the end of each
episode; prints steps/s and, per control step, the physics sub-steps, and per sub-step the
Newton corrections and Jacobians. ``--split`` also times the compiled advance of each
control step (:func:`yarn_env.solvers.ga_advance.ga_advance`, wrapped in a timer) and
prints it against the rest of a step (task, validity, observation, info: the Python around
it; the timer's own cost, about 0.2 us per call, is in the compiled share). To compare two versions of the code, run it in both
checkouts one after the other (``PYTHONPATH=<checkout>``), interleaved, on the same machine.
"""
import argparse
import time

import gymnasium as gym
import numpy as np

import yarn_env  # noqa: F401  (registers the environment)
from yarn_env.solvers import generalized_alpha


class AdvanceTimer:
    """Wall time [s] spent in the compiled advance while installed (a context manager that
    wraps ``generalized_alpha.ga.ga_advance`` and restores it on exit)."""

    def __init__(self):
        self.seconds = 0.0

    def __enter__(self):
        self._compiled = compiled = generalized_alpha.ga.ga_advance

        def timed(*args):
            t = time.perf_counter()
            try:
                return compiled(*args)
            finally:
                self.seconds += time.perf_counter() - t

        generalized_alpha.ga.ga_advance = timed
        return self

    def __exit__(self, *exc):
        generalized_alpha.ga.ga_advance = self._compiled


def run(env, steps, rng):
    """``(steps/s, [sub-steps, Newton corrections, Jacobians])`` over ``steps`` random steps."""
    u = env.unwrapped
    env.reset(seed=0)

    def counts():
        i = u.integrator
        return np.array([i.steps, i.newton_iterations, i.factorizations])

    total, c0, n = np.zeros(3), counts(), 0
    start = time.perf_counter()
    while n < steps:
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.action_space.shape)
                                                  .astype(np.float32))
        n += 1
        if terminated or truncated:       # the integrator's counters start again at reset
            total += counts() - c0
            env.reset()
            c0 = counts()
    total += counts() - c0
    return n / (time.perf_counter() - start), total


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=400, help="measured environment steps (default 400)")
    ap.add_argument("--split", action="store_true",
                    help="also time the compiled advance against the rest of a step")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="scene override, as yarn-env --set (repeatable)")
    args = ap.parse_args(argv)
    env = gym.make("yarn_env/YarnPiecing-v0", overrides=tuple(args.overrides))
    rng = np.random.default_rng(0)
    run(env, 30, rng)                     # warm-up (numba)
    if args.split:
        with AdvanceTimer() as timer:
            sps, (sub, newton, jac) = run(env, args.steps, rng)
    else:
        sps, (sub, newton, jac) = run(env, args.steps, rng)
    print(f"{sps:.0f} steps/s; sub-steps per control step {sub / args.steps:.1f}; per sub-step "
          f"{newton / sub:.2f} Newton corrections, {jac / sub:.2f} Jacobians")
    if args.split:
        step_ms = 1e3 / sps
        advance_ms = 1e3 * timer.seconds / args.steps
        print(f"per step {step_ms:.3f} ms: compiled advance {advance_ms:.3f} ms, the rest "
              f"{step_ms - advance_ms:.3f} ms ({100 * advance_ms / step_ms:.0f} % compiled)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
