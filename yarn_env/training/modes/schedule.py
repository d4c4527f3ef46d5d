"""Mode ``schedule``: a schedule policy, optionally behaviour-cloned from demonstrations first.

The policy's first action decides the episode's schedule about the start ``--schedule``
(:class:`~yarn_env.policies.schedule_action.ScheduleAction`; with ``--decisions 2`` a second
action at the end of phase 0, ``--miss-below X`` a clean miss), translated to the drawn eye
and yarn start where it observes them (``--observe-hook``). Its environment plays one whole
episode per step (:mod:`yarn_env.training.schedule_env`), so steps count episodes.
``--demos FILE ...`` (:mod:`yarn_env.training.schedule_demos`) first fits it to the
planner's demonstrations (:mod:`yarn_env.training.bc`).
"""
from __future__ import annotations

__all__ = ["configure", "prepare", "pretrain"]


def prepare(session) -> None:
    """The schedule about the start (``session.decider``; the record's ``schedule``)."""
    from yarn_env.policies.schedule_action import ScheduleAction
    session.decider = ScheduleAction(start=session.cfg.schedule)  # checked by TrainConfig


def configure(session) -> None:
    """The decider of the scene: its references from the env, translated to the drawn eye
    where the policy observes it; recorded in ``config.json``."""
    from yarn_env.errors import SceneError

    from ..residual import scene_action
    cfg = session.cfg
    try:
        decider = scene_action(session.scene, cfg.overrides, cfg.env_kwargs, cfg.schedule, bool(cfg.observe_hook),
                               decisions=cfg.decisions, miss_below=cfg.miss_below)
    except SceneError as exc:
        raise ValueError(f"--decisions {cfg.decisions} / --miss-below {cfg.miss_below}: {exc}") from None
    session.decider = session.vec["decider"] = decider
    session.config["schedule"] = decider.to_dict()
    session.write_config()


def pretrain(session) -> None:
    """Behaviour cloning on ``--demos`` (the record's ``bc``); nothing without."""
    cfg = session.cfg
    if not cfg.demos:
        return
    from ..bc import clone_files
    session.config["bc"] = clone_files(session.model, session.venv, session.decider, list(cfg.demos),
                                       cfg.bc_epochs, cfg.seed, cfg.bc_weight_decay, cfg.bc_rounds,
                                       cfg.bc_gate_folds, (session.scene, tuple(cfg.overrides), cfg.env_kwargs))
    session.write_config()
