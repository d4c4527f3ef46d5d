"""Self-imitation of a residual policy's own hooks, and the go / no-go gate fitted to its outcomes.

PPO on the piecing task learns to keep the yarn off the hook: a touch is avoided with
certainty, a hook is won rarely (README, "A closed-loop residual on translated Table 3").
Self-imitation keeps only the hooks. Each round ``r = 0 .. rounds - 1``:

1. the current policy plays ``episodes`` episodes on the training vector env (fresh draws
   of the scene's ``[random]`` ranges) with Gaussian noise of std ``noise`` on its action
   (the residual's units; PPO's own exploration, ``log_std = log(noise)``);
2. the ``(observation, action)`` pairs of the episodes that hooked are kept;
3. the policy's action mean is fitted to every pair kept so far (Adam on the squared
   error, minibatches of 256, the actor's layers re-initialized first; the observation
   normalization set to the kept observations' mean and variance).

This is filtered behaviour cloning with a binary return (Oh, Guo, Singh & Lee 2018,
"Self-Imitation Learning", ICML, imitates the agent's own better-than-expected episodes;
with a 0/1 return the imitated set is the hooked one, as in reward-weighted regression,
Peters & Schaal 2007). Round 0 plays the base schedule (a zero mean) with the noise.
After every round the deterministic policy plays ``eval_episodes`` episodes
(the same draws each round); their success rates are ``evaluations.npz``, the curve.

The policy still touches the hook in many scenes it does not hook. :func:`fit_gate` fits
a :class:`~yarn_env.policies.abort_gate.AbortGate` to the deterministic policy's own
outcomes on ``gate_episodes`` fresh draws: features the observations at ``gate_steps``
(before the yarn swings towards the hook, so that a stop there is a clean miss), a
[64, 64] tanh classifier of "hooked" (binary cross-entropy, AdamW, the iterate of least
held-out loss on a fifth kept aside), and the threshold with the most held-out hooks at
no more than ``gate_contact`` held-out contacts.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = ["SelfImitation", "fit_gate", "play", "run", "self_imitate"]

#: the classifier's hidden layers
GATE_HIDDEN = (64, 64)


@dataclass(frozen=True)
class SelfImitation:
    """The settings of a self-imitation run (``yarn-env train --sil-rounds R``; module docstring).

    Attributes
    ----------
    rounds : int >= 1
        Rounds of noisy play and fitting.
    episodes : int >= 1
        Noisy episodes per round.
    noise : float > 0
        The std of the action noise, in the residual's units.
    iterations : int >= 1
        Adam minibatch steps per fit.
    gate_episodes : int >= 0
        Deterministic episodes the gate is fitted on (0: no gate).
    gate_steps : tuple of int
        The control steps whose observations the gate reads; it decides at the last.
    gate_contact : float in [0, 1)
        The held-out contact rate the gate's threshold allows.
    """

    rounds: int = 12
    episodes: int = 1024
    noise: float = 0.5
    iterations: int = 3000
    gate_episodes: int = 0
    gate_steps: tuple = (2, 6, 10)
    gate_contact: float = 0.04

    def __post_init__(self):
        for flag, value, low in (("--sil-rounds", self.rounds, 1), ("--sil-episodes", self.episodes, 1),
                                 ("--sil-iterations", self.iterations, 1),
                                 ("--gate-episodes", self.gate_episodes, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{flag} {value!r}: expected an integer >= {low}")
        if self.gate_episodes and self.gate_episodes < 50:
            raise ValueError(f"--gate-episodes {self.gate_episodes}: expected 0 (no gate) or at least 50 "
                             "(a fifth of them chooses the threshold)")
        n = self.noise
        if isinstance(n, bool) or not isinstance(n, (int, float)) or not math.isfinite(n) or n <= 0:
            raise ValueError(f"--sil-noise {n!r}: expected a positive number (the action noise's std)")
        from yarn_env.policies.abort_gate import steps_ok
        if not steps_ok(self.gate_steps):
            raise ValueError(f"--gate-steps {list(self.gate_steps)}: expected increasing control steps >= 0")
        object.__setattr__(self, "gate_steps", tuple(self.gate_steps))
        c = self.gate_contact
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not 0.0 <= c < 1.0:
            raise ValueError(f"--gate-contact {c!r}: expected a contact rate in [0, 1)")

    def to_dict(self) -> dict:
        """The settings as ``config.json["sil"]["settings"]``."""
        return {**asdict(self), "gate_steps": list(self.gate_steps)}


def play(model, venv, normalize, episodes: int, deterministic: bool, seed: int | None = None,
         keep=None) -> list[dict]:
    """``episodes`` whole episodes of ``model`` in the SB3 ``venv`` (raw observations;
    ``normalize`` maps them to the policy's input), from a fresh ``reset`` (``venv.seed(seed)``
    first unless None). Episodes still running when enough have ended are dropped. Each
    episode: ``obs`` ``(T, obs_dim)`` float32 (``keep`` a tuple of steps: only those rows),
    ``act`` ``(T, 3)`` float32 (the policy's, noise included), ``success``, ``contact``
    (bool), ``steps``, ``return``."""
    if seed is not None:
        venv.seed(seed)
    obs = venv.reset()
    n = venv.num_envs
    bufs = [([], [], 0.0) for _ in range(n)]
    done_eps: list[dict] = []
    while len(done_eps) < episodes:
        act, _ = model.predict(normalize(obs), deterministic=deterministic)
        nxt, rew, dones, infos = venv.step(act)
        for i in range(n):
            o, a, ret = bufs[i]
            o.append(obs[i].copy())
            a.append(np.asarray(act[i], dtype=np.float32))
            ret += float(rew[i])
            bufs[i] = (o, a, ret)
            if dones[i]:
                info = infos[i]
                rows = np.array(o, dtype=np.float32)
                if keep is not None:
                    rows = rows[[k for k in keep if k < len(rows)]]
                done_eps.append({"obs": rows, "act": np.array(a, dtype=np.float32),
                                 "success": bool(info.get("is_success")),
                                 "contact": info.get("contact") is not None, "steps": len(o), "return": ret})
                bufs[i] = ([], [], 0.0)
        obs = nxt
    return done_eps[:episodes]


def _rates(eps: list[dict]) -> tuple[float, float]:
    return (float(np.mean([e["success"] for e in eps])), float(np.mean([e["contact"] for e in eps])))


def _reset_actor(model, zero: bool = False) -> None:
    """The policy's actor layers re-initialized (torch's default), or its output layer zeroed."""
    import torch as th
    policy = model.policy
    with th.no_grad():
        if zero:
            for p in policy.action_net.parameters():
                p.zero_()
            return
        for m in [*policy.mlp_extractor.policy_net, policy.action_net]:
            if isinstance(m, th.nn.Linear):
                m.reset_parameters()


def _fit_mean(model, x: np.ndarray, y: np.ndarray, iterations: int, lr: float, seed: int) -> float:
    """Adam on the squared error of the policy's action mean at ``x`` ``(m, obs_dim)``
    (normalized) to ``y`` ``(m, 3)``, minibatches of 256; returns the last batch's loss."""
    import torch as th

    policy = model.policy
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    xt, yt = th.as_tensor(x, dtype=th.float32), th.as_tensor(y, dtype=th.float32)
    gen = th.Generator().manual_seed(seed)
    opt = th.optim.Adam(params, lr=lr)
    policy.set_training_mode(True)
    loss = th.tensor(0.0)
    for _ in range(iterations):
        idx = th.randint(0, len(xt), (min(256, len(xt)),), generator=gen)
        loss = ((policy.action_net(policy.mlp_extractor.forward_actor(xt[idx])) - yt[idx]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    policy.set_training_mode(False)
    return float(loss.detach())


def self_imitate(model, vecnormalize, venv, eval_venv, rounds: int, episodes: int, noise: float,
                 eval_episodes: int, iterations: int = 3000, lr: float = 1e-3, seed: int = 0,
                 progress: bool = True, deadline: float | None = None) -> tuple[dict, dict]:
    """The rounds of the module docstring, in place on ``model`` (a PPO residual policy;
    ``vecnormalize`` its ``VecNormalize``, whose statistics are set and frozen; ``venv`` /
    ``eval_venv`` raw SB3 vector envs of the residual). ``deadline`` (``time.perf_counter``)
    stops after the round that passes it. Returns the record for ``config.json``
    (``rounds``: per round the noisy and evaluation rates, the pairs kept) and
    ``evaluations`` (``timesteps``, ``results``, ``successes`` for ``evaluations.npz``)."""
    import torch as th
    from tqdm.auto import tqdm

    from .bc import set_normalization
    with th.no_grad():
        model.policy.log_std.fill_(math.log(noise))
    th.manual_seed(seed)
    start = time.perf_counter()
    _reset_actor(model, zero=True)   # round 0 plays the base (a zero mean) with the noise
    xs, ys, rows = [], [], []
    evals = {"timesteps": [], "results": [], "successes": []}
    steps = 0
    bar = tqdm(total=rounds, desc="self-imitation", unit="round", disable=not progress)
    for r in range(rounds):
        eps = play(model, venv, vecnormalize.normalize_obs, episodes, False)
        steps += sum(e["steps"] for e in eps)
        hooked = [e for e in eps if e["success"]]
        xs += [e["obs"] for e in hooked]
        ys += [np.clip(e["act"], -1.0, 1.0) for e in hooked]
        loss = float("nan")
        if xs:
            x = np.concatenate(xs).astype(np.float64)
            set_normalization(vecnormalize, x)
            _reset_actor(model)
            loss = _fit_mean(model, vecnormalize.normalize_obs(x), np.concatenate(ys), iterations, lr, seed + r)
        ev = play(model, eval_venv, vecnormalize.normalize_obs, eval_episodes, True, seed=seed + 20_000)
        evals["timesteps"].append(steps)
        evals["results"].append([e["return"] for e in ev])
        evals["successes"].append([e["success"] for e in ev])
        (ns, nc), (es, ec) = _rates(eps), _rates(ev)
        rows.append({"round": r, "noisy_success": ns, "noisy_contact": nc, "hooked_kept": len(hooked),
                     "pairs": int(sum(len(x) for x in xs)), "loss": loss, "eval_success": es,
                     "eval_contact": ec, "steps": steps})
        bar.set_postfix(hooks=f"{ns:.2f}", eval=f"{es:.2f}/{ec:.2f}")
        bar.update()
        if deadline is not None and time.perf_counter() > deadline:
            break
    bar.close()
    record = {"rounds": rows, "lr": float(lr), "eval_episodes": int(eval_episodes), "steps": int(steps),
              "seconds": round(time.perf_counter() - start, 1)}
    return record, {k: np.array(v) for k, v in evals.items()}


def fit_gate(model, vecnormalize, venv, episodes: int, steps: tuple, contact: float, seed: int = 0,
             iterations: int = 4000):
    """The gate of the module docstring: ``(AbortGate, record)``. The deterministic policy
    plays ``episodes`` fresh draws; 60 % of them fit the classifier, 20 % choose its
    iterate (least loss) and the threshold (most hooks with at most ``contact`` touched),
    and the last 20 % are the record's held-out ``test`` rates with the gate (the episodes
    that end before the decision step count as they ended)."""
    import torch as th

    from yarn_env.policies.abort_gate import AbortGate
    start = time.perf_counter()
    eps = play(model, venv, vecnormalize.normalize_obs, episodes, True, keep=steps)
    S = np.array([e["success"] for e in eps])
    C = np.array([e["contact"] for e in eps])
    reached = np.array([len(e["obs"]) == len(steps) for e in eps])
    width = len(steps) * eps[0]["obs"].shape[1]
    X = np.array([e["obs"].reshape(-1) if r else np.zeros(width) for e, r in zip(eps, reached)])
    perm = np.random.default_rng(seed).permutation(len(eps))
    a, b = int(0.6 * len(eps)), int(0.8 * len(eps))
    tr, va, te = perm[:a], perm[a:b], perm[b:]
    tr = tr[reached[tr]]
    mean, std = X[tr].mean(axis=0), X[tr].std(axis=0) + 1e-9
    Z = th.as_tensor((X - mean) / std, dtype=th.float32)
    y = th.as_tensor(S, dtype=th.float32)
    th.manual_seed(seed)
    dims = (width, *GATE_HIDDEN, 1)
    mods = []
    for i in range(len(dims) - 1):
        mods.append(th.nn.Linear(dims[i], dims[i + 1]))
        if i < len(dims) - 2:
            mods.append(th.nn.Tanh())
    net = th.nn.Sequential(*mods)
    opt = th.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-2)
    bce = th.nn.functional.binary_cross_entropy_with_logits
    gen = th.Generator().manual_seed(seed)
    tr_t = th.as_tensor(tr)
    va_r = th.as_tensor(va[reached[va]])
    best = (math.inf, None, 0)
    for it in range(iterations):
        idx = tr_t[th.randint(0, len(tr_t), (min(256, len(tr_t)),), generator=gen)]
        loss = bce(net(Z[idx])[:, 0], y[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
        if it % 100 == 99 or it == iterations - 1:
            with th.no_grad():
                vl = float(bce(net(Z[va_r])[:, 0], y[va_r]))
            if vl < best[0]:
                best = (vl, {k: v.clone() for k, v in net.state_dict().items()}, it + 1)
    net.load_state_dict(best[1])
    linears = [m for m in net if isinstance(m, th.nn.Linear)]
    layers = tuple((m.weight.detach().double().numpy(), m.bias.detach().double().numpy()) for m in linears)

    def rates(idx, thr, p):
        go = ~reached[idx] | (p[idx] > thr)
        return float(np.mean(S[idx] & go)), float(np.mean(C[idx] & go)), float(np.mean(~go))
    gate = AbortGate(steps, 0.0, mean, std, layers)
    p = gate.probabilities(X)
    grid = np.linspace(0.0, 0.995, 200)
    held = [(t, *rates(va, t, p)[:2]) for t in grid]           # (threshold, hooked, touched)
    ok = [(hooked, -t) for t, hooked, touched in held if touched <= contact]
    thr = -max(ok)[1] if ok else float(grid[-1])               # most hooks; the lowest such threshold
    gate = AbortGate(steps, float(thr), mean, std, layers)
    ts, tc, tstop = rates(te, thr, p)
    record = {"file": "gate.npz", "steps": list(steps), "threshold": float(thr), "contact_target": float(contact),
              "episodes": int(episodes), "iterations": int(best[2]), "validation_loss": round(best[0], 4),
              "ungated": {"success": float(S.mean()), "contact": float(C.mean())},
              "test": {"episodes": int(len(te)), "success": ts, "contact": tc, "stopped": tstop},
              "seconds": round(time.perf_counter() - start, 1)}
    return gate, record


def run(model, vecnormalize, venv, eval_venv, settings: SelfImitation, out: Path, eval_episodes: int,
        seed: int, progress: bool, deadline: float | None) -> dict:
    """A whole self-imitation run of ``yarn-env train``: the rounds, ``out/evaluations.npz``
    (their evaluations, the curve's points), the gate (``out/gate.npz``) where
    ``settings.gate_episodes``. Returns the ``config.json`` entries ``{"sil": ..., "gate": ...}``."""
    record, evals = self_imitate(model, vecnormalize, venv, eval_venv, settings.rounds, settings.episodes,
                                 settings.noise, eval_episodes, settings.iterations, seed=seed,
                                 progress=progress, deadline=deadline)
    np.savez(Path(out) / "evaluations.npz", timesteps=evals["timesteps"], results=evals["results"],
             successes=evals["successes"], ep_lengths=np.zeros_like(evals["results"]))
    entries = {"sil": {"settings": settings.to_dict(), **record}, "gate": None}
    if settings.gate_episodes:
        gate, entries["gate"] = fit_gate(model, vecnormalize, venv, settings.gate_episodes, settings.gate_steps,
                                         settings.gate_contact, seed)
        gate.save(out)
    return entries
