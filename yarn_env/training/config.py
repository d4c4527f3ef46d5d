"""The settings of one training run: :class:`TrainConfig`, validated when it is built.

Every field is an option of ``yarn-env train`` / ``python -m agents.train`` (the field
``n_envs`` is ``--n-envs``, ``hp_overrides`` the ``--hp`` items, ``overrides`` the
``--set`` items, ``baselines`` the ``--baseline`` items, ``sil`` the ``--sil-*`` /
``--gate-*`` options together); a bad value raises ``ValueError`` naming the option, the
value and what is allowed, before anything is read or written. Which training mode a
config selects (:attr:`TrainConfig.mode`) is one of :data:`MODES`:

* ``"policy"``: a policy that acts on the environment, optionally as a residual on a
  schedule (``--residual``), trained by reinforcement learning
  (:mod:`yarn_env.training.modes.policy`);
* ``"schedule"``: a schedule policy (``--schedule``) whose action decides the episode's
  schedule, optionally behaviour-cloned from planner demonstrations first (``--demos``,
  :mod:`yarn_env.training.modes.schedule`);
* ``"self_imitation"``: a residual policy first fitted to its own noisy hooks
  (``--sil-rounds``, :mod:`yarn_env.training.modes.self_imitation`).

All three share one set-up (:mod:`yarn_env.training.session`) and may end with ``steps``
of reinforcement learning. This module imports neither torch nor stable-baselines3.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from .episodes import SEED_MAX

__all__ = ["ALGOS", "DEFAULT_CHECKPOINT_FREQ", "ENV_ID", "MODES", "SEED_MAX", "TrainConfig"]

#: the stable-baselines3 algorithms ``--algo`` names
ALGOS = ("ppo", "sac")
#: the environment id (also the key of the hyperparameter files)
ENV_ID = "yarn_env/YarnPiecing-v0"
#: default steps between checkpoints
DEFAULT_CHECKPOINT_FREQ = 2000
#: the training modes (:attr:`TrainConfig.mode`)
MODES = ("policy", "schedule", "self_imitation")


def _is_int(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _int_at_least(flag: str, value, low: int, allowed: str | None = None, optional: bool = False) -> None:
    if optional and value is None:
        return
    if not _is_int(value) or value < low:
        wanted = allowed or ("a positive integer" if low == 1 else f"an integer >= {low}")
        raise ValueError(f"{flag} {value!r}: expected {wanted}")


@dataclass(frozen=True)
class TrainConfig:
    """One training run (module docstring); built by :func:`yarn_env.training.train.train`
    from its keywords and by the command line from its options.

    Attributes
    ----------
    scene : str or None
        Scene file or bundled scene name (None: the environment's default scene).
    algo : str
        One of :data:`ALGOS`.
    steps : int or None
        Environment steps to train (None: the hyperparameter file's ``n_timesteps``; 0 only
        with ``demos`` or ``sil``: no reinforcement learning after them). A schedule policy's
        step is one episode.
    out : Path
        The run's folder.
    n_envs, n_steps : int or None
        Environments stepped together; PPO's rollout length per environment (None: the file's).
    seed : int in [0, :data:`SEED_MAX`]
    eval_freq, eval_episodes : int >= 1
        Evaluate every ``eval_freq`` environment steps on ``eval_episodes`` episodes.
    checkpoint_freq : int >= 0
        Steps between checkpoints (0: none).
    resume : Path or None
        A run folder to continue.
    residual, residual_scale, residual_translate
        A residual on this schedule, scaled by ``residual_scale`` in (0, 2] (default 0.3).
    schedule, decisions, miss_below
        A schedule policy about this start; 1 or 2 decisions; the second action's miss
        threshold.
    demos : tuple of str or None
        Demonstration files to clone first (schedule mode).
    bc_epochs, bc_weight_decay, bc_rounds, bc_gate_folds
        Behaviour cloning's Adam steps (>= 1), AdamW weight decay (>= 0), re-targeting rounds
        (>= 0) and gate folds (0 or >= 2).
    sil : :class:`yarn_env.training.sil.SelfImitation` or None
        Self-imitation settings (self-imitation mode).
    max_minutes : float > 0 or None
        Wall-time budget [min].
    hyperparams, hp_overrides
        Hyperparameter file (None: the shipped one of ``algo``) and ``{key: value}`` overrides.
    torch_threads : int >= 1
    verbose : 0, 1 or 2
    tensorboard, force, observe_hook, observe_time : bool
    overrides : tuple of str
        ``section.key=value`` changes of the scene.
    baselines : dict
        ``{name: success rate in [0, 1]}`` lines on ``curve.png``.
    subproc : bool
        Accepted for older callers; changes nothing.
    """

    scene: str | None = None
    algo: str = "ppo"
    steps: int | None = None
    out: Path | None = None
    n_envs: int | None = None
    seed: int = 0
    eval_freq: int = 2000
    eval_episodes: int = 10
    tensorboard: bool = False
    force: bool = False
    subproc: bool = True
    overrides: tuple = ()
    n_steps: int | None = None
    resume: Path | None = None
    observe_hook: bool = False
    observe_time: bool = False
    residual: str | None = None
    residual_scale: float | None = None
    residual_translate: bool = False
    max_minutes: float | None = None
    hyperparams: str | None = None
    hp_overrides: dict = field(default_factory=dict)
    checkpoint_freq: int = DEFAULT_CHECKPOINT_FREQ
    verbose: int = 0
    baselines: dict = field(default_factory=dict)
    schedule: str | None = None
    decisions: int = 1
    miss_below: float | None = None
    demos: tuple | None = None
    bc_epochs: int = 3000
    bc_weight_decay: float = 0.0
    bc_rounds: int = 0
    bc_gate_folds: int = 0
    torch_threads: int = 1
    sil: object | None = None

    def __post_init__(self):
        put = object.__setattr__  # frozen: the normal forms are set once, here
        if self.out is None:
            raise ValueError("--out: a folder is required")
        put(self, "out", Path(self.out))
        if self.resume is not None:
            put(self, "resume", Path(self.resume))
        if isinstance(self.overrides, str):
            raise ValueError(f"--set {self.overrides!r}: expected a list of SECTION.KEY=VALUE strings")
        put(self, "overrides", tuple(self.overrides or ()))
        for item in self.overrides:
            if not isinstance(item, str) or "=" not in item or "." not in item.split("=", 1)[0]:
                raise ValueError(f"--set {item!r}: expected SECTION.KEY=VALUE, e.g. gripper.ramp=0.01")
        put(self, "hp_overrides", dict(self.hp_overrides or {}))
        put(self, "baselines", dict(self.baselines or {}))
        if isinstance(self.demos, (str, Path)):
            put(self, "demos", (self.demos,))
        put(self, "demos", tuple(str(p) for p in self.demos) if self.demos else None)
        self._check_numbers()
        self._check_mode()

    def _check_numbers(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"--algo {self.algo!r}: expected one of {ALGOS}")
        if self.n_steps is not None and self.algo != "ppo":
            raise ValueError(f"--n-steps {self.n_steps}: PPO's rollout length; --algo {self.algo} has none")
        _int_at_least("--n-steps", self.n_steps, 2, optional=True)
        _int_at_least("--checkpoint-freq", self.checkpoint_freq, 0, "0 (none) or a number of steps")
        _int_at_least("--torch-threads", self.torch_threads, 1)
        _int_at_least("--n-envs", self.n_envs, 1, optional=True)
        _int_at_least("--eval-freq", self.eval_freq, 1)
        _int_at_least("--eval-episodes", self.eval_episodes, 1)
        if not _is_int(self.seed) or not 0 <= self.seed <= SEED_MAX:
            raise ValueError(f"--seed {self.seed!r}: expected an integer in [0, {SEED_MAX}]")
        if self.verbose not in (0, 1, 2) or isinstance(self.verbose, bool):
            raise ValueError(f"--verbose {self.verbose!r}: expected 0, 1 or 2")
        if self.decisions not in (1, 2) or isinstance(self.decisions, bool):
            raise ValueError(f"--decisions {self.decisions!r}: expected 1 or 2")
        if self.max_minutes is not None and not (isinstance(self.max_minutes, (int, float))
                                                 and self.max_minutes > 0 and math.isfinite(self.max_minutes)):
            raise ValueError(f"--max-minutes {self.max_minutes!r}: expected a number of minutes > 0")
        if self.miss_below is not None and not (isinstance(self.miss_below, (int, float))
                                                and math.isfinite(self.miss_below)):
            raise ValueError(f"--miss-below {self.miss_below!r}: expected a finite number")
        _int_at_least("--bc-epochs", self.bc_epochs, 1)
        _int_at_least("--bc-rounds", self.bc_rounds, 0)
        if not _is_int(self.bc_gate_folds) or self.bc_gate_folds < 0 or self.bc_gate_folds == 1:
            raise ValueError(f"--bc-gate-folds {self.bc_gate_folds!r}: expected 0 (the planner's outcomes) "
                             "or an integer >= 2")
        if not (isinstance(self.bc_weight_decay, (int, float)) and self.bc_weight_decay >= 0
                and math.isfinite(self.bc_weight_decay)):
            raise ValueError(f"--bc-weight-decay {self.bc_weight_decay!r}: expected a finite number >= 0")
        for name, rate in self.baselines.items():
            if not (isinstance(rate, (int, float)) and 0 <= rate <= 1):
                raise ValueError(f"--baseline {name}={rate!r}: expected a success rate in [0, 1]")
        pretrained = bool(self.demos) or self.sil is not None
        if self.steps is not None and not (_is_int(self.steps) and (self.steps >= 1 or
                                                                    (self.steps == 0 and pretrained))):
            raise ValueError(f"--steps {self.steps!r}: expected a positive integer (0 only with --demos "
                             "or --sil-rounds)")

    def _check_mode(self) -> None:
        from .residual import check_residual, check_translate
        check_residual(self.residual, self.residual_scale)
        check_translate(self.residual_translate, self.residual, self.observe_hook)
        if self.schedule is not None:
            if self.residual is not None:
                raise ValueError(f"--schedule {self.schedule!r} and --residual {self.residual!r}: a schedule "
                                 "policy decides the whole schedule; choose one")
            from yarn_env.errors import SceneError
            from yarn_env.policies.schedule_action import ScheduleAction
            try:
                ScheduleAction(start=self.schedule)
            except SceneError as exc:
                raise ValueError(f"--schedule {self.schedule!r}: {exc}") from None
        if self.demos and (self.schedule is None or self.resume is not None or self.algo != "ppo"):
            raise ValueError("--demos: behaviour cloning of a new PPO schedule policy (--schedule, no --resume)")
        if self.sil is not None:
            from .sil import SelfImitation
            if not isinstance(self.sil, SelfImitation):
                raise ValueError(f"sil {self.sil!r}: expected a yarn_env.training.sil.SelfImitation or None")
            if self.residual is None or self.resume is not None or self.algo != "ppo":
                raise ValueError("--sil-rounds: self-imitation of a new PPO residual policy (--residual, "
                                 "no --resume)")

    @property
    def mode(self) -> str:
        """The training mode, one of :data:`MODES` (module docstring)."""
        if self.schedule is not None:
            return "schedule"
        if self.sil is not None:
            return "self_imitation"
        return "policy"

    @property
    def scale(self) -> float | None:
        """The residual scale in effect: ``residual_scale``, 0.3 by default with a residual."""
        if self.residual is None:
            return None
        from .residual import DEFAULT_SCALE
        return DEFAULT_SCALE if self.residual_scale is None else float(self.residual_scale)

    @property
    def env_kwargs(self) -> dict:
        """The environment's observation options ``{"observe_hook", "observe_time"}``."""
        return {"observe_hook": bool(self.observe_hook), "observe_time": bool(self.observe_time)}

    def replace(self, **changes) -> TrainConfig:
        """A copy with ``changes`` (validated again)."""
        return replace(self, **changes)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The keyword names of :func:`yarn_env.training.train.train` (the fields)."""
        return tuple(f.name for f in fields(cls))
