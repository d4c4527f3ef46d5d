"""Export a training run's policy for :mod:`yarn_env.policies.policy` (NumPy, no torch).

    python -m agents.export RUN_DIR --out DIR [--force]

Reads ``RUN_DIR`` (``model.zip`` or ``best_model.zip``, ``vecnormalize.pkl``,
``config.json``: :func:`agents.runs.load_trained`) and writes ``DIR/policy.npz`` (the
layout in :mod:`yarn_env.policies.policy`) and ``DIR/config.json``. ``--out
yarn_env/policies/trained`` makes it the agent that ``--agent trained`` names.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from yarn_env.policies.policy import ACTIVATIONS, CONFIG_FILE, POLICY_FILE

#: torch module class name -> yarn_env.policies.policy activation name
_ACTIVATION_NAMES = {"Tanh": "tanh", "ReLU": "relu", "ELU": "elu", "LeakyReLU": "leaky_relu",
                     "SiLU": "silu", "Identity": "identity"}


def _dense_layers(modules) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """``(W, b, activation)`` of a sequence of ``Linear`` modules each followed by at most
    one activation module."""
    import torch.nn as nn
    layers = []
    for m in modules:
        if isinstance(m, nn.Linear):
            layers.append([m.weight.detach().cpu().numpy().astype(np.float32),
                           m.bias.detach().cpu().numpy().astype(np.float32), "identity"])
        elif type(m).__name__ in _ACTIVATION_NAMES and layers and layers[-1][2] == "identity":
            if isinstance(m, nn.LeakyReLU) and m.negative_slope != 0.01:
                raise ValueError(f"LeakyReLU slope {m.negative_slope}: only 0.01 is exported")
            layers[-1][2] = _ACTIVATION_NAMES[type(m).__name__]
        elif not isinstance(m, (nn.Identity, nn.Flatten)):
            raise ValueError(f"cannot export a {type(m).__name__} layer (dense layers and "
                             f"{sorted(_ACTIVATION_NAMES)} only)")
    return [tuple(layer) for layer in layers]


def policy_arrays(model, vecnormalize=None) -> dict:
    """The arrays of ``policy.npz`` for an SB3 PPO or SAC ``model`` with an MLP policy (and
    its ``VecNormalize``)."""
    from stable_baselines3 import PPO, SAC
    from torch import nn

    policy = model.policy
    if getattr(policy, "use_sde", False):
        raise ValueError("a policy with gSDE exploration (use_sde) is not exported")
    if isinstance(model, PPO):
        extractor = policy.pi_features_extractor if hasattr(policy, "pi_features_extractor") \
            else policy.features_extractor
        if not isinstance(extractor, nn.Module) or type(extractor).__name__ != "FlattenExtractor":
            raise ValueError(f"features extractor {type(extractor).__name__}: only FlattenExtractor")
        layers = _dense_layers(list(policy.mlp_extractor.policy_net) + [policy.action_net])
        squash = bool(policy.squash_output)
    elif isinstance(model, SAC):
        actor = policy.actor
        if type(actor.features_extractor).__name__ != "FlattenExtractor":
            raise ValueError(f"features extractor {type(actor.features_extractor).__name__}: "
                             "only FlattenExtractor")
        layers = _dense_layers(list(actor.latent_pi) + [actor.mu])
        squash = True
    else:
        raise ValueError(f"a {type(model).__name__} model: expected PPO or SAC")
    assert all(a in ACTIVATIONS for _, _, a in layers)
    space = model.action_space
    out = {"format": np.array(1), "n_layers": np.array(len(layers)),
           "activations": np.array([a for _, _, a in layers]), "squash": np.array(squash),
           "action_low": space.low.astype(np.float32), "action_high": space.high.astype(np.float32),
           "normalize": np.array(vecnormalize is not None and bool(vecnormalize.norm_obs))}
    for i, (w, b, _) in enumerate(layers):
        out[f"W{i}"], out[f"b{i}"] = w, b
    if out["normalize"]:
        out.update(obs_mean=np.asarray(vecnormalize.obs_rms.mean, dtype=np.float64),
                   obs_var=np.asarray(vecnormalize.obs_rms.var, dtype=np.float64),
                   obs_epsilon=np.array(float(vecnormalize.epsilon)),
                   obs_clip=np.array(float(vecnormalize.clip_obs)))
    return out


def export_run(run_dir, out, force: bool = False) -> Path:
    """Write ``out/policy.npz`` and ``out/config.json`` of the training folder ``run_dir``
    (and its ``gate.npz``, :mod:`yarn_env.policies.abort_gate`, where its config names one)."""
    from yarn_env.policies.abort_gate import load_gate

    from .runs import load_trained
    out = Path(out)
    if (out / POLICY_FILE).exists() and not force:
        raise FileExistsError(f"{out / POLICY_FILE} exists: pass --force to overwrite it")
    agent = load_trained(Path(run_dir))
    arrays = policy_arrays(agent.model, agent.vecnormalize)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / POLICY_FILE, **arrays)
    gate = load_gate(run_dir, agent.config)
    if gate is not None:
        gate.save(out)
    (out / CONFIG_FILE).write_text(json.dumps(agent.config or {}, indent=2) + "\n")
    return out / POLICY_FILE


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.export", description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="a folder written by agents.train (model.zip, vecnormalize.pkl, config.json)")
    ap.add_argument("--out", required=True, help="folder for policy.npz and config.json "
                    "(yarn_env/policies/trained: the shipped agent)")
    ap.add_argument("--force", action="store_true", help="overwrite an existing policy.npz")
    args = ap.parse_args(argv)
    try:
        path = export_run(args.run, args.out, args.force)
    except (OSError, ValueError) as exc:
        print(f"export: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({path.stat().st_size / 1024:.1f} KiB) and {path.parent / CONFIG_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
