"""The set-up every training mode shares, and the reinforcement learning that ends each.

A :class:`Session` is one run of a :class:`~yarn_env.training.config.TrainConfig`:

1. :func:`prepare` resolves the scene and the hyperparameters, checks the folder
   (:func:`yarn_env.training.runs.check_run_folder`) and a ``--resume`` run, and builds the
   ``config.json`` record; the mode (:mod:`yarn_env.training.modes`) adds its part
   (residual, schedule) through its ``prepare``;
2. :func:`claimed` holds the folder's lock (:func:`yarn_env.safe_write.folder_lock`),
   clears a ``--force`` run and writes ``config.json`` (``"complete": false``);
3. :func:`build` makes the native vector environments (training and evaluation, in
   ``VecNormalize`` where the run normalizes) and the model (new, or loaded to resume);
4. the mode's ``pretrain`` (behaviour cloning, self-imitation, or nothing);
5. :func:`learn_and_save` trains ``steps`` environment steps with the evaluation,
   checkpoint and progress callbacks and saves the model, normalization, config and curve,
   also after Ctrl-C / SIGTERM (``"interrupted": true``).

stable-baselines3 and torch are imported inside the functions that need them.
"""
from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from yarn_env.safe_write import folder_lock

from .config import ENV_ID, TrainConfig
from .curve import marks_for, run_wall, write_curve, xlabel_for
from .runs import check_run_folder, clear_run, file_sha256, read_config, versions, write_config

log = logging.getLogger("yarn_env.training")

#: PPO's initial log standard deviation with a residual: std 0.37, so the
#: exploration noise on the gripper velocity is 0.37 * scale * v_max
RESIDUAL_LOG_STD_INIT = -1.0

__all__ = ["ProgressCallback", "RESIDUAL_LOG_STD_INIT", "Session", "build", "claimed", "learn_and_save",
           "prepare", "vec_env"]


def vec_env(scene, n_envs, seed, overrides=(), env_kwargs=None, residual=None, residual_scale=None,
            decider=None, residual_translate=None):
    """The native vector env of ``n_envs`` (:func:`yarn_env.training.vec.piecing_vec_env`: all N
    physics advances in one call per control step; with a ``decider``
    (:class:`~yarn_env.policies.schedule_action.ScheduleAction`) one episode per step,
    :func:`yarn_env.training.schedule_env.schedule_vec_env`) in ``VecMonitor`` (episode
    returns, lengths and success for the logger)."""
    from stable_baselines3.common.vec_env import VecMonitor

    if decider is not None:
        from .schedule_env import schedule_vec_env
        return VecMonitor(schedule_vec_env(scene, n_envs, seed, decider=decider, overrides=tuple(overrides),
                                           **dict(env_kwargs or {})))
    from .vec import piecing_vec_env
    venv = piecing_vec_env(scene, n_envs, seed, residual=residual, residual_scale=residual_scale,
                           residual_translate=residual_translate, overrides=tuple(overrides),
                           **dict(env_kwargs or {}))
    return VecMonitor(venv)


class ProgressCallback:
    """A tqdm bar over timesteps (stable-baselines3's own bar needs ``rich``);
    with ``max_seconds`` it also stops training once that wall time has passed
    (``bar=False``: only that)."""

    def __new__(cls, total, max_seconds: float | None = None, bar: bool = True):
        from stable_baselines3.common.callbacks import BaseCallback
        from tqdm import tqdm

        class _Bar(BaseCallback):
            def _on_training_start(self):
                self.bar = tqdm(total=total, unit="step", desc="train", disable=not bar)
                self.t0 = time.perf_counter()

            def _on_step(self):
                self.bar.update(self.training_env.num_envs)
                return max_seconds is None or time.perf_counter() - self.t0 < max_seconds

            def _on_training_end(self):
                self.bar.close()

        return _Bar()


@dataclass
class Session:
    """The state of one run (module docstring).

    Attributes
    ----------
    cfg : TrainConfig
    scene : str
        The scene file (a bundled name resolved), recorded in ``config.json``.
    hp : :class:`~yarn_env.training.hyperparams.Hyperparams`
    steps, n_envs : int
        Steps to train (0: none after the pre-training), environments stepped together.
    out : Path
    same : bool
        ``--resume`` names ``out`` itself (continued in place).
    point : :class:`~yarn_env.training.checkpoints.ResumePoint` or None
    old : dict or None
        The resumed run's ``config.json``.
    changed : dict
        Algorithm keywords given again on resume (they replace the loaded model's).
    residual : dict or None
        The residual's record (:meth:`~yarn_env.policies.residual_base.ResidualBase.to_config`).
    translate : object or None
        The residual's schedule moved to each drawn eye (``--residual-translate``).
    decider : :class:`~yarn_env.policies.schedule_action.ScheduleAction` or None
    config : dict
        The ``config.json`` record, written as the run goes.
    vec : dict
        The keywords of :func:`vec_env` shared by every environment of the run.
    make_vec : callable
        The environment factory :func:`build` was given (:func:`vec_env`'s signature).
    raw, venv, eval_env, model
        The training vector env (without normalization), it normalized, the evaluation env
        and the stable-baselines3 model, once :func:`build` made them.
    """

    cfg: TrainConfig
    scene: str
    hp: object
    steps: int
    n_envs: int
    out: Path
    same: bool = False
    point: object = None
    old: dict | None = None
    changed: dict = field(default_factory=dict)
    residual: dict | None = None
    translate: object = None
    decider: object = None
    config: dict = field(default_factory=dict)
    vec: dict = field(default_factory=dict)
    evals: dict | None = None
    rows: tuple | None = None
    make_vec: object = None
    raw: object = None
    venv: object = None
    eval_env: object = None
    model: object = None

    def write_config(self) -> None:
        """Write :attr:`config` to ``out/config.json``."""
        write_config(self.out, self.config)


def prepare(cfg: TrainConfig, mode) -> Session:
    """Steps 1 of the module docstring: a :class:`Session` with its record, nothing written.
    ``mode`` is the config's module of :mod:`yarn_env.training.modes`."""
    from yarn_env.scene.bundled import resolve_scene

    from .checkpoints import earlier_evaluations, earlier_progress, resume_point
    from .hyperparams import jsonable, load_hyperparams

    scene = cfg.scene
    if scene is None:
        from yarn_env.piecing.env import DEFAULT_SCENE
        scene = str(DEFAULT_SCENE)
    scene = str(resolve_scene(scene))  # a bundled name: its file (recorded in config.json)
    pretrained = bool(cfg.demos) or cfg.sil is not None
    hp = load_hyperparams(cfg.algo, ENV_ID, cfg.hyperparams,
                          {**cfg.hp_overrides, "n_timesteps": cfg.steps or None, "n_envs": cfg.n_envs,
                           "n_steps": cfg.n_steps})
    steps = 0 if pretrained and cfg.steps == 0 else hp.n_timesteps
    out = cfg.out
    s = Session(cfg=cfg, scene=scene, hp=hp, steps=steps, n_envs=hp.n_envs, out=out,
                same=cfg.resume is not None and out.resolve() == cfg.resume.resolve())
    check_run_folder(out, cfg.resume, cfg.force)
    mode.prepare(s)
    if cfg.resume is not None:
        _prepare_resume(s, resume_point)
    if cfg.algo == "ppo" and cfg.resume is None:
        rollout = hp.kwargs.get("n_steps", 2048) * s.n_envs
        hp.kwargs["batch_size"] = min(hp.kwargs.get("batch_size", 64), rollout)
    if cfg.algo == "ppo" and cfg.residual is not None:
        hp.policy_kwargs.setdefault("log_std_init", RESIDUAL_LOG_STD_INIT)
    s.config = _record(s, jsonable)
    if s.point is not None:
        s.evals = earlier_evaluations(cfg.resume, s.point.steps)
        s.rows = earlier_progress(cfg.resume, s.point.steps)
    s.vec = dict(overrides=cfg.overrides, env_kwargs=cfg.env_kwargs, residual=cfg.residual,
                 residual_scale=cfg.scale, decider=s.decider, residual_translate=s.translate)
    return s


def _prepare_resume(s: Session, resume_point) -> None:
    """The resumed run's state (``--resume``): checked to match this run, its newest point."""
    cfg, hp = s.cfg, s.hp
    s.changed = {k: v for k, v in hp.algo_kwargs().items()
                 if k in cfg.hp_overrides or (k == "n_steps" and cfg.n_steps is not None)}
    if "policy_kwargs" in cfg.hp_overrides or "policy" in cfg.hp_overrides:
        raise ValueError("--hp policy / policy_kwargs: the network of a resumed model cannot change")
    resume = cfg.resume
    check_resume(resume, cfg.algo, s.residual, cfg.env_kwargs)
    if bool((read_config(resume) or {}).get("schedule")) != (s.decider is not None):
        raise ValueError(f"--resume {resume}: pass --schedule exactly when that run had one "
                         "(a schedule policy's action decides a whole schedule)")
    s.old = read_config(resume) or {}
    s.point = resume_point(resume, read_config(resume))
    if s.point is None:
        raise ValueError(f"--resume {resume}: no model.zip nor checkpoint of the run in its "
                         "config.json there")
    at = f" at {s.point.steps} steps" if 0 <= s.point.steps < float("inf") else ""
    print(f"resuming from {s.point.model}{at}", flush=True)


def _record(s: Session, jsonable) -> dict:
    """The ``config.json`` record at the start of the run (``"complete": false``)."""
    cfg, hp, old, changed = s.cfg, s.hp, s.old, s.changed
    record = hp.record()
    return {
        "format": 1,
        "algo": cfg.algo,
        "residual": s.residual,
        "schedule": None if s.decider is None else s.decider.to_dict(),
        "env_id": ENV_ID,
        "env_kwargs": {**cfg.env_kwargs, "overrides": list(cfg.overrides)},
        "scene": str(s.scene),
        "scene_path": str(Path(s.scene).resolve()),
        "scene_sha256": file_sha256(s.scene),
        "steps": int(s.steps),
        "total_timesteps": None,
        "n_envs": int(s.n_envs),
        "seed": int(cfg.seed),
        "n_steps": hp.kwargs.get("n_steps") if old is None or "n_steps" in changed else old.get("n_steps"),
        "eval_freq": int(cfg.eval_freq),
        "eval_episodes": int(cfg.eval_episodes),
        "checkpoint_freq": int(cfg.checkpoint_freq),
        "torch_threads": int(cfg.torch_threads),
        "policy_kwargs": old.get("policy_kwargs") if old is not None else jsonable(hp.policy_kwargs),
        "hyperparams": ({**(old.get("hyperparams") or {}), "n_timesteps": int(s.steps), "n_envs": int(s.n_envs),
                         "changed_on_resume": {k: record["kwargs"][k] for k in changed}}
                        if old is not None else {**record, "kwargs": {**record["kwargs"]}}),
        "baselines": dict(cfg.baselines),
        "resumed_from": None if s.point is None else str(s.point.model.resolve()),
        "resumed_at": None,
        "last_checkpoint": None,
        "wall_time_s": None,
        "steps_per_s": None,
        "complete": False,
        "interrupted": False,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "started_unix": time.time(),
        "versions": versions(),
    }


@contextlib.contextmanager
def claimed(s: Session):
    """Step 2 of the module docstring: inside, ``out`` is this run's (locked; a second run
    into it is refused until this one ends) and holds its ``config.json``."""
    s.out.mkdir(parents=True, exist_ok=True)
    with folder_lock(s.out, "--out"):
        check_run_folder(s.out, s.cfg.resume, s.cfg.force)  # again: a run may have ended here meanwhile
        if s.cfg.force and not s.same:
            clear_run(s.out)
        s.write_config()
        yield s


def build(s: Session, make_vec=vec_env) -> None:
    """Step 3 of the module docstring: the environments (``make_vec``, :func:`vec_env`'s
    signature) and the model."""
    import torch

    from .hyperparams import algo_class
    cfg = s.cfg
    s.make_vec = make_vec
    s.raw = make_vec(s.scene, s.n_envs, cfg.seed, **s.vec)
    eval_raw = make_vec(s.scene, 1, cfg.seed + 10_000, **s.vec)
    s.venv, s.eval_env = normalized(s.raw, eval_raw, s.hp, s.point)
    torch.set_num_threads(cfg.torch_threads)
    cls = algo_class(cfg.algo)
    if s.point is not None:
        s.model = cls.load(s.point.model, env=s.venv, device="cpu", **s.changed)
        s.config["resumed_at"] = int(s.model.num_timesteps)
    else:
        s.model = cls(s.hp.policy, s.venv, seed=cfg.seed, verbose=cfg.verbose, **s.hp.algo_kwargs())


def learn_and_save(s: Session):
    """Step 5 of the module docstring; returns the model (``interrupted`` set)."""
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback

    from .checkpoints import best_saver, checkpoint_callback, prefill_evaluator, remove_partial, save_model, \
        save_vecnormalize
    cfg, model, out, config = s.cfg, s.model, s.out, s.config
    model.verbose = cfg.verbose
    model.set_logger(_logger(out, cfg.verbose, cfg.tensorboard, s.rows))

    def saved(step, path):
        config["last_checkpoint"] = {"timesteps": step, "model": str(path.relative_to(out))}
        write_config(out, config)

    evaluator = EvalCallback(s.eval_env, n_eval_episodes=cfg.eval_episodes,
                             eval_freq=max(1, cfg.eval_freq // s.n_envs), log_path=str(out),
                             best_model_save_path=str(out / "best"), callback_on_new_best=best_saver(out, config),
                             deterministic=True, verbose=min(cfg.verbose, 1))
    if s.evals is not None:
        prefill_evaluator(evaluator, s.evals)
    callbacks = [evaluator]
    budget = None if cfg.max_minutes is None else 60.0 * cfg.max_minutes
    if cfg.verbose == 0:
        callbacks.insert(0, ProgressCallback(s.steps, budget))
    elif budget is not None:
        callbacks.insert(0, ProgressCallback(s.steps, budget, bar=False))
    if cfg.checkpoint_freq:
        callbacks.append(checkpoint_callback(out, max(1, cfg.checkpoint_freq // s.n_envs), saved))
    start = time.perf_counter()
    interrupted = False
    try:
        if s.steps > 0:
            model.learn(total_timesteps=s.steps, callback=CallbackList(callbacks),
                        reset_num_timesteps=s.point is None)
    except KeyboardInterrupt:
        interrupted = True
        log.warning("interrupted at %d steps: saving the model, normalization and config.json",
                    model.num_timesteps)
    wall = time.perf_counter() - start
    with sigint_ignored(signal.SIGTERM):  # a second Ctrl-C does not cut the files short
        for cb in callbacks[:1]:
            if hasattr(cb, "bar"):
                cb.bar.close()
        save_model(model, out / "model.zip")
        save_vecnormalize(model.get_vec_normalize_env(), out / "vecnormalize.pkl")
        remove_partial(out)
        trained = model.num_timesteps - (config["resumed_at"] or 0)
        config.update(total_timesteps=int(model.num_timesteps), wall_time_s=round(wall, 3),
                      steps_per_s=round(trained / wall, 2) if wall > 0 else None, complete=not interrupted,
                      interrupted=interrupted, max_minutes=cfg.max_minutes,
                      finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
        write_config(out, config)
        write_curve(out, run_wall(config), cfg.baselines, xlabel_for(config), marks_for(config))
        model.logger.close()
    for env in (s.venv, s.eval_env):
        try:
            env.close()
        except (EOFError, BrokenPipeError, ConnectionError):  # workers gone after a Ctrl-C
            pass
    model.interrupted = interrupted
    return model


def normalized(raw, eval_raw, hp, point):
    """The training and evaluation environments, both in ``VecNormalize``
    when the run normalizes (a resumed run: when it saved its statistics);
    the reward's discount is the algorithm's ``gamma`` unless given (as rl-zoo3)."""
    from stable_baselines3.common.vec_env import VecNormalize
    if point is not None:
        if point.vecnormalize is None:
            return raw, eval_raw
        venv = VecNormalize.load(str(point.vecnormalize), raw)
        venv.training = True
        norm_obs = venv.norm_obs
    elif hp.normalize is None:
        return raw, eval_raw
    else:
        kwargs = {"gamma": hp.kwargs.get("gamma", 0.99), **hp.normalize}
        venv = VecNormalize(raw, **kwargs)
        norm_obs = venv.norm_obs
    return venv, VecNormalize(eval_raw, norm_obs=norm_obs, norm_reward=False, training=False)


def _logger(out: Path, verbose: int, tensorboard: bool, earlier_rows=None):
    """stable-baselines3's logger: ``out/progress.csv`` (continuing the rows
    of a resumed run), stdout with ``verbose >= 1``, ``out/tb`` with
    TensorBoard."""
    from stable_baselines3.common.logger import CSVOutputFormat, Logger, make_output_format
    csv_out = CSVOutputFormat(str(out / "progress.csv"))
    if earlier_rows:
        header, body = earlier_rows
        csv_out.keys = list(header)
        csv_out.file.write(",".join(header) + "\n" + "".join(body))
        csv_out.file.flush()
    formats = [csv_out]
    if verbose >= 1:
        formats.append(make_output_format("stdout", str(out)))
    if tensorboard:
        formats.append(make_output_format("tensorboard", str(out / "tb")))
    return Logger(folder=str(out), output_formats=formats)


@contextlib.contextmanager
def sigint_ignored(*extra):
    """SIGINT (and the signals ``extra``) ignored inside; only in the main
    thread (elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, *extra)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def check_resume(resume: Path, algo: str, residual: dict | None, env_kwargs: dict) -> None:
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
