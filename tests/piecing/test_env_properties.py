"""Property tests of the environment (hypothesis): for random seeds and random
action sequences the observations stay in the observation space, the rewards are
finite and equal the sum of their terms, and every episode ends (terminated or
truncated) by the time limit. Short episodes (50 ms, 5 control steps) keep them cheap."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from yarn_env.piecing.env import YarnPiecingEnv  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCENES = {"piecing": ROOT / "scenes" / "paper_piecing.toml",
          "random": ROOT / "scenes" / "piecing_random.toml"}
T_MAX = 0.05
_ENVS: dict = {}


def env_for(name: str, **options) -> YarnPiecingEnv:
    """One environment per scene and option set for the whole module (building one
    costs more than an episode)."""
    key = (name, tuple(sorted(options.items())))
    if key not in _ENVS:
        _ENVS[key] = YarnPiecingEnv(scene=SCENES[name], max_episode_time=T_MAX, **options)
    return _ENVS[key]


#: actions beyond the box on purpose (clipped by the env), and +-inf components
component = st.one_of(st.floats(-1.5, 1.5, allow_nan=False), st.sampled_from([-math.inf, math.inf]))
action = st.tuples(component, component, component)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), actions=st.lists(action, min_size=1, max_size=8),
       scene=st.sampled_from(sorted(SCENES)), observe=st.booleans())
def test_random_episodes_keep_the_env_contract(seed, actions, scene, observe):
    env = env_for(scene, observe_velocities=observe, observe_hook=observe, observe_time=observe)
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    limit = math.ceil(T_MAX / env.control_dt - 1e-9)   # control steps to the time limit
    steps, done = 0, False
    while not done:
        a = np.asarray(actions[steps % len(actions)], dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(a)
        steps += 1
        done = terminated or truncated
        assert env.observation_space.contains(obs), (obs, env.observation_space)
        assert math.isfinite(reward)
        assert reward == sum(info["reward_terms"].values())
        assert all(math.isfinite(v) for v in info["reward_terms"].values())
        assert steps <= limit, f"episode still running after {steps} steps (limit {limit})"
    assert info["t"] <= T_MAX + 1e-9
    assert info["reason"]
    if not terminated:
        assert info["reason"] == "time_limit" or info["reason"].startswith(("blow_up", "model_invalid"))
