"""Mode ``self_imitation``: a residual policy first fitted to its own noisy hooks.

The residual of mode ``policy`` (:mod:`yarn_env.training.modes.policy`), then ``R`` rounds
of noisy play and fitting and, with ``--gate-episodes``, the go / no-go gate
(:mod:`yarn_env.training.sil`, ``out/gate.npz``), before any reinforcement learning
(``--steps 0``: none). ``--max-minutes`` also bounds the rounds (the one that passes the
budget is the last).
"""
from __future__ import annotations

import time

from . import policy

__all__ = ["configure", "prepare", "pretrain"]

prepare = policy.prepare
configure = policy.configure


def pretrain(session) -> None:
    """The self-imitation rounds and gate (the record's ``sil`` and ``gate``)."""
    from ..sil import run as self_imitate
    cfg = session.cfg
    sil_eval = session.make_vec(session.scene, session.n_envs, cfg.seed + 20_000, **session.vec)
    deadline = None if cfg.max_minutes is None else time.perf_counter() + 60.0 * cfg.max_minutes
    session.config.update(self_imitate(session.model, session.venv, session.raw, sil_eval, cfg.sil, session.out,
                                       cfg.eval_episodes, cfg.seed, cfg.verbose == 0, deadline))
    sil_eval.close()
    session.write_config()
