"""Train a stable-baselines3 agent on the piecing environment.

    python -m agents.train --scene piecing_random --algo ppo|sac --out DIR
                           [--hyperparams FILE] [--hp KEY=VALUE ...] [--steps N] [--n-envs N]
                           [--n-steps N] [--seed 0] [--eval-freq 2000] [--eval-episodes 10]
                           [--checkpoint-freq 2000] [--verbose 0|1|2] [--tensorboard]
                           [--observe-hook] [--observe-time]
                           [--residual NAME [--residual-scale S] [--residual-translate]]
                           [--schedule NAME [--decisions 2 [--miss-below X]] [--demos FILE ...]
                            [--demo-episodes N [--demo-seed 1000]]]
                           [--sil-rounds R [--sil-episodes N] [--sil-noise S] [--sil-iterations N]
                            [--gate-episodes N [--gate-steps 2,6,10] [--gate-contact 0.04]]]
                           [--set SECTION.KEY=VALUE ...] [--baseline NAME=RATE ...]
                           [--max-minutes M] [--torch-threads 1] [--resume DIR0] [--force]

Hyperparameters are read from a file in rl-zoo3's layout
(:mod:`agents.hyperparams`; default ``agents/hyperparams/<algo>.yml``, another
with ``--hyperparams``); ``--steps`` (``n_timesteps``), ``--n-envs``,
``--n-steps`` and ``--hp KEY=VALUE`` override its values.

Writes ``DIR/model.zip``, ``DIR/vecnormalize.pkl`` (observation and reward
normalization, which helps here: positions are O(0.1 m), rewards O(1)),
``DIR/evaluations.npz`` (stable-baselines3's EvalCallback, with success
rates), ``DIR/best/`` (the best model by evaluation return, with its
normalization and config: an agent folder of its own), ``DIR/progress.csv``
(stable-baselines3's logger: ``rollout/ep_rew_mean``,
``rollout/success_rate``, ``eval/success_rate``, losses),
``DIR/checkpoints/`` (every ``--checkpoint-freq`` steps: model and
normalization), ``DIR/curve.csv`` and ``DIR/curve.png`` (the training curve,
``--baseline`` rates as lines), ``DIR/config.json`` (everything needed to
rebuild the agent and its environment: algorithm, hyperparameters, residual
schedule and scale, environment options, scene, steps, wall time;
:mod:`agents.evaluate` reads it), and ``DIR/tb/`` TensorBoard logs with
``--tensorboard``. A ``DIR`` that holds a run already (any of these files) is
refused with one line, except by ``--resume DIR --out DIR``, which continues that
run in place, and ``--force``, which deletes that run's files first (other files,
``demos.npz`` among them, stay). While a run writes to ``DIR`` it holds a lock on it
(:func:`yarn_env.safe_write.folder_lock`): a second run into ``DIR`` is refused.

Ctrl-C (SIGINT) or SIGTERM saves the model, normalization and config.json
(``"interrupted": true``) and exits with status 130; a killed run loses at
most the steps since its last checkpoint. ``--resume DIR0`` continues from
the newest of ``DIR0/model.zip`` and its checkpoints (model, normalization,
step count) that belong to the run ``DIR0/config.json`` describes
(:func:`agents.checkpoints.resume_point`), and prints which file, for ``--steps``
more steps; ``evaluations.npz`` and ``progress.csv`` carry on from that step.

``--observe-hook`` / ``--observe-time`` add the hook's eye pose and the
episode time to the observation (the environment's ``observe_hook`` /
``observe_time``). ``--residual NAME`` trains a residual policy on a schedule
of :mod:`agents.schedules` (Johannink et al. 2019, :mod:`agents.residual`):
the environment receives ``clip(base(t) + S * a, -1, 1)``, ``S =
--residual-scale`` (default 0.3). PPO then starts with a small action noise
(``log_std_init = -1`` unless the file's ``policy_kwargs`` sets it), so the
untrained agent plays nearly the schedule.
``--set`` changes the scene like ``yarn-env --set`` (recorded in config.json).
``--decisions 2`` makes a schedule policy act twice (at reset and at the end of phase 0,
:mod:`yarn_env.piecing.schedule_action`; ``--miss-below X``: its second action's first
entry below ``X`` chooses a clean miss). ``--demos FILE ...`` (written by
:mod:`agents.schedule_demos`) first fits the policy to the planner's demonstrations
(:mod:`agents.bc`, behaviour cloning); ``--steps 0`` then trains no further.
``--demo-episodes N`` first writes ``N`` of them (seeds ``--demo-seed`` on) to
``DIR/demos.npz`` and clones those too (an existing file is reused).
``--sil-rounds R`` (with ``--residual``) first fits the policy to its own hooks in ``R``
rounds of noisy play, then ``--gate-episodes N`` fits a go / no-go gate to its outcomes
(:mod:`agents.sil`; ``DIR/gate.npz``); ``--steps 0`` then trains no further.
"""
from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from yarn_env.safe_write import folder_lock

from .runs import (check_run_folder, clear_run, file_sha256, load_trained, read_config, versions,  # noqa: F401
                   write_config)
from .curve import marks_for, parse_baseline, run_wall, write_curve, xlabel_for

log = logging.getLogger(__name__)

ALGOS = ("ppo", "sac")
#: the environment id (also the key of the hyperparameter files)
ENV_ID = "yarn_env/YarnPiecing-v0"
#: name of the run description in a training folder
#: default steps between checkpoints
DEFAULT_CHECKPOINT_FREQ = 2000
#: PPO's initial log standard deviation with a residual: std 0.37, so the
#: exploration noise on the gripper velocity is 0.37 * scale * v_max
RESIDUAL_LOG_STD_INIT = -1.0
#: exit status after Ctrl-C (128 + SIGINT)
INTERRUPTED_STATUS = 130

__all__ = ["ALGOS", "ENV_ID", "load_trained", "main", "read_config", "train", "write_config", "write_curve"]


def _vec_env(scene, n_envs, seed, overrides=(), env_kwargs=None, residual=None, residual_scale=None,
             decider=None, residual_translate=None):
    """The native vector env of ``n_envs`` (:func:`agents.vec.piecing_vec_env`: all N
    physics advances in one call per control step; with a ``decider``
    (:class:`~yarn_env.piecing.schedule_action.ScheduleAction`) one episode per step,
    :func:`agents.schedule_env.schedule_vec_env`) in ``VecMonitor`` (episode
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


def train(scene: str | None, algo: str, steps: int | None, out: Path, n_envs: int | None = None,
          seed: int = 0, eval_freq: int = 2000, eval_episodes: int = 10, tensorboard: bool = False,
          force: bool = False, subproc: bool = True, overrides=(), n_steps: int | None = None,
          resume: Path | None = None, observe_hook: bool = False, observe_time: bool = False,
          residual: str | None = None, residual_scale: float | None = None, residual_translate: bool = False,
          max_minutes: float | None = None, hyperparams=None, hp_overrides: dict | None = None,
          checkpoint_freq: int = DEFAULT_CHECKPOINT_FREQ, verbose: int = 0,
          baselines: dict | None = None, schedule: str | None = None, decisions: int = 1,
          miss_below: float | None = None, demos=None, bc_epochs: int = 3000,
          bc_weight_decay: float = 0.0, bc_rounds: int = 0, bc_gate_folds: int = 0, torch_threads: int = 1,
          sil=None):
    """Train and save; returns the trained model.

    Hyperparameters come from ``hyperparams`` (a file in rl-zoo3's layout,
    :mod:`agents.hyperparams`; default ``agents/hyperparams/<algo>.yml``);
    ``steps`` (``n_timesteps``), ``n_envs``, ``n_steps`` (PPO's rollout length
    per environment) and ``hp_overrides`` (``{key: value}``) override it when
    not None. ``max_minutes`` stops training after that much wall time (the
    model is saved as usual; ``config.json`` records the steps reached).

    ``overrides`` are ``section.key=value`` strings applied to the scene;
    ``resume`` a folder of an earlier run to continue (its newest state,
    :func:`agents.checkpoints.resume_point`: model, normalization, step count;
    the environment options and residual must be the same; ``steps`` more
    steps are trained; ``out`` may be that folder);
    ``observe_hook`` / ``observe_time`` the environment's observation options;
    ``residual`` a schedule name of :mod:`agents.schedules` to train a
    residual policy on (:class:`agents.residual.ResidualWrapper`, scale
    ``residual_scale``, default 0.3; with ``residual_translate`` the schedule moved to each
    drawn eye and yarn start, :mod:`yarn_env.piecing.residual_base`). ``checkpoint_freq`` steps between
    checkpoints (0: none); ``verbose`` stable-baselines3's (0: a tqdm bar;
    1: its log table on stdout); ``baselines`` ``{name: success rate}``
    lines on ``curve.png``. ``schedule`` a start schedule name: train a schedule
    policy (:mod:`yarn_env.piecing.schedule_action`: the first action decides the
    episode's schedule about that start, translated to the drawn eye and yarn start
    with ``observe_hook``; :mod:`agents.schedule_env`, one episode per environment
    step, so ``steps`` counts episodes). The ``n_envs`` environments are one native vector
    env (:mod:`agents.vec`) in this process; ``subproc`` is accepted for older
    callers and changes nothing. ``torch_threads``: torch's intra-op threads for the
    network updates (``torch.set_num_threads``; 1 by default: on a loaded 2-core machine an
    Adam step of a [64, 64] MLP on 256 samples takes about 1 ms on one thread and 40-150 ms
    on two, which contend with the environment's). ``sil`` (an
    :class:`agents.sil.SelfImitation`, a PPO residual policy, no ``resume``): first fit the
    policy to its own hooks, then the go / no-go gate (:mod:`agents.sil`); ``max_minutes``
    then also bounds its rounds (the one that passes the budget is the last).

    Writes ``out/config.json`` at the start (``"complete": false``), at each
    checkpoint (``last_checkpoint``) and at the end (``wall_time_s`` of
    ``learn`` and ``steps_per_s`` = timesteps trained / ``wall_time_s``,
    evaluations included). A ``KeyboardInterrupt`` (Ctrl-C) during training
    saves the model, normalization and config (``"interrupted": true``) and
    the returned model has ``interrupted = True``.
    """
    from yarn_env.bundled import resolve_scene
    from yarn_env.extras import require
    if tensorboard:  # first: stable-baselines3 looks for it once, when it is imported
        require("tensorboard", "rl", "--tensorboard")
    require("stable_baselines3", "rl", "agents.train", package="stable-baselines3")
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback

    from .checkpoints import (best_saver, checkpoint_callback, earlier_evaluations, earlier_progress,
                              prefill_evaluator, remove_partial, resume_point, save_model,
                              save_vecnormalize)
    from .hyperparams import algo_class, jsonable, load_hyperparams
    from yarn_env.piecing.residual_base import ResidualBase

    from .residual import DEFAULT_SCALE, check_residual, check_translate, scene_action

    if algo not in ALGOS:
        raise ValueError(f"--algo {algo!r}: expected one of {ALGOS}")
    if out is None:
        raise ValueError("--out: a folder is required")
    if n_steps is not None and algo != "ppo":
        raise ValueError(f"--n-steps {n_steps}: PPO's rollout length; --algo {algo} has none")
    if checkpoint_freq < 0:
        raise ValueError(f"--checkpoint-freq {checkpoint_freq}: expected 0 (none) or a number of steps")
    if isinstance(torch_threads, bool) or not isinstance(torch_threads, int) or torch_threads < 1:
        raise ValueError(f"--torch-threads {torch_threads!r}: expected an integer >= 1")
    check_residual(residual, residual_scale)
    check_translate(residual_translate, residual, observe_hook)
    decider = None
    if schedule is not None:
        from yarn_env.errors import SceneError
        from yarn_env.piecing.schedule_action import ScheduleAction
        if residual is not None:
            raise ValueError(f"--schedule {schedule!r} and --residual {residual!r}: a schedule policy "
                             "decides the whole schedule; choose one")
        try:
            decider = ScheduleAction(start=schedule)  # checked here; its references from the env below
        except SceneError as exc:
            raise ValueError(f"--schedule {schedule!r}: {exc}") from None
    if residual is not None and residual_scale is None:
        residual_scale = DEFAULT_SCALE
    if scene is None:
        from yarn_env.piecing.env import DEFAULT_SCENE
        scene = str(DEFAULT_SCENE)
    scene = str(resolve_scene(scene))  # a bundled name: its file (recorded in config.json)
    if demos and (schedule is None or resume is not None or algo != "ppo"):
        raise ValueError("--demos: behaviour cloning of a new PPO schedule policy (--schedule, no --resume)")
    if sil is not None and (residual is None or resume is not None or algo != "ppo"):
        raise ValueError("--sil-rounds: self-imitation of a new PPO residual policy (--residual, no --resume)")
    hp = load_hyperparams(algo, ENV_ID, hyperparams,
                          {**(hp_overrides or {}), "n_timesteps": steps or None, "n_envs": n_envs,
                           "n_steps": n_steps})
    steps, n_envs = (0 if (demos or sil is not None) and steps == 0 else hp.n_timesteps), hp.n_envs
    out = Path(out)
    same = resume is not None and out.resolve() == Path(resume).resolve()
    check_run_folder(out, resume, force)
    env_kwargs = {"observe_hook": bool(observe_hook), "observe_time": bool(observe_time)}
    translate = scene_action(scene, overrides, env_kwargs, residual) if residual_translate else None
    res_cfg = None if residual is None else ResidualBase(residual, float(residual_scale), translate).to_config()
    point = old = None
    changed = {}  # with --resume: the values given on the command line replace the model's
    if resume is not None:
        changed = {k: v for k, v in hp.algo_kwargs().items()
                   if k in (hp_overrides or {}) or (k == "n_steps" and n_steps is not None)}
        if "policy_kwargs" in (hp_overrides or {}) or "policy" in (hp_overrides or {}):
            raise ValueError("--hp policy / policy_kwargs: the network of a resumed model cannot change")
        resume = Path(resume)
        _check_resume(resume, algo, res_cfg, env_kwargs)
        if bool((read_config(resume) or {}).get("schedule")) != (decider is not None):
            raise ValueError(f"--resume {resume}: pass --schedule exactly when that run had one "
                             "(a schedule policy's action decides a whole schedule)")
        old = read_config(resume) or {}
        point = resume_point(resume, read_config(resume))
        if point is None:
            raise ValueError(f"--resume {resume}: no model.zip nor checkpoint of the run in its "
                             "config.json there")
        at = f" at {point.steps} steps" if 0 <= point.steps < float("inf") else ""
        print(f"resuming from {point.model}{at}", flush=True)
    if algo == "ppo" and resume is None:
        rollout = hp.kwargs.get("n_steps", 2048) * n_envs
        hp.kwargs["batch_size"] = min(hp.kwargs.get("batch_size", 64), rollout)
    if algo == "ppo" and residual is not None:
        hp.policy_kwargs.setdefault("log_std_init", RESIDUAL_LOG_STD_INIT)
    record = hp.record()
    config = {
        "format": 1,
        "algo": algo,
        "residual": res_cfg,
        "schedule": None if decider is None else decider.to_dict(),
        "env_id": ENV_ID,
        "env_kwargs": {**env_kwargs, "overrides": list(overrides)},
        "scene": str(scene),
        "scene_path": str(Path(scene).resolve()),
        "scene_sha256": file_sha256(scene),
        "steps": int(steps),
        "total_timesteps": None,
        "n_envs": int(n_envs),
        "seed": int(seed),
        "n_steps": hp.kwargs.get("n_steps") if old is None or "n_steps" in changed else old.get("n_steps"),
        "eval_freq": int(eval_freq),
        "eval_episodes": int(eval_episodes),
        "checkpoint_freq": int(checkpoint_freq),
        "torch_threads": int(torch_threads),
        "policy_kwargs": old.get("policy_kwargs") if old is not None else jsonable(hp.policy_kwargs),
        "hyperparams": ({**(old.get("hyperparams") or {}), "n_timesteps": int(steps), "n_envs": int(n_envs),
                         "changed_on_resume": {k: record["kwargs"][k] for k in changed}}
                        if old is not None else {**record, "kwargs": {**record["kwargs"]}}),
        "baselines": dict(baselines or {}),
        "resumed_from": None if point is None else str(point.model.resolve()),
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
    evals = earlier_evaluations(resume, point.steps) if point is not None else None
    rows = earlier_progress(resume, point.steps) if point is not None else None
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out, "--out"):  # a second run into this folder is refused until this one ends
        check_run_folder(out, resume, force)  # again: a run may have ended here meanwhile
        if force and not same:
            clear_run(out)
        write_config(out, config)
        vec = dict(overrides=overrides, env_kwargs=env_kwargs, residual=residual, residual_scale=residual_scale,
                   decider=decider, residual_translate=translate)
        if decider is not None:  # translated to the drawn eye where the policy observes it
            try:
                vec["decider"] = decider = scene_action(scene, overrides, env_kwargs, schedule, bool(observe_hook),
                                                        decisions=decisions, miss_below=miss_below)
            except SceneError as exc:
                raise ValueError(f"--decisions {decisions} / --miss-below {miss_below}: {exc}") from None
            config["schedule"] = decider.to_dict()
            write_config(out, config)
        raw = _vec_env(scene, n_envs, seed, **vec)
        eval_raw = _vec_env(scene, 1, seed + 10_000, **vec)
        venv, eval_env = _normalized(raw, eval_raw, hp, point)
        import torch
        torch.set_num_threads(torch_threads)
        cls = algo_class(algo)
        if point is not None:
            model = cls.load(point.model, env=venv, device="cpu", **changed)
            config["resumed_at"] = int(model.num_timesteps)
        else:
            model = cls(hp.policy, venv, seed=seed, verbose=verbose, **hp.algo_kwargs())
        if demos:
            from .bc import clone_files
            config["bc"] = clone_files(model, venv, decider, demos, bc_epochs, seed, bc_weight_decay,
                                       bc_rounds, bc_gate_folds, (scene, tuple(overrides), env_kwargs))
            write_config(out, config)
        if sil is not None:
            from .sil import run as self_imitation
            sil_eval = _vec_env(scene, n_envs, seed + 20_000, **vec)
            deadline = None if max_minutes is None else time.perf_counter() + 60.0 * max_minutes
            config.update(self_imitation(model, venv, raw, sil_eval, sil, out, eval_episodes, seed,
                                         verbose == 0, deadline))
            sil_eval.close()
            write_config(out, config)
        model.verbose = verbose
        model.set_logger(_logger(out, verbose, tensorboard, rows))

        def saved(step, path):
            config["last_checkpoint"] = {"timesteps": step, "model": str(path.relative_to(out))}
            write_config(out, config)

        evaluator = EvalCallback(eval_env, n_eval_episodes=eval_episodes, eval_freq=max(1, eval_freq // n_envs),
                                 log_path=str(out), best_model_save_path=str(out / "best"),
                                 callback_on_new_best=best_saver(out, config), deterministic=True,
                                 verbose=min(verbose, 1))
        if evals is not None:
            prefill_evaluator(evaluator, evals)
        callbacks = [evaluator]
        if verbose == 0:
            callbacks.insert(0, ProgressCallback(steps, None if max_minutes is None else 60.0 * max_minutes))
        elif max_minutes is not None:
            callbacks.insert(0, ProgressCallback(steps, 60.0 * max_minutes, bar=False))
        if checkpoint_freq:
            callbacks.append(checkpoint_callback(out, max(1, checkpoint_freq // n_envs), saved))
        start = time.perf_counter()
        interrupted = False
        try:
            if steps > 0:
                model.learn(total_timesteps=steps, callback=CallbackList(callbacks),
                            reset_num_timesteps=point is None)
        except KeyboardInterrupt:
            interrupted = True
            log.warning("interrupted at %d steps: saving the model, normalization and config.json",
                        model.num_timesteps)
        wall = time.perf_counter() - start
        with _sigint_ignored(signal.SIGTERM):  # a second Ctrl-C does not cut the files short
            for cb in callbacks[:1]:
                if hasattr(cb, "bar"):
                    cb.bar.close()
            save_model(model, out / "model.zip")
            save_vecnormalize(model.get_vec_normalize_env(), out / "vecnormalize.pkl")
            remove_partial(out)
            trained = model.num_timesteps - (config["resumed_at"] or 0)
            config.update(total_timesteps=int(model.num_timesteps), wall_time_s=round(wall, 3),
                          steps_per_s=round(trained / wall, 2) if wall > 0 else None, complete=not interrupted,
                          interrupted=interrupted, max_minutes=max_minutes,
                          finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
            write_config(out, config)
            write_curve(out, run_wall(config), baselines, xlabel_for(config), marks_for(config))
            model.logger.close()
        for env in (venv, eval_env):
            try:
                env.close()
            except (EOFError, BrokenPipeError, ConnectionError):  # workers gone after a Ctrl-C
                pass
        model.interrupted = interrupted
        return model


def _normalized(raw, eval_raw, hp, point):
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
def _sigint_ignored(*extra):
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


def main(argv=None) -> int:
    from .schedules import SCHEDULES
    ap = argparse.ArgumentParser(prog="python -m agents.train", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="piecing_random",
                    help="scene file or bundled scene name (default piecing_random)")
    ap.add_argument("--algo", choices=ALGOS, default="ppo", help="stable-baselines3 algorithm (default ppo)")
    ap.add_argument("--hyperparams", metavar="FILE", default=None,
                    help="hyperparameter file in rl-zoo3's layout (.yml or .toml; default "
                    "agents/hyperparams/<algo>.yml)")
    ap.add_argument("--hp", dest="hp_overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override one hyperparameter of the file (repeatable, YAML value), e.g. "
                    "--hp batch_size=32 --hp learning_rate=lin_3e-4")
    ap.add_argument("--steps", type=int, default=None, help="timesteps to train (default the file's "
                    "n_timesteps; with --resume: steps more)")
    ap.add_argument("--out", required=True, help="folder for the model, normalization, checkpoints, curve "
                    "and config.json")
    ap.add_argument("--n-envs", type=int, default=None,
                    help="environments stepped together (the native vector env, one physics call per "
                    "control step; default the file's n_envs)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the training (default 0)")
    ap.add_argument("--eval-freq", type=int, default=2000,
                    help="evaluate every this many environment steps (default 2000)")
    ap.add_argument("--eval-episodes", type=int, default=10, help="episodes per evaluation (default 10)")
    ap.add_argument("--checkpoint-freq", type=int, default=DEFAULT_CHECKPOINT_FREQ,
                    help="steps between checkpoints in OUT/checkpoints (0: none; default 2000); a killed "
                    "run loses at most this many")
    ap.add_argument("--verbose", type=int, choices=(0, 1, 2), default=0,
                    help="stable-baselines3's verbosity: 0 a progress bar, 1 its log table, 2 more")
    ap.add_argument("--tensorboard", action="store_true",
                    help="write TensorBoard logs to OUT/tb (needs tensorboard: the rl extra)")
    ap.add_argument("--force", action="store_true",
                    help="start afresh in an --out that holds a run: its files (config.json, progress.csv, "
                    "model.zip, checkpoints/, ...) are deleted first; other files stay (not with --resume "
                    "DIR --out DIR, which continues in place)")
    ap.add_argument("--resume", metavar="DIR0",
                    help="continue the run saved in this folder (its model.zip or the newest checkpoint "
                    "of the run its config.json describes; the file is printed) for --steps more steps")
    ap.add_argument("--observe-hook", action="store_true",
                    help="observe the hook's eye centre and normal (env observe_hook=True)")
    ap.add_argument("--observe-time", action="store_true",
                    help="observe t / max_episode_time (env observe_time=True)")
    ap.add_argument("--residual", metavar="NAME", default=None,
                    help=f"train a residual on this schedule, one of {sorted(SCHEDULES)}")
    ap.add_argument("--schedule", metavar="NAME", default=None,
                    help=f"train a schedule policy about this start, one of {sorted(SCHEDULES)}: its "
                    "first action decides the episode's schedule (steps count episodes)")
    ap.add_argument("--decisions", type=int, choices=(1, 2), default=1,
                    help="schedule policy: 1 decides at reset; 2 also at the end of phase 0 (default 1)")
    ap.add_argument("--miss-below", metavar="X", type=float, default=None,
                    help="--decisions 2: a second action whose first entry is below X plays a clean miss")
    ap.add_argument("--demos", nargs="+", metavar="FILE", default=None,
                    help="planner demonstrations (agents.schedule_demos) to clone first (--steps 0: only that)")
    ap.add_argument("--demo-episodes", type=int, default=0, metavar="N",
                    help="first plan N demonstrations into OUT/demos.npz (agents.schedule_demos) and clone them")
    ap.add_argument("--demo-seed", type=int, default=1000, help="seed of the first demonstration (default 1000)")
    ap.add_argument("--demo-iterations", type=int, default=5, help="the planner's CEM iterations per "
                    "demonstration (default 5; 0: the start only)")
    ap.add_argument("--bc-epochs", type=int, default=3000, help="full-batch Adam steps of the cloning")
    ap.add_argument("--bc-weight-decay", type=float, default=0.0, help="AdamW weight decay of the cloning")
    ap.add_argument("--bc-gate-folds", type=int, default=0, help="with --miss-below: teach the gate "
                    "where a policy cloned on the other folds hooks (K folds; 0: the planner's outcomes)")
    ap.add_argument("--bc-rounds", type=int, default=0, help="re-choose each scene's target among its "
                    "hooked candidates nearest to the fit, and fit again, this many times (agents.bc)")
    ap.add_argument("--sil-rounds", type=int, default=0, metavar="R",
                    help="with --residual: first R rounds of self-imitation (fit the policy to its own "
                    "noisy hooks, agents.sil; --steps 0: only that)")
    ap.add_argument("--sil-episodes", type=int, default=1024, metavar="N", help="noisy episodes per round "
                    "(default 1024)")
    ap.add_argument("--sil-noise", type=float, default=0.5, metavar="S",
                    help="std of the action noise in the residual's units (default 0.5)")
    ap.add_argument("--sil-iterations", type=int, default=3000, metavar="N",
                    help="Adam minibatch steps per fit (default 3000)")
    ap.add_argument("--gate-episodes", type=int, default=0, metavar="N", help="after the rounds: fit the "
                    "go / no-go gate on N deterministic episodes (0: no gate)")
    ap.add_argument("--gate-steps", default="2,6,10", metavar="K,K,...",
                    help="control steps whose observations the gate reads; it decides at the last "
                    "(default 2,6,10)")
    ap.add_argument("--gate-contact", type=float, default=0.04, metavar="RATE",
                    help="held-out contact rate the gate's threshold allows (default 0.04)")
    ap.add_argument("--residual-translate", action="store_true",
                    help="with --residual and --observe-hook: move the schedule to each drawn eye and yarn "
                    "start (the schedule policy's zero action) before the policy's correction is added")
    ap.add_argument("--residual-scale", metavar="S", type=float, default=None,
                    help="residual scale in (0, 2], default 0.3: env action = clip(base + S * a, -1, 1)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="change a scene value (repeatable), e.g. --set gripper.ramp=0.01")
    ap.add_argument("--n-steps", type=int, default=None, help="PPO's rollout length per environment "
                    "(default the file's n_steps)")
    ap.add_argument("--torch-threads", type=int, default=1, metavar="N",
                    help="torch's threads for the network updates (default 1; more contend with the "
                    "environment's threads on a small machine)")
    ap.add_argument("--max-minutes", type=float, default=None,
                    help="stop training after this much wall time (the model is saved)")
    ap.add_argument("--baseline", action="append", default=[], metavar="NAME=RATE",
                    help="draw this success rate as a line on curve.png (repeatable), e.g. table3=0.07")
    args = ap.parse_args(argv)
    if args.max_minutes is not None and not (args.max_minutes > 0 and np.isfinite(args.max_minutes)):
        ap.error(f"--max-minutes {args.max_minutes}: expected a number of minutes > 0")
    if args.demo_episodes < 0:
        ap.error(f"--demo-episodes {args.demo_episodes}: expected an integer >= 0")
    from yarn_env.errors import YarnEnvError
    try:  # before any work: a folder that holds a run needs --resume or --force
        check_run_folder(Path(args.out), args.resume, args.force)
    except FileExistsError as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    if args.demo_episodes:
        path = Path(args.out) / "demos.npz"
        if not path.is_file():
            from yarn_env.planning import CEMSettings
            from yarn_env.safe_write import atomic_path

            from .schedule_demos import collect
            path.parent.mkdir(parents=True, exist_ok=True)
            data = collect(args.scene, args.demo_episodes, args.demo_seed,
                           CEMSettings(iterations=args.demo_iterations), progress=args.verbose == 0,
                           env_kwargs={"overrides": tuple(args.overrides)})
            try:
                with atomic_path(path, what="--out") as tmp:  # never over another run's file
                    np.savez_compressed(tmp, **data)
            except YarnEnvError as exc:
                print(f"train: error: {exc}", file=sys.stderr)
                return 2
        args.demos = [*(args.demos or []), str(path)]
    sil = None
    if args.sil_rounds < 0:
        ap.error(f"--sil-rounds {args.sil_rounds}: expected an integer >= 0 (0: no self-imitation)")
    if args.sil_rounds:
        from .sil import SelfImitation
        try:
            steps = tuple(int(k) for k in args.gate_steps.split(","))
        except ValueError:
            ap.error(f"--gate-steps {args.gate_steps!r}: expected control steps separated by commas, e.g. 2,6,10")
        try:
            sil = SelfImitation(args.sil_rounds, args.sil_episodes, args.sil_noise, args.sil_iterations,
                                args.gate_episodes, steps, args.gate_contact)
        except ValueError as exc:
            ap.error(str(exc))
        if args.residual is None:
            ap.error(f"--sil-rounds {args.sil_rounds}: self-imitation of a residual policy; pass --residual NAME")
    if (args.demos or sil is not None) and args.steps == 0:
        args.steps = 0
    elif args.steps is not None and args.steps < 1:
        ap.error(f"--steps {args.steps}: expected a positive integer (0 only with --demos or --sil-rounds)")
    for flag, value in (("--n-envs", args.n_envs), ("--eval-freq", args.eval_freq),
                        ("--eval-episodes", args.eval_episodes), ("--torch-threads", args.torch_threads)):
        if value is not None and value < 1:
            ap.error(f"{flag} {value}: expected a positive integer")
    if args.checkpoint_freq < 0:
        ap.error(f"--checkpoint-freq {args.checkpoint_freq}: expected 0 (no checkpoints) or a number of steps")
    from .episodes import SEED_MAX
    if not 0 <= args.seed <= SEED_MAX:
        ap.error(f"--seed {args.seed}: expected an integer in [0, {SEED_MAX}]")
    if args.n_steps is not None:
        if args.algo != "ppo":
            ap.error(f"--n-steps {args.n_steps}: PPO's rollout length; --algo {args.algo} has none")
        if args.n_steps < 2:
            ap.error(f"--n-steps {args.n_steps}: expected an integer >= 2")
    from .hyperparams import parse_override
    try:
        from .residual import check_residual, check_translate
        check_residual(args.residual, args.residual_scale)
        check_translate(args.residual_translate, args.residual, args.observe_hook)
        baselines = dict(parse_baseline(b) for b in args.baseline)
        hp_overrides = dict(parse_override(item) for item in args.hp_overrides)
    except ValueError as exc:
        ap.error(str(exc))
    except ImportError as exc:  # MissingDependencyError: names the extra
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    for item in args.overrides:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            ap.error(f"--set {item!r}: expected SECTION.KEY=VALUE, e.g. gripper.ramp=0.01")
    if args.resume:
        from .checkpoints import resume_point
        try:
            point = Path(args.resume).is_dir() and resume_point(args.resume, read_config(args.resume))
        except ValueError as exc:  # an unreadable config.json
            ap.error(f"--resume {args.resume}: {exc}")
        if not point:
            ap.error(f"--resume {args.resume}: expected a folder written by agents.train "
                     "(with model.zip or checkpoints/ of the run in its config.json)")

    def terminate(signum, frame):  # SIGTERM: save like Ctrl-C
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        model = train(args.scene, args.algo, args.steps, Path(args.out), args.n_envs, args.seed,
                      args.eval_freq, args.eval_episodes, args.tensorboard, args.force,
                      overrides=tuple(args.overrides), n_steps=args.n_steps,
                      resume=Path(args.resume) if args.resume else None,
                      observe_hook=args.observe_hook, observe_time=args.observe_time,
                      residual=args.residual, residual_scale=args.residual_scale,
                      residual_translate=args.residual_translate, max_minutes=args.max_minutes, hyperparams=args.hyperparams,
                      hp_overrides=hp_overrides, checkpoint_freq=args.checkpoint_freq,
                      verbose=args.verbose, baselines=baselines, schedule=args.schedule,
                      decisions=args.decisions, miss_below=args.miss_below, demos=args.demos,
                      bc_epochs=args.bc_epochs, bc_weight_decay=args.bc_weight_decay,
                      bc_rounds=args.bc_rounds, bc_gate_folds=args.bc_gate_folds,
                      torch_threads=args.torch_threads, sil=sil)
    except (FileExistsError, ValueError, YarnEnvError) as exc:
        print(f"train: error: {exc}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)
    cfg = read_config(args.out) or {}
    if getattr(model, "interrupted", False):
        print(f"interrupted at {cfg.get('total_timesteps')} steps: model, normalization and config.json "
              f"written to {args.out} (continue with --resume {args.out})", file=sys.stderr)
        return INTERRUPTED_STATUS
    print(f"model written to {Path(args.out) / 'model.zip'} ({cfg.get('wall_time_s')} s, "
          f"{cfg.get('steps_per_s')} steps/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
