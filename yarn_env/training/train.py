"""Train a stable-baselines3 agent on the piecing environment.

    yarn-env train --scene piecing_random --algo ppo|sac --out DIR
                   (or python -m agents.train, the same options)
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
(:mod:`yarn_env.training.hyperparams`; default ``yarn_env/training/hyperparams/<algo>.yml``, another
with ``--hyperparams``); ``--steps`` (``n_timesteps``), ``--n-envs``,
``--n-steps`` and ``--hp KEY=VALUE`` override its values.

:func:`train` (its keywords are the fields of
:class:`~yarn_env.training.config.TrainConfig`) and :func:`run` (a ``TrainConfig``) do the
same from Python; the set-up every mode shares is :mod:`yarn_env.training.session`, each
mode (policy, residual; schedule policy with behaviour cloning; self-imitation) a module of
:mod:`yarn_env.training.modes`. torch and stable-baselines3 (the ``rl`` extra) are imported
only when a run starts; without them the command is one line naming the extra.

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
:mod:`yarn_env.training.evaluate` reads it), and ``DIR/tb/`` TensorBoard logs with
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
(:func:`yarn_env.training.checkpoints.resume_point`), and prints which file, for ``--steps``
more steps; ``evaluations.npz`` and ``progress.csv`` carry on from that step.

``--observe-hook`` / ``--observe-time`` add the hook's eye pose and the
episode time to the observation (the environment's ``observe_hook`` /
``observe_time``). ``--residual NAME`` trains a residual policy on a schedule
of :mod:`yarn_env.policies.schedules` (Johannink et al. 2019, :mod:`yarn_env.training.residual`):
the environment receives ``clip(base(t) + S * a, -1, 1)``, ``S =
--residual-scale`` (default 0.3). PPO then starts with a small action noise
(``log_std_init = -1`` unless the file's ``policy_kwargs`` sets it), so the
untrained agent plays nearly the schedule.
``--set`` changes the scene like ``yarn-env --set`` (recorded in config.json).
``--decisions 2`` makes a schedule policy act twice (at reset and at the end of phase 0,
:mod:`yarn_env.policies.schedule_action`; ``--miss-below X``: its second action's first
entry below ``X`` chooses a clean miss). ``--demos FILE ...`` (written by
:mod:`yarn_env.training.schedule_demos`) first fits the policy to the planner's demonstrations
(:mod:`yarn_env.training.bc`, behaviour cloning); ``--steps 0`` then trains no further.
``--demo-episodes N`` first writes ``N`` of them (seeds ``--demo-seed`` on) to
``DIR/demos.npz`` and clones those too (an existing file is reused).
``--sil-rounds R`` (with ``--residual``) first fits the policy to its own hooks in ``R``
rounds of noisy play, then ``--gate-episodes N`` fits a go / no-go gate to its outcomes
(:mod:`yarn_env.training.sil`; ``DIR/gate.npz``); ``--steps 0`` then trains no further.
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

import numpy as np

from .config import ALGOS, DEFAULT_CHECKPOINT_FREQ, ENV_ID, TrainConfig
from .curve import parse_baseline, write_curve
from .runs import (check_run_folder, clear_run, file_sha256, load_trained, read_config, versions,  # noqa: F401
                   write_config)
from .session import (RESIDUAL_LOG_STD_INIT, ProgressCallback, check_resume as _check_resume,  # noqa: F401
                      log, normalized as _normalized, sigint_ignored as _sigint_ignored,
                      _logger, vec_env as _vec_env)

#: exit status after Ctrl-C (128 + SIGINT)
INTERRUPTED_STATUS = 130

__all__ = ["ALGOS", "ENV_ID", "TrainConfig", "add_arguments", "load_trained", "main", "read_config", "run",
           "run_args", "train", "write_config", "write_curve"]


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
    """Train and save; returns the trained model: :func:`run` of the
    :class:`~yarn_env.training.config.TrainConfig` of these keywords (its fields; a bad value
    is a ``ValueError`` naming the option before anything is written).

    Hyperparameters come from ``hyperparams`` (a file in rl-zoo3's layout,
    :mod:`yarn_env.training.hyperparams`; default ``yarn_env/training/hyperparams/<algo>.yml``);
    ``steps`` (``n_timesteps``), ``n_envs``, ``n_steps`` (PPO's rollout length
    per environment) and ``hp_overrides`` (``{key: value}``) override it when
    not None. ``max_minutes`` stops training after that much wall time (the
    model is saved as usual; ``config.json`` records the steps reached).

    ``overrides`` are ``section.key=value`` strings applied to the scene;
    ``resume`` a folder of an earlier run to continue (its newest state,
    :func:`yarn_env.training.checkpoints.resume_point`: model, normalization, step count;
    the environment options and residual must be the same; ``steps`` more
    steps are trained; ``out`` may be that folder);
    ``observe_hook`` / ``observe_time`` the environment's observation options;
    ``residual`` a schedule name of :mod:`yarn_env.policies.schedules` to train a
    residual policy on (:class:`yarn_env.training.residual.ResidualWrapper`, scale
    ``residual_scale``, default 0.3; with ``residual_translate`` the schedule moved to each
    drawn eye and yarn start, :mod:`yarn_env.policies.residual_base`). ``checkpoint_freq`` steps between
    checkpoints (0: none); ``verbose`` stable-baselines3's (0: a tqdm bar;
    1: its log table on stdout); ``baselines`` ``{name: success rate}``
    lines on ``curve.png``. ``schedule`` a start schedule name: train a schedule
    policy (:mod:`yarn_env.training.modes.schedule`; steps count episodes). The ``n_envs``
    environments are one native vector env (:mod:`yarn_env.training.vec`) in this process;
    ``subproc`` is accepted for older callers and changes nothing. ``torch_threads``: torch's
    intra-op threads for the network updates (``torch.set_num_threads``; 1 by default: on a
    loaded 2-core machine an Adam step of a [64, 64] MLP on 256 samples takes about 1 ms on
    one thread and 40-150 ms on two, which contend with the environment's). ``sil`` (an
    :class:`yarn_env.training.sil.SelfImitation`, a PPO residual policy, no ``resume``):
    first fit the policy to its own hooks, then the go / no-go gate
    (:mod:`yarn_env.training.modes.self_imitation`).

    Writes ``out/config.json`` at the start (``"complete": false``), at each
    checkpoint (``last_checkpoint``) and at the end (``wall_time_s`` of
    ``learn`` and ``steps_per_s`` = timesteps trained / ``wall_time_s``,
    evaluations included). A ``KeyboardInterrupt`` (Ctrl-C) during training
    saves the model, normalization and config (``"interrupted": true``) and
    the returned model has ``interrupted = True``.
    """
    return run(TrainConfig(
        scene=scene, algo=algo, steps=steps, out=out, n_envs=n_envs, seed=seed, eval_freq=eval_freq,
        eval_episodes=eval_episodes, tensorboard=tensorboard, force=force, subproc=subproc,
        overrides=overrides, n_steps=n_steps, resume=resume, observe_hook=observe_hook,
        observe_time=observe_time, residual=residual, residual_scale=residual_scale,
        residual_translate=residual_translate, max_minutes=max_minutes, hyperparams=hyperparams,
        hp_overrides=hp_overrides, checkpoint_freq=checkpoint_freq, verbose=verbose, baselines=baselines,
        schedule=schedule, decisions=decisions, miss_below=miss_below, demos=demos, bc_epochs=bc_epochs,
        bc_weight_decay=bc_weight_decay, bc_rounds=bc_rounds, bc_gate_folds=bc_gate_folds,
        torch_threads=torch_threads, sil=sil))


def run(cfg: TrainConfig, feature: str = "training"):
    """Train the run ``cfg`` and save it; returns the model (``interrupted`` set). The
    steps of :mod:`yarn_env.training.session`, with the mode's module of
    :mod:`yarn_env.training.modes` between them. ``feature`` names what needs the ``rl``
    extra in the error where it is missing (``"yarn-env train"``)."""
    from yarn_env.extras import require

    from . import session
    from .modes import mode_of
    if cfg.tensorboard:  # first: stable-baselines3 looks for it once, when it is imported
        require("tensorboard", "rl", "--tensorboard")
    require("torch", "rl", feature)
    require("stable_baselines3", "rl", feature, package="stable-baselines3")
    mode = mode_of(cfg)
    s = session.prepare(cfg, mode)
    with session.claimed(s):
        mode.configure(s)
        session.build(s, _vec_env_now)
        mode.pretrain(s)
        return session.learn_and_save(s)


def _vec_env_now(*args, **kwargs):
    """:func:`yarn_env.training.session.vec_env` through this module's ``_vec_env`` as it is
    when called (a test may replace it)."""
    return _vec_env(*args, **kwargs)


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``yarn-env train`` / ``python -m agents.train`` to ``ap`` (one
    definition for both commands); returns ``ap``. Imports neither torch nor
    stable-baselines3."""
    from yarn_env.policies.schedules import SCHEDULES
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
    return ap


#: the one-line description of the command (its ``--help``)
DESCRIPTION = __doc__.split("\n\n")[0]


def main(argv=None, prog: str = "python -m agents.train") -> int:
    """The command line (``argv``: its arguments, None: ``sys.argv[1:]``); returns the exit
    status: 0 trained, 2 a bad option or folder (one line on stderr), 130 interrupted."""
    ap = add_arguments(argparse.ArgumentParser(prog=prog, description=DESCRIPTION))
    return run_args(ap, ap.parse_args(argv))


def run_args(ap: argparse.ArgumentParser, args: argparse.Namespace, name: str = "train") -> int:
    """Run the parsed options ``args`` of ``ap`` (built by :func:`add_arguments`); errors of
    the options go through ``ap.error``, errors met later are one line ``{name}: error: ...``
    on stderr and status 2."""
    from yarn_env.errors import YarnEnvError

    from .hyperparams import parse_override
    if args.demo_episodes < 0:
        ap.error(f"--demo-episodes {args.demo_episodes}: expected an integer >= 0")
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
    demo_file = Path(args.out) / "demos.npz" if args.demo_episodes else None
    try:  # every option checked (TrainConfig) before anything runs or is written
        cfg = TrainConfig(
            scene=args.scene, algo=args.algo, steps=args.steps, out=Path(args.out), n_envs=args.n_envs,
            seed=args.seed, eval_freq=args.eval_freq, eval_episodes=args.eval_episodes,
            tensorboard=args.tensorboard, force=args.force, overrides=tuple(args.overrides),
            n_steps=args.n_steps, resume=Path(args.resume) if args.resume else None,
            observe_hook=args.observe_hook, observe_time=args.observe_time, residual=args.residual,
            residual_scale=args.residual_scale, residual_translate=args.residual_translate,
            max_minutes=args.max_minutes, hyperparams=args.hyperparams,
            hp_overrides=dict(parse_override(item) for item in args.hp_overrides),
            checkpoint_freq=args.checkpoint_freq, verbose=args.verbose,
            baselines=dict(parse_baseline(b) for b in args.baseline), schedule=args.schedule,
            decisions=args.decisions, miss_below=args.miss_below,
            demos=[*(args.demos or []), *([str(demo_file)] if demo_file else [])],
            bc_epochs=args.bc_epochs, bc_weight_decay=args.bc_weight_decay, bc_rounds=args.bc_rounds,
            bc_gate_folds=args.bc_gate_folds, torch_threads=args.torch_threads, sil=sil)
    except ValueError as exc:
        ap.error(str(exc))
    except ImportError as exc:  # MissingDependencyError: names the extra
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    if args.resume:
        from .checkpoints import resume_point
        try:
            point = Path(args.resume).is_dir() and resume_point(args.resume, read_config(args.resume))
        except ValueError as exc:  # an unreadable config.json
            ap.error(f"--resume {args.resume}: {exc}")
        if not point:
            ap.error(f"--resume {args.resume}: expected a folder written by agents.train or yarn-env train "
                     "(with model.zip or checkpoints/ of the run in its config.json)")
    try:  # before any work: a folder that holds a run needs --resume or --force
        check_run_folder(cfg.out, cfg.resume, cfg.force)
    except FileExistsError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    if demo_file is not None and not demo_file.is_file():
        from yarn_env.policies.planning import CEMSettings
        from yarn_env.safe_write import atomic_path

        from .schedule_demos import collect
        demo_file.parent.mkdir(parents=True, exist_ok=True)
        data = collect(args.scene, args.demo_episodes, args.demo_seed,
                       CEMSettings(iterations=args.demo_iterations), progress=args.verbose == 0,
                       env_kwargs={"overrides": tuple(args.overrides)})
        try:
            with atomic_path(demo_file, what="--out") as tmp:  # never over another run's file
                np.savez_compressed(tmp, **data)
        except YarnEnvError as exc:
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 2

    def terminate(signum, frame):  # SIGTERM: save like Ctrl-C
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        model = run(cfg, feature=name if name != "train" else "agents.train")
    except (FileExistsError, ValueError, YarnEnvError) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)
    record = read_config(args.out) or {}
    if getattr(model, "interrupted", False):
        print(f"interrupted at {record.get('total_timesteps')} steps: model, normalization and config.json "
              f"written to {args.out} (continue with --resume {args.out})", file=sys.stderr)
        return INTERRUPTED_STATUS
    print(f"model written to {Path(args.out) / 'model.zip'} ({record.get('wall_time_s')} s, "
          f"{record.get('steps_per_s')} steps/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
