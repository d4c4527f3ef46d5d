"""Train a stable-baselines3 agent on the piecing environment.

    python -m agents.train --scene scenes/piecing_random.toml --algo ppo|sac --steps N --out DIR
                           [--n-envs 2] [--seed 0] [--eval-freq 2000] [--eval-episodes 10] [--tensorboard]

Writes ``DIR/model.zip``, ``DIR/vecnormalize.pkl`` (observation and reward
normalization, which helps here: positions are O(0.1 m), rewards O(1)),
``DIR/evaluations.npz`` (stable-baselines3's EvalCallback, with success
rates), ``DIR/curve.csv`` and ``DIR/curve.png`` (the training curve), and
``DIR/tb/`` TensorBoard logs with ``--tensorboard``. An existing ``DIR/model.zip``
is never overwritten (choose another ``--out`` or pass ``--force``).
"""
from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

ALGOS = ("ppo", "sac")


def _vec_env(scene, n_envs, seed, subproc, overrides=()):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from .evaluate import make_env
    cls = SubprocVecEnv if (subproc and n_envs > 1) else DummyVecEnv
    return make_vec_env(lambda: make_env(scene, overrides=tuple(overrides)), n_envs=n_envs, seed=seed,
                        vec_env_cls=cls)


class ProgressCallback:
    """A tqdm bar over timesteps (stable-baselines3's own bar needs ``rich``)."""

    def __new__(cls, total):
        from stable_baselines3.common.callbacks import BaseCallback
        from tqdm import tqdm

        class _Bar(BaseCallback):
            def _on_training_start(self):
                self.bar = tqdm(total=total, unit="step", desc="train")

            def _on_step(self):
                self.bar.update(self.training_env.num_envs)
                return True

            def _on_training_end(self):
                self.bar.close()

        return _Bar()


def train(scene: str, algo: str, steps: int, out: Path, n_envs: int = 2, seed: int = 0,
          eval_freq: int = 2000, eval_episodes: int = 10, tensorboard: bool = False,
          force: bool = False, subproc: bool = True, overrides=(), n_steps: int | None = None,
          resume: Path | None = None):
    """Train and save; returns the trained model.

    ``overrides`` are ``section.key=value`` strings applied to the scene;
    ``n_steps`` PPO's rollout length per environment (default 512 / n_envs);
    ``resume`` a folder of an earlier run to continue (its model and normalization).
    """
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    if algo not in ALGOS:
        raise ValueError(f"--algo {algo!r}: expected one of {ALGOS}")
    out = Path(out)
    if (out / "model.zip").exists() and not force:
        raise FileExistsError(f"--out {out}: a trained model is there already; pass --force to replace it")
    out.mkdir(parents=True, exist_ok=True)
    raw = _vec_env(scene, n_envs, seed, subproc, overrides)
    if resume is not None:
        venv = VecNormalize.load(str(Path(resume) / "vecnormalize.pkl"), raw)
        venv.training = True
    else:
        venv = VecNormalize(raw, norm_obs=True, norm_reward=True, clip_obs=10.0)
    eval_env = VecNormalize(_vec_env(scene, 1, seed + 10_000, False, overrides), norm_obs=True,
                            norm_reward=False, training=False)
    tb = str(out / "tb") if tensorboard else None
    if resume is not None:
        model = (PPO if algo == "ppo" else SAC).load(Path(resume) / "model.zip", env=venv, device="cpu",
                                                     tensorboard_log=tb)
    elif algo == "ppo":
        model = PPO("MlpPolicy", venv, n_steps=n_steps or max(64, 512 // n_envs), batch_size=64, gamma=0.98,
                    learning_rate=3e-4, ent_coef=0.0, seed=seed, verbose=0, tensorboard_log=tb,
                    policy_kwargs={"net_arch": [64, 64]})
    else:
        model = SAC("MlpPolicy", venv, learning_starts=500, batch_size=128, gamma=0.98, seed=seed,
                    verbose=0, tensorboard_log=tb, policy_kwargs={"net_arch": [64, 64]})
    evaluator = EvalCallback(eval_env, n_eval_episodes=eval_episodes, eval_freq=max(1, eval_freq // n_envs),
                             log_path=str(out), best_model_save_path=None, deterministic=True, verbose=0)
    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=CallbackList([ProgressCallback(steps), evaluator]),
                reset_num_timesteps=resume is None)
    wall = time.perf_counter() - start
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    write_curve(out, wall)
    return model


def write_curve(out: Path, wall_time_s: float) -> None:
    """``curve.csv`` and ``curve.png`` from EvalCallback's ``evaluations.npz``."""
    path = out / "evaluations.npz"
    if not path.exists():
        return
    data = np.load(path)
    steps = data["timesteps"]
    ret = data["results"].mean(axis=1)
    succ = data["successes"].mean(axis=1) if "successes" in data and data["successes"].size else np.full_like(ret, np.nan)
    with (out / "curve.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["timesteps", "mean_return", "success_rate"])
        for row in zip(steps, ret, succ):
            w.writerow([int(row[0]), f"{row[1]:.4f}", f"{row[2]:.3f}"])
    from matplotlib.figure import Figure
    fig = Figure(figsize=(7, 3.2))
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(steps, ret, marker="o")
    ax1.set_xlabel("timesteps")
    ax1.set_ylabel("mean evaluation return")
    ax2.plot(steps, succ, marker="o", color="tab:green")
    ax2.set_ylim(-0.05, 1.05)
    ax2.set_xlabel("timesteps")
    ax2.set_ylabel("success rate")
    fig.suptitle(f"training curve ({wall_time_s / 60:.1f} min wall)")
    fig.tight_layout()
    fig.savefig(out / "curve.png", dpi=110)


def load_trained(folder: Path):
    """A trained agent with ``predict`` (observation normalization applied)."""
    import pickle

    from stable_baselines3 import PPO, SAC

    from .evaluate import NormalizedPolicy
    folder = Path(folder)
    model = None
    for cls in (PPO, SAC):
        try:
            model = cls.load(folder / "model.zip", device="cpu")
            break
        except Exception:  # noqa: BLE001 - try the other algorithm
            continue
    if model is None:
        raise SystemExit(f"cannot load {folder / 'model.zip'} as a PPO or SAC model")
    vn = None
    if (folder / "vecnormalize.pkl").exists():
        with open(folder / "vecnormalize.pkl", "rb") as fh:
            vn = pickle.load(fh)
        vn.training = False
    return NormalizedPolicy(model, vn)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.train", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="scenes/piecing_random.toml")
    ap.add_argument("--algo", choices=ALGOS, default="ppo")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--out", required=True)
    ap.add_argument("--n-envs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-freq", type=int, default=2000)
    ap.add_argument("--eval-episodes", type=int, default=10)
    ap.add_argument("--tensorboard", action="store_true")
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--resume", help="continue the run saved in this folder")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.n_envs < 1:
        ap.error("--steps and --n-envs must be positive integers")
    try:
        train(args.scene, args.algo, args.steps, Path(args.out), args.n_envs, args.seed,
              args.eval_freq, args.eval_episodes, args.tensorboard, args.force,
              resume=Path(args.resume) if args.resume else None)
    except (FileExistsError, ValueError) as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    print(f"model written to {Path(args.out) / 'model.zip'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
