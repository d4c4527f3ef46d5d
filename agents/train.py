"""Train a stable-baselines3 agent on the piecing environment.

    python -m agents.train --scene scenes/piecing_random.toml --algo ppo|sac --steps N --out DIR
                           [--n-envs 2] [--seed 0] [--eval-freq 2000] [--eval-episodes 10] [--tensorboard]
                           [--observe-hook] [--observe-time] [--residual NAME [--residual-scale S]]
                           [--set SECTION.KEY=VALUE ...] [--n-steps N] [--resume DIR0] [--force]

Writes ``DIR/model.zip``, ``DIR/vecnormalize.pkl`` (observation and reward
normalization, which helps here: positions are O(0.1 m), rewards O(1)),
``DIR/evaluations.npz`` (stable-baselines3's EvalCallback, with success
rates), ``DIR/curve.csv`` and ``DIR/curve.png`` (the training curve),
``DIR/config.json`` (everything needed to rebuild the agent and its
environment: algorithm, residual schedule and scale, environment options,
scene, steps, wall time; :mod:`agents.evaluate` reads it), and ``DIR/tb/``
TensorBoard logs with ``--tensorboard``. An existing ``DIR/model.zip`` is never
overwritten (choose another ``--out`` or pass ``--force``).

``--observe-hook`` / ``--observe-time`` add the hook's eye pose and the
episode time to the observation (the environment's ``observe_hook`` /
``observe_time``). ``--residual NAME`` trains a residual policy on a schedule
of :mod:`agents.schedules` (Johannink et al. 2019, :mod:`agents.residual`):
the environment receives ``clip(base(t) + S * a, -1, 1)``, ``S =
--residual-scale`` (default 0.3). PPO then starts with a small action noise
(``log_std_init = -1``), so the untrained agent plays nearly the schedule.
``--set`` changes the scene like ``yarn-env --set`` (recorded in config.json).
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ALGOS = ("ppo", "sac")
#: name of the run description in a training folder
CONFIG_NAME = "config.json"
#: PPO's initial log standard deviation with a residual: std 0.37, so the
#: exploration noise on the gripper velocity is 0.37 * scale * v_max
RESIDUAL_LOG_STD_INIT = -1.0


def _vec_env(scene, n_envs, seed, subproc, overrides=(), env_kwargs=None, residual=None,
             residual_scale=None):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from .evaluate import make_env
    cls = SubprocVecEnv if (subproc and n_envs > 1) else DummyVecEnv
    kwargs = dict(env_kwargs or {})
    over = tuple(overrides)
    return make_vec_env(lambda: make_env(scene, overrides=over, residual=residual,
                                         residual_scale=residual_scale, **kwargs),
                        n_envs=n_envs, seed=seed, vec_env_cls=cls)


class ProgressCallback:
    """A tqdm bar over timesteps (stable-baselines3's own bar needs ``rich``);
    with ``max_seconds`` it also stops training once that wall time has passed."""

    def __new__(cls, total, max_seconds: float | None = None):
        from stable_baselines3.common.callbacks import BaseCallback
        from tqdm import tqdm

        class _Bar(BaseCallback):
            def _on_training_start(self):
                self.bar = tqdm(total=total, unit="step", desc="train")
                self.t0 = time.perf_counter()

            def _on_step(self):
                self.bar.update(self.training_env.num_envs)
                return max_seconds is None or time.perf_counter() - self.t0 < max_seconds

            def _on_training_end(self):
                self.bar.close()

        return _Bar()


def train(scene: str, algo: str, steps: int, out: Path, n_envs: int = 2, seed: int = 0,
          eval_freq: int = 2000, eval_episodes: int = 10, tensorboard: bool = False,
          force: bool = False, subproc: bool = True, overrides=(), n_steps: int | None = None,
          resume: Path | None = None, observe_hook: bool = False, observe_time: bool = False,
          residual: str | None = None, residual_scale: float | None = None,
          max_minutes: float | None = None):
    """Train and save; returns the trained model.

    ``max_minutes`` stops training after that much wall time (the model is
    saved as usual; ``config.json`` records the steps reached).

    ``overrides`` are ``section.key=value`` strings applied to the scene;
    ``n_steps`` PPO's rollout length per environment (default 512 / n_envs);
    ``resume`` a folder of an earlier run to continue (its model and
    normalization; the environment options and residual must be the same);
    ``observe_hook`` / ``observe_time`` the environment's observation options;
    ``residual`` a schedule name of :mod:`agents.schedules` to train a
    residual policy on (:class:`agents.residual.ResidualWrapper`, scale
    ``residual_scale``, default 0.3). Writes ``out/config.json`` at the start
    (``"complete": false``) and again at the end (``wall_time_s`` of
    ``learn`` and ``steps_per_s`` = timesteps reached / ``wall_time_s``, evaluations included).
    """
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from .residual import DEFAULT_SCALE, check_residual

    if algo not in ALGOS:
        raise ValueError(f"--algo {algo!r}: expected one of {ALGOS}")
    check_residual(residual, residual_scale)
    if residual is not None and residual_scale is None:
        residual_scale = DEFAULT_SCALE
    if scene is None:
        from yarn_env.piecing.env import DEFAULT_SCENE
        scene = str(DEFAULT_SCENE)
    out = Path(out)
    if (out / "model.zip").exists() and not force:
        raise FileExistsError(f"--out {out}: a trained model is there already; pass --force to replace it")
    env_kwargs = {"observe_hook": bool(observe_hook), "observe_time": bool(observe_time)}
    res_cfg = None if residual is None else {"schedule": residual, "scale": float(residual_scale)}
    if resume is not None:
        _check_resume(Path(resume), algo, res_cfg, env_kwargs)
    if algo == "ppo":
        policy_kwargs = {"net_arch": [64, 64]}
        if residual is not None:
            policy_kwargs["log_std_init"] = RESIDUAL_LOG_STD_INIT
        n_steps = n_steps or max(64, 512 // n_envs)
    else:
        policy_kwargs = {"net_arch": [64, 64]}
        n_steps = None
    config = {
        "format": 1,
        "algo": algo,
        "residual": res_cfg,
        "env_id": "yarn_env/YarnPiecing-v0",
        "env_kwargs": {**env_kwargs, "overrides": list(overrides)},
        "scene": str(scene),
        "scene_path": str(Path(scene).resolve()),
        "scene_sha256": _file_sha256(scene),
        "steps": int(steps),
        "total_timesteps": None,
        "n_envs": int(n_envs),
        "seed": int(seed),
        "n_steps": n_steps,
        "eval_freq": int(eval_freq),
        "eval_episodes": int(eval_episodes),
        "policy_kwargs": ((read_config(resume) or {}).get("policy_kwargs") if resume is not None
                          else policy_kwargs),
        "resumed_from": None if resume is None else str(Path(resume).resolve()),
        "wall_time_s": None,
        "steps_per_s": None,
        "complete": False,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "versions": _versions(),
    }
    out.mkdir(parents=True, exist_ok=True)
    write_config(out, config)
    vec = dict(overrides=overrides, env_kwargs=env_kwargs, residual=residual, residual_scale=residual_scale)
    raw = _vec_env(scene, n_envs, seed, subproc, **vec)
    if resume is not None:
        venv = VecNormalize.load(str(Path(resume) / "vecnormalize.pkl"), raw)
        venv.training = True
    else:
        venv = VecNormalize(raw, norm_obs=True, norm_reward=True, clip_obs=10.0)
    eval_env = VecNormalize(_vec_env(scene, 1, seed + 10_000, False, **vec), norm_obs=True,
                            norm_reward=False, training=False)
    tb = str(out / "tb") if tensorboard else None
    if resume is not None:
        model = (PPO if algo == "ppo" else SAC).load(Path(resume) / "model.zip", env=venv, device="cpu",
                                                     tensorboard_log=tb)
    elif algo == "ppo":
        model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=min(64, n_steps * n_envs), gamma=0.98,
                    learning_rate=3e-4, ent_coef=0.0, seed=seed, verbose=0, tensorboard_log=tb,
                    policy_kwargs=policy_kwargs)
    else:
        model = SAC("MlpPolicy", venv, learning_starts=500, batch_size=128, gamma=0.98, seed=seed,
                    verbose=0, tensorboard_log=tb, policy_kwargs=policy_kwargs)
    evaluator = EvalCallback(eval_env, n_eval_episodes=eval_episodes, eval_freq=max(1, eval_freq // n_envs),
                             log_path=str(out), best_model_save_path=None, deterministic=True, verbose=0)
    start = time.perf_counter()
    budget = None if max_minutes is None else 60.0 * max_minutes
    model.learn(total_timesteps=steps, callback=CallbackList([ProgressCallback(steps, budget), evaluator]),
                reset_num_timesteps=resume is None)
    wall = time.perf_counter() - start
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    config.update(total_timesteps=int(model.num_timesteps), wall_time_s=round(wall, 3),
                  steps_per_s=round(model.num_timesteps / wall, 2) if wall > 0 else None, complete=True,
                  max_minutes=max_minutes,
                  finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
    write_config(out, config)
    write_curve(out, wall)
    return model


def _file_sha256(path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _versions() -> dict:
    out = {"python": sys.version.split()[0]}
    for mod in ("yarn_env", "stable_baselines3", "gymnasium", "torch", "numpy"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - informational only
            out[mod] = None
    return out


def write_config(out: Path, config: dict) -> Path:
    """``out/config.json`` (written to a temporary file first, then renamed)."""
    path = Path(out) / CONFIG_NAME
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(config, indent=2) + "\n")
    tmp.replace(path)
    return path


def read_config(folder) -> dict | None:
    """The ``config.json`` of a training folder, or None (not a folder, or an
    older run without one)."""
    try:
        path = Path(folder) / CONFIG_NAME
    except TypeError:
        return None
    if not path.is_file():
        return None
    try:
        cfg = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable training config ({exc})") from None
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: expected a JSON object")
    res = cfg.get("residual")
    if res is not None:
        from .residual import check_residual
        if not isinstance(res, dict) or "schedule" not in res or "scale" not in res:
            raise ValueError(f"{path}: residual = {res!r}: expected "
                             '{"schedule": NAME, "scale": S} or null')
        check_residual(res["schedule"], res["scale"])
    return cfg


def config_scene(cfg: dict) -> str | None:
    """The scene a training config names: the path as given if it exists from
    here, else the absolute path recorded at training time (a warning if the
    file changed since)."""
    given, absolute = cfg.get("scene"), cfg.get("scene_path")
    path = given if given and Path(given).is_file() else (absolute or given)
    digest = cfg.get("scene_sha256")
    if path and digest and Path(path).is_file() and _file_sha256(path) != digest:
        warnings.warn(f"scene {path} changed since the agent was trained on it", stacklevel=3)
    return path


def _check_resume(resume: Path, algo: str, residual: dict | None, env_kwargs: dict) -> None:
    """``ValueError`` unless the run in ``resume`` used the same algorithm,
    residual and observation options (older runs: plain, default observations)."""
    cfg = read_config(resume) or {}
    old_res = cfg.get("residual")
    old_env = {k: bool((cfg.get("env_kwargs") or {}).get(k, False)) for k in env_kwargs}
    if cfg.get("algo", algo) != algo:
        raise ValueError(f"--resume {resume}: that run used --algo {cfg['algo']}, not {algo}")
    if (old_res or None) != residual:
        raise ValueError(f"--resume {resume}: that run used residual {old_res}, this one {residual}: "
                         "pass the same --residual / --residual-scale")
    if old_env != env_kwargs:
        raise ValueError(f"--resume {resume}: that run used observation options {old_env}, this one "
                         f"{env_kwargs}: pass the same --observe-hook / --observe-time")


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
    """A trained agent with ``predict`` (observation normalization applied;
    ``.config`` the folder's config.json or None). A residual policy's
    actions are corrections: step it in ``agents.evaluate.make_env(scene,
    agent=folder)``, which adds the schedule."""
    import pickle

    from stable_baselines3 import PPO, SAC

    from .evaluate import NormalizedPolicy
    folder = Path(folder)
    config = read_config(folder)
    classes = {"ppo": PPO, "sac": SAC}
    algo = (config or {}).get("algo")
    order = [classes[algo]] if algo in classes else [PPO, SAC]
    model = None
    for cls in order:
        try:
            model = cls.load(folder / "model.zip", device="cpu")
            break
        except Exception:  # noqa: BLE001 - try the other algorithm
            continue
    if model is None:
        names = "a " + algo.upper() if algo in classes else "a PPO or SAC"
        raise SystemExit(f"cannot load {folder / 'model.zip'} as {names} model")
    vn = None
    if (folder / "vecnormalize.pkl").exists():
        with open(folder / "vecnormalize.pkl", "rb") as fh:
            vn = pickle.load(fh)
        vn.training = False
    return NormalizedPolicy(model, vn, config)


def main(argv=None) -> int:
    from .schedules import SCHEDULES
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
    ap.add_argument("--observe-hook", action="store_true",
                    help="observe the hook's eye centre and normal (env observe_hook=True)")
    ap.add_argument("--observe-time", action="store_true",
                    help="observe t / max_episode_time (env observe_time=True)")
    ap.add_argument("--residual", metavar="NAME", default=None,
                    help=f"train a residual on this schedule, one of {sorted(SCHEDULES)}")
    ap.add_argument("--residual-scale", metavar="S", type=float, default=None,
                    help="residual scale in (0, 2], default 0.3: env action = clip(base + S * a, -1, 1)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="change a scene value (repeatable), e.g. --set gripper.ramp=0.01")
    ap.add_argument("--n-steps", type=int, default=None, help="PPO's rollout length per environment "
                    "(default 512 / n_envs, at least 64)")
    ap.add_argument("--max-minutes", type=float, default=None,
                    help="stop training after this much wall time (the model is saved)")
    args = ap.parse_args(argv)
    if args.max_minutes is not None and not (args.max_minutes > 0 and np.isfinite(args.max_minutes)):
        ap.error(f"--max-minutes {args.max_minutes}: expected a number of minutes > 0")
    for flag, value in (("--steps", args.steps), ("--n-envs", args.n_envs), ("--eval-freq", args.eval_freq),
                        ("--eval-episodes", args.eval_episodes)):
        if value < 1:
            ap.error(f"{flag} {value}: expected a positive integer")
    if args.n_steps is not None:
        if args.algo != "ppo":
            ap.error(f"--n-steps {args.n_steps}: PPO's rollout length; --algo {args.algo} has none")
        if args.n_steps < 2:
            ap.error(f"--n-steps {args.n_steps}: expected an integer >= 2")
    try:
        from .residual import check_residual
        check_residual(args.residual, args.residual_scale)
    except ValueError as exc:
        ap.error(str(exc))
    for item in args.overrides:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            ap.error(f"--set {item!r}: expected SECTION.KEY=VALUE, e.g. gripper.ramp=0.01")
    if args.resume and not (Path(args.resume) / "model.zip").is_file():
        ap.error(f"--resume {args.resume}: expected a folder written by agents.train (with model.zip)")
    from yarn_env.errors import YarnEnvError
    try:
        train(args.scene, args.algo, args.steps, Path(args.out), args.n_envs, args.seed,
              args.eval_freq, args.eval_episodes, args.tensorboard, args.force,
              overrides=tuple(args.overrides), n_steps=args.n_steps,
              resume=Path(args.resume) if args.resume else None,
              observe_hook=args.observe_hook, observe_time=args.observe_time,
              residual=args.residual, residual_scale=args.residual_scale,
              max_minutes=args.max_minutes)
    except (FileExistsError, ValueError, YarnEnvError) as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    cfg = read_config(args.out) or {}
    print(f"model written to {Path(args.out) / 'model.zip'} ({cfg.get('wall_time_s')} s, "
          f"{cfg.get('steps_per_s')} steps/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
