"""The training modes, one module each, behind the set-up of :mod:`yarn_env.training.session`.

Each module has

* ``prepare(session)``: its part of the run's record before anything is written (the
  residual, the schedule), after the folder and the hyperparameters are checked;
* ``configure(session)``: what needs the claimed folder and the resolved scene (the
  schedule moved to the drawn eye);
* ``pretrain(session)``: what runs on the built model before reinforcement learning
  (behaviour cloning, self-imitation, or nothing).

:func:`mode_of` picks the module of a :class:`~yarn_env.training.config.TrainConfig`
(:attr:`~yarn_env.training.config.TrainConfig.mode`).
"""
from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["mode_of"]


def mode_of(cfg) -> ModuleType:
    """The module of ``cfg.mode``: :mod:`.policy`, :mod:`.schedule` or :mod:`.self_imitation`."""
    return importlib.import_module(f"{__name__}.{cfg.mode}")
