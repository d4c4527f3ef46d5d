"""The NumPy policy of :mod:`yarn_env.policies.policy` against stable-baselines3's own
``predict(normalized obs, deterministic=True)``, the exporter, the shipped-agent lookup."""
from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch  # noqa: E402
from stable_baselines3 import PPO, SAC  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

from agents.export import export_run, policy_arrays  # noqa: E402
from yarn_env.errors import YarnEnvError  # noqa: E402
from yarn_env.policies.policy import NumpyPolicy, PolicyAgent, load_policy, shipped_dir  # noqa: E402

OBS_DIM = 7


class _Box(gym.Env):
    """Spaces only: the models are created, never trained."""

    def __init__(self, low=-1.0, high=1.0):
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (OBS_DIM,), np.float32)
        self.action_space = gym.spaces.Box(np.float32(low), np.float32(high), (3,), np.float32)

    def reset(self, *, seed=None, options=None):
        return np.zeros(OBS_DIM, np.float32), {}

    def step(self, action):
        return np.zeros(OBS_DIM, np.float32), 0.0, True, False, {}


def _model(algo, **policy_kwargs):
    """A fresh tiny model with weights drawn wide (so that actions reach the bounds) and a
    VecNormalize with set statistics."""
    low, high = (-1.0, 1.0) if algo is PPO else (-0.5, 2.0)   # SAC: a bound the rescale must hit
    venv = VecNormalize(DummyVecEnv([lambda: _Box(low, high)]), clip_obs=3.0)
    kwargs = dict(learning_starts=0, buffer_size=10) if algo is SAC else dict(n_steps=8, batch_size=8)
    model = algo("MlpPolicy", venv, policy_kwargs=dict(net_arch=[16, 8], **policy_kwargs), seed=0,
                 device="cpu", **kwargs)
    gen = torch.Generator().manual_seed(1)
    with torch.no_grad():
        for p in model.policy.parameters():
            p.copy_(torch.randn(p.shape, generator=gen) * 0.8)
    rng = np.random.default_rng(2)
    venv.obs_rms.mean = rng.normal(0, 1, OBS_DIM)
    venv.obs_rms.var = rng.uniform(0.1, 4.0, OBS_DIM)
    venv.training = False
    return model, venv


@pytest.mark.parametrize("algo, policy_kwargs", [(PPO, {}), (PPO, {"activation_fn": torch.nn.ReLU}),
                                                 (SAC, {})])
def test_numpy_policy_equals_sb3_predict(algo, policy_kwargs):
    model, venv = _model(algo, **policy_kwargs)
    policy = NumpyPolicy(policy_arrays(model, venv))
    obs = np.random.default_rng(3).normal(0, 4, (200, OBS_DIM)).astype(np.float32)  # some clipped
    want, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    got, _ = policy.predict(obs)
    assert got.dtype == np.float32 and got.shape == (200, 3)
    np.testing.assert_allclose(got, want, atol=1e-5)
    single, _ = policy.predict(obs[5])
    np.testing.assert_allclose(single, want[5], atol=1e-5)
    low, high = model.action_space.low, model.action_space.high
    hits = np.isclose(want, low, atol=1e-6) | np.isclose(want, high, atol=1e-6)
    assert hits.mean() > 0.05   # the clipping (PPO) or the tanh's saturation (SAC) is exercised
    assert ((want > low + 1e-3) & (want < high - 1e-3)).mean() > 0.05


def test_export_writes_a_folder_that_load_policy_reads(tmp_path):
    model, venv = _model(PPO)
    run = tmp_path / "run"
    run.mkdir()
    model.save(run / "model.zip")
    venv.save(str(run / "vecnormalize.pkl"))
    (run / "config.json").write_text(json.dumps({"algo": "ppo", "residual": None}))
    path = export_run(run, tmp_path / "out")
    assert path.name == "policy.npz" and path.stat().st_size < 20_000
    policy = load_policy(tmp_path / "out")
    assert policy.config["algo"] == "ppo" and policy.obs_dim == OBS_DIM
    obs = np.random.default_rng(4).normal(0, 2, (50, OBS_DIM)).astype(np.float32)
    want, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_allclose(policy.predict(obs)[0], want, atol=1e-5)
    with pytest.raises(FileExistsError, match="--force"):
        export_run(run, tmp_path / "out")


def test_residual_policy_agent_adds_the_schedule():
    """clip(base(k) + scale * a, -1, 1), base the Table 3 action of step k (Johannink et al.)."""
    model, venv = _model(PPO)
    policy = NumpyPolicy(policy_arrays(model, venv), {"residual": {"schedule": "table3", "scale": 0.3}})
    agent = PolicyAgent(policy, 0.01, 5.0)
    obs = np.random.default_rng(5).normal(0, 1, OBS_DIM).astype(np.float32)
    a = policy.predict(obs)[0].astype(np.float64)
    first = agent.predict(obs)[0]
    np.testing.assert_allclose(first, np.clip(np.array([0.0, 0.3, 0.3]) + 0.3 * a, -1, 1), atol=1e-6)
    for _ in range(8):
        late = agent.predict(obs)[0]              # step 8: phase 2 of Table 3, (0, -4, 1) m/s
    np.testing.assert_allclose(late, np.clip(np.array([0.0, -0.8, 0.2]) + 0.3 * a, -1, 1), atol=1e-6)
    again = agent.predict(obs, episode_start=True)[0]
    np.testing.assert_allclose(again, first)


@pytest.mark.skipif((shipped_dir() / "policy.npz").is_file(), reason="a trained agent is shipped")
def test_no_shipped_agent_is_a_clear_error(capsys):
    from agents.evaluate import main as evaluate_main
    from yarn_env.tools.cli import main
    with pytest.raises(YarnEnvError, match="no shipped trained agent in this installation"):
        load_policy("trained")
    assert main(["replay", "paper_piecing", "--agent", "trained"]) == 2
    assert "no shipped trained agent in this installation" in capsys.readouterr().err
    assert evaluate_main(["--agent", "trained", "--episodes", "1"]) == 2
    assert "no shipped trained agent in this installation" in capsys.readouterr().err
