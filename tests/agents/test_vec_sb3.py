"""agents.vec: stable-baselines3's VecEnv over the native vector env, against
DummyVecEnv of N gymnasium.make envs (bit for bit), its checks, and a short PPO run."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.utils import check_for_correct_spaces  # noqa: E402
from stable_baselines3.common.vec_env import (DummyVecEnv, VecCheckNan, VecMonitor,  # noqa: E402
                                              VecNormalize)

import yarn_env  # noqa: F401,E402
from agents.residual import ResidualWrapper  # noqa: E402
from agents.vec import PiecingVecEnv, ResidualVecEnv, piecing_vec_env  # noqa: E402

from tests.piecing.test_vector_env import ENV_ID, SHORT, _same  # noqa: E402


def _dummy(n, seed, residual=None, **kwargs):
    def make():
        env = gym.make(ENV_ID, **kwargs)
        return env if residual is None else ResidualWrapper(env, residual, 0.3)
    venv = DummyVecEnv([make for _ in range(n)])
    venv.seed(seed)
    return venv


@pytest.mark.parametrize("scene, residual", [("piecing_random", None), ("paper_piecing", "table3")])
def test_same_seeds_give_bit_for_bit_dummy_vec_env(scene, residual):
    ours = piecing_vec_env(scene, 3, seed=4, residual=residual, **SHORT)
    theirs = _dummy(3, 4, residual, scene=scene, **SHORT)
    assert isinstance(ours, ResidualVecEnv if residual else PiecingVecEnv)
    _same(ours.reset(), theirs.reset(), "reset")
    _same(ours.reset_infos, theirs.reset_infos, "reset_infos")
    rng = np.random.default_rng(1)
    dones = terminal = 0
    for k in range(7):
        actions = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        ours.step_async(actions)
        theirs.step_async(actions)
        mine, ref = ours.step_wait(), theirs.step_wait()
        _same(mine[:3], ref[:3], f"step {k}")
        assert len(mine[3]) == 3
        for i, (a, b) in enumerate(zip(mine[3], ref[3])):
            _same(dict(sorted(a.items())), dict(sorted(b.items())), f"step {k} info {i}")
        _same(ours.reset_infos, theirs.reset_infos, f"step {k} reset_infos")
        dones += int(mine[2].sum())
        terminal += sum("terminal_observation" in info for info in mine[3])
    assert dones >= 6 and terminal == dones  # terminal observations and resets compared


def test_the_checks_of_stable_baselines3():
    venv = piecing_vec_env("piecing_random", 2, seed=0, **SHORT)
    single = venv.envs[0]
    check_for_correct_spaces(venv, single.observation_space, single.action_space)
    checked = VecCheckNan(venv, raise_exception=True)  # raises on a NaN or inf anywhere
    obs = checked.reset()
    assert obs.shape == (2, 27) and obs.dtype == np.float32 and venv.observation_space.contains(obs[0])
    for _ in range(4):
        obs, rewards, dones, infos = checked.step(np.stack([venv.action_space.sample()] * 2))
        assert obs.dtype == np.float32 and rewards.dtype == np.float32 and dones.dtype == np.bool_
        assert all(venv.observation_space.contains(o) for o in obs) and len(infos) == 2
    assert venv.get_attr("control_dt") == [0.01, 0.01] and venv.get_attr("v_max", indices=1) == [5.0]
    venv.set_attr("v_max", 4.0, indices=[0])
    assert venv.get_attr("v_max") == [4.0, 5.0]
    assert [p.shape for p in venv.env_method("_observation")] == [(27,), (27,)]
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False]
    assert venv.seed(9) == [9, 10]
    venv.close()


def test_ppo_learns_a_few_hundred_steps_on_it():
    venv = VecNormalize(VecMonitor(piecing_vec_env("piecing_random", 2, seed=0, **SHORT)))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
    assert len(model.ep_info_buffer) >= 256 // 3 - 2  # three-step episodes, VecMonitor's records
    assert venv.obs_rms.count > 256  # the normalization saw every observation


# ----------------------------------------------------------------------------
# seeds
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("seed", [-1, 1.5, "3"])
def test_the_sb3_adapter_refuses_a_bad_seed_when_given(seed):
    from agents.vec import piecing_vec_env
    venv = piecing_vec_env("paper_piecing", n_envs=1)
    with pytest.raises(ValueError, match=r"seed = .*: expected None or an integer >= 0"):
        venv.seed(seed)
    assert venv.seed(3) == [3]
    venv.close()
