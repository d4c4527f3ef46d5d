"""Behaviour cloning of a two-decision schedule policy from planner demonstrations.

The demonstrations (:mod:`agents.schedule_demos`) give, per drawn scene, the observation
at reset, the one at the end of phase 0 and the planner's second action. The policy
network of a stable-baselines3 PPO model (its ``MlpPolicy``: the action mean that
:mod:`agents.export` writes) is fitted to them by supervised regression (Adam, mean
squared error over the action entries each decision uses):

* at reset: ``a[:4] = 0`` (phase 0 is Table 3 translated, as in the demonstrations);
* at the end of phase 0 of a demonstration the planner hooked: ``a'[4:]`` = its action,
  and, with a go / no-go gate (``miss_below``), ``a'[0] = +1``;
* of one it did not hook (gate only): ``a'[0] = -1`` (the clean miss).

The observation normalization (``VecNormalize``) is set to the mean and variance of the
second decision's observations (the first's, the yarn at rest, lie outside them and are
clipped; the network tells the two decisions apart by that) and is frozen.
"""
from __future__ import annotations

import numpy as np

__all__ = ["clone", "targets"]


def targets(demos: dict, gate: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The regression data: observations ``(m, obs_dim)``, targets ``(m, A)`` and weights
    ``(m, A)`` (1 where an entry is fitted, 0 where that decision does not use it)."""
    n, a_dim = demos["action_second"].shape
    hooked = demos["success"].astype(bool)
    second = demos["evaluations"] > 0            # episodes that reached the second decision
    obs = [demos["obs_first"]]
    tgt = [np.zeros((n, a_dim))]
    w1 = np.zeros((n, a_dim))
    w1[:, :4] = 1.0
    wts = [w1]
    sel = second & (hooked | gate)
    t2 = np.array(demos["action_second"], dtype=float)[sel]
    w2 = np.zeros_like(t2)
    w2[hooked[sel], 4:] = 1.0
    if gate:
        t2[:, 0] = np.where(hooked[sel], 1.0, -1.0)
        w2[:, 0] = 1.0
    obs.append(demos["obs_second"][sel])
    tgt.append(t2)
    wts.append(w2)
    return (np.concatenate(obs).astype(np.float32), np.concatenate(tgt).astype(np.float32),
            np.concatenate(wts).astype(np.float32))


def clone(model, vecnormalize, demos: dict, gate: bool, epochs: int = 3000, lr: float = 1e-3,
          seed: int = 0) -> dict:
    """Fit ``model``'s policy mean to ``demos`` (module docstring), in place; sets and
    freezes ``vecnormalize``'s observation statistics. Returns ``{"loss": final weighted
    MSE, "samples": m, "hooked": demos hooked, "demos": n}``."""
    import torch as th

    second = demos["obs_second"][demos["evaluations"] > 0].astype(np.float64)
    vecnormalize.obs_rms.mean = second.mean(axis=0)
    vecnormalize.obs_rms.var = second.var(axis=0)
    vecnormalize.obs_rms.count = float(len(second))
    vecnormalize.training = False
    obs, tgt, wts = targets(demos, gate)
    x = th.as_tensor(vecnormalize.normalize_obs(obs), dtype=th.float32)
    y, w = th.as_tensor(tgt), th.as_tensor(wts)
    policy = model.policy
    th.manual_seed(seed)
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    opt = th.optim.Adam(params, lr=lr)
    policy.set_training_mode(True)
    loss = th.tensor(0.0)
    for _ in range(epochs):
        mean = policy.action_net(policy.mlp_extractor.forward_actor(x))
        loss = ((mean - y) ** 2 * w).sum() / w.sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    policy.set_training_mode(False)
    return {"loss": float(loss.detach()), "samples": int(len(x)), "hooked": int(demos["success"].sum()),
            "demos": int(len(demos["success"]))}
