"""The cost of one decision of a trained MLP policy: :mod:`yarn_env.policies.policy` (NumPy) against
stable-baselines3's ``model.predict`` (torch) on the same weights.

Usage::

    python benchmarks/policy_decision.py [--repeats 2000] [--obs-dim 34]

For PPO and SAC with the shipped hyperparameters' network (``net_arch=[64, 64]``,
``agents/hyperparams/*.yml``) and a wider one, prints the median wall time per decision
(one observation, VecNormalize's normalization included) in microseconds, and the
largest difference of the two actions over the timed observations. ``--obs-dim 34``: the
27 node positions of the 8-element yarn, the hook pose (6) and the time (1).
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np


def _median_us(fn, observations) -> float:
    times = []
    for obs in observations:
        t0 = time.perf_counter()
        fn(obs)
        times.append(time.perf_counter() - t0)
    return 1e6 * float(np.median(times))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=2000, help="decisions timed per row (default 2000)")
    ap.add_argument("--obs-dim", type=int, default=34, help="observation size (default 34)")
    args = ap.parse_args(argv)

    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.export import policy_arrays
    from yarn_env.policies.policy import NumpyPolicy

    torch.set_num_threads(1)
    n = args.obs_dim

    class Spaces(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (n,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)

        def reset(self, *, seed=None, options=None):
            return np.zeros(n, np.float32), {}

        def step(self, action):
            return np.zeros(n, np.float32), 0.0, True, False, {}

    rng = np.random.default_rng(0)
    observations = rng.normal(0, 1, (args.repeats, n)).astype(np.float32)
    print(f"{'model':<18}{'numpy [us]':>12}{'sb3 [us]':>12}{'max |diff|':>12}")
    for algo, arch in ((PPO, [64, 64]), (SAC, [64, 64]), (PPO, [256, 256]), (SAC, [256, 256])):
        venv = VecNormalize(DummyVecEnv([Spaces]))
        venv.obs_rms.mean = rng.normal(0, 1, n)
        venv.obs_rms.var = rng.uniform(0.1, 2.0, n)
        venv.training = False
        extra = dict(buffer_size=10, learning_starts=0) if algo is SAC else dict(n_steps=8, batch_size=8)
        model = algo("MlpPolicy", venv, policy_kwargs=dict(net_arch=arch), device="cpu", seed=0, **extra)
        policy = NumpyPolicy(policy_arrays(model, venv))
        numpy_us = _median_us(policy.predict, observations)
        sb3_us = _median_us(lambda o: model.predict(venv.normalize_obs(o), deterministic=True), observations)
        diff = np.abs(policy.predict(observations)[0]
                      - model.predict(venv.normalize_obs(observations), deterministic=True)[0]).max()
        name = f"{algo.__name__} {arch}"
        print(f"{name:<18}{numpy_us:12.1f}{sb3_us:12.1f}{diff:12.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
