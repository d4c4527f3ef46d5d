"""Behaviour cloning of a two-decision schedule policy from planner demonstrations.

The demonstrations (:mod:`yarn_env.training.schedule_demos`) give, per drawn scene, the observation
at reset, the one at the end of phase 0 and the planner's second action. The policy
network of a stable-baselines3 PPO model (its ``MlpPolicy``: the action mean that
:mod:`agents.export` writes) is fitted to them by supervised regression (Adam, mean
squared error over the action entries each decision uses):

* at reset: ``a[:4] = 0`` (phase 0 is Table 3 translated, as in the demonstrations);
* at the end of phase 0 of a demonstration the planner hooked: ``a'[4:]`` = its action,
  and, with a go / no-go gate (``miss_below``), ``a'[0] = +1``;
* of one it did not hook (gate only): ``a'[0] = -1`` (the clean miss).

The planner hooks most scenes, the cloned policy fewer: a gate taught by the planner's
outcomes says go almost everywhere. :func:`crossfit_go` teaches it the policy's own:
the demonstrations are split into ``folds``; a policy cloned on all folds but one plays
that fold's scenes, and ``go`` is where it hooked them (the gate's targets, ``+1`` there
and ``-1`` elsewhere, in the final fit on all of them).

The planner's plan is one of many schedules that hook a scene, and the one it stops at
varies from scene to scene more than the scenes do. With ``rounds`` > 0 (and the
search's every candidate recorded, ``cand_x`` / ``cand_score``), the targets are
re-chosen after each fit: per scene the hooked candidate (score >= ``HOOKED_SCORE``)
nearest to the fitted action, then fitted again, so that the map aims at each scene's
hooking set with as little variation between scenes as the sets allow.

The observation normalization (``VecNormalize``) is set to the mean and variance of the
second decision's observations (the first's, the yarn at rest, lie outside them and are
clipped; the network tells the two decisions apart by that) and is frozen.
"""
from __future__ import annotations

import numpy as np

__all__ = ["clone", "clone_files", "crossfit_go", "retarget", "set_normalization", "targets"]

#: the least score of a hooked schedule that counts as a target (10 + 1000 * 0.5 mm clearance)
HOOKED_SCORE = 10.5


def retarget(demos: dict, fitted: np.ndarray) -> dict:
    """``demos`` with each hooked scene's ``action_second`` replaced by its hooked
    candidate nearest to ``fitted`` ``(N, A)`` (the current fit's second actions);
    scenes without candidates keep theirs."""
    if "cand_x" not in demos:
        return demos
    out = dict(demos)
    act = np.array(demos["action_second"], dtype=np.float32)
    cols = [j for j in range(4, act.shape[1]) if j % 4]         # (v_y, v_z, steps) of phases 1..
    for i in np.flatnonzero(demos["success"]):
        ok = np.nan_to_num(demos["cand_score"][i], nan=-np.inf) >= HOOKED_SCORE
        if ok.any():
            cand = demos["cand_x"][i][ok]
            k = np.argmin(((cand - fitted[i, cols]) ** 2).sum(axis=1))
            act[i, cols] = cand[k]
    out["action_second"] = act
    return out


def targets(demos: dict, gate: bool, go=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The regression data: observations ``(m, obs_dim)``, targets ``(m, A)`` and weights
    ``(m, A)`` (1 where an entry is fitted, 0 where that decision does not use it);
    ``go`` ``(N,)`` bool the gate's go scenes (None: those the planner hooked)."""
    n, a_dim = demos["action_second"].shape
    hooked = demos["success"].astype(bool)
    go = hooked if go is None else np.asarray(go, dtype=bool)
    second = demos["evaluations"] > 0            # episodes that reached the second decision
    obs = [demos["obs_first"]]
    tgt = [np.zeros((n, a_dim))]
    w1 = np.zeros((n, a_dim))
    w1[:, :4] = 1.0
    wts = [w1]
    sel = second & (hooked | gate)
    go = go[sel]
    t2 = np.array(demos["action_second"], dtype=float)[sel]
    w2 = np.zeros_like(t2)
    w2[hooked[sel], 4:] = 1.0
    if gate:
        t2[:, 0] = np.where(go, 1.0, -1.0)
        w2[:, 0] = 1.0
    obs.append(demos["obs_second"][sel])
    tgt.append(t2)
    wts.append(w2)
    return (np.concatenate(obs).astype(np.float32), np.concatenate(tgt).astype(np.float32),
            np.concatenate(wts).astype(np.float32))


def set_normalization(vecnormalize, x: np.ndarray) -> None:
    """``vecnormalize``'s observation statistics set to those of ``x`` ``(m, obs_dim)`` and frozen."""
    vecnormalize.obs_rms.mean = x.mean(axis=0)
    vecnormalize.obs_rms.var = x.var(axis=0)
    vecnormalize.obs_rms.count = float(len(x))
    vecnormalize.training = False


def clone(model, vecnormalize, demos: dict, gate: bool, epochs: int = 3000, lr: float = 1e-3,
          seed: int = 0, weight_decay: float = 0.0, rounds: int = 0, go=None) -> dict:
    """Fit ``model``'s policy mean to ``demos`` (module docstring), in place; sets and
    freezes ``vecnormalize``'s observation statistics. ``weight_decay`` is AdamW's (it
    keeps the map from the few demonstrations smooth). Returns ``{"loss": final weighted
    MSE, "samples": m, "hooked": demos hooked, "demos": n}``."""
    import torch as th

    set_normalization(vecnormalize, demos["obs_second"][demos["evaluations"] > 0].astype(np.float64))
    policy = model.policy
    th.manual_seed(seed)
    threads = th.get_num_threads()
    th.set_num_threads(1)   # a few hundred samples: one thread is fastest on a shared machine
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())

    def act(o):
        return policy.action_net(policy.mlp_extractor.forward_actor(o))
    second = th.as_tensor(vecnormalize.normalize_obs(demos["obs_second"].astype(np.float32)))
    for _ in range(rounds + 1):
        obs, tgt, wts = targets(demos, gate, go)
        x = th.as_tensor(vecnormalize.normalize_obs(obs), dtype=th.float32)
        y, w = th.as_tensor(tgt), th.as_tensor(wts)
        opt = th.optim.AdamW(params, lr=lr, weight_decay=weight_decay)
        policy.set_training_mode(True)
        loss = th.tensor(0.0)
        for _ in range(epochs):
            loss = ((act(x) - y) ** 2 * w).sum() / w.sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
        policy.set_training_mode(False)
        with th.no_grad():
            demos = retarget(demos, act(second).numpy())
    th.set_num_threads(threads)
    return {"loss": float(loss.detach()), "samples": int(len(x)), "hooked": int(demos["success"].sum()),
            "demos": int(len(demos["success"])), "rounds": int(rounds)}


def crossfit_go(model, vecnormalize, demos: dict, decider, env, folds: int = 5, **fit) -> np.ndarray:
    """Where a policy cloned without a scene hooks it: ``(N,)`` bool (module docstring).
    ``env`` a ``YarnPiecingEnv`` of the demonstrations' scene (``observe_hook``); ``fit``
    :func:`clone`'s keywords. ``model`` is left as it was."""
    import copy

    from yarn_env.policies.policy import PolicyAgent
    from .episodes import run_episode
    from .runs import NormalizedPolicy
    n = len(demos["seeds"])
    fold = np.arange(n) % folds
    go = np.zeros(n, dtype=bool)
    saved = copy.deepcopy(model.policy.state_dict())
    for f in range(folds):
        keep = fold != f
        clone(model, vecnormalize, {k: (v[keep] if np.ndim(v) else v) for k, v in demos.items()},
              False, **fit)
        agent = PolicyAgent(NormalizedPolicy(model, vecnormalize, {"schedule": decider.to_dict()}),
                            env.control_dt, env.v_max)
        for i in np.flatnonzero(~keep):
            go[i] = run_episode(agent, env, int(demos["seeds"][i]))[0]["success"]
        model.policy.load_state_dict(saved)
    return go


def clone_files(model, venv, decider, paths, epochs: int, seed: int, weight_decay: float,
                rounds: int, folds: int, env_args) -> dict:
    """Behaviour cloning of ``model`` (a PPO schedule policy, ``venv`` its VecNormalize) on
    the demonstration files ``paths`` for the two-decision ``decider``; ``folds`` > 1 with
    a gate: :func:`crossfit_go` in an env of ``env_args`` (scene, overrides, env kwargs).
    Returns the record for ``config.json``."""
    import json
    import time

    from .schedule_demos import load_demos
    demos = load_demos(*paths)
    recorded = json.loads(str(demos["schedule"]))
    mine = decider.to_dict()
    differ = sorted(k for k in recorded if k not in ("decisions", "miss_below") and recorded[k] != mine.get(k))
    if differ or decider.decisions != 2:
        raise ValueError(f"--demos {list(map(str, paths))}: recorded for schedule {recorded}, not for this "
                         f"run's {mine} (differs in {differ or ['decisions']}; pass --decisions 2)")
    start = time.perf_counter()
    fit = dict(epochs=epochs, seed=seed, weight_decay=weight_decay, rounds=rounds)
    go = None
    if folds > 1 and decider.miss_below is not None:
        from yarn_env.piecing.env import YarnPiecingEnv

        env = YarnPiecingEnv(env_args[0], overrides=env_args[1], **env_args[2])
        go = crossfit_go(model, venv, demos, decider, env, folds, **fit)
        env.close()
    stats = clone(model, venv, demos, decider.miss_below is not None, go=go, **fit)
    if go is not None:
        stats.update(gate_folds=int(folds), crossfit_hooked=int(go.sum()))
    return {**stats, "files": [str(p) for p in paths], "epochs": int(epochs),
            "weight_decay": float(weight_decay),
            "seconds": round(time.perf_counter() - start, 2)}
