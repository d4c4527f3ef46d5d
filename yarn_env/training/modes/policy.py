"""Mode ``policy``: a policy acting on the environment, trained by reinforcement learning.

With ``--residual NAME`` the policy is a residual on that schedule
(:class:`~yarn_env.policies.residual_base.ResidualBase`: the environment receives
``clip(base(t) + S * a, -1, 1)``); ``--residual-translate`` first moves the schedule to
each drawn eye and yarn start (:func:`yarn_env.training.residual.scene_action`).
"""
from __future__ import annotations

__all__ = ["configure", "prepare", "pretrain"]


def prepare(session) -> None:
    """The residual's record and translated schedule (``session.residual``,
    ``session.translate``); nothing without ``--residual``."""
    from yarn_env.policies.residual_base import ResidualBase

    from ..residual import scene_action
    cfg = session.cfg
    if cfg.residual is None:
        return
    if cfg.residual_translate:
        session.translate = scene_action(session.scene, cfg.overrides, cfg.env_kwargs, cfg.residual)
    session.residual = ResidualBase(cfg.residual, cfg.scale, session.translate).to_config()


def configure(session) -> None:
    """Nothing: a policy's environment needs only the record of :func:`prepare`."""


def pretrain(session) -> None:
    """Nothing: reinforcement learning starts from the new (or resumed) model."""
