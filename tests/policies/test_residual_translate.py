"""A residual on Table 3 translated to the drawn scene (``--residual-translate``): the zero
policy plays the schedule policy's zero action exactly, and the NumPy ``PolicyAgent`` plays
what the training wrappers send."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from agents.episodes import evaluate, load_agent, make_env  # noqa: E402
from agents.residual import ResidualWrapper, find_residual, scene_action  # noqa: E402
from yarn_env.errors import SceneError  # noqa: E402
from yarn_env.policies.residual_base import ResidualBase  # noqa: E402
from yarn_env.policies.schedule_action import ScheduleAction  # noqa: E402
from yarn_env.policies.schedules import SCHEDULES  # noqa: E402
from yarn_env.policies.policy import NumpyPolicy, PolicyAgent  # noqa: E402

from tests.recording import Recorder, ZeroPolicy  # noqa: E402

SCENE = "scenes/piecing_random.toml"
OPTS = {"observe_hook": True, "observe_time": True}
OBS_DIM = 3 * 9 + 7  # 9 node positions, the eye centre and normal, the time


@pytest.fixture(scope="module")
def translate() -> ScheduleAction:
    return scene_action(SCENE, (), OPTS, "table3")


def _linear_policy(config: dict, seed: int = 0) -> NumpyPolicy:
    """A one-layer tanh policy with random weights (actions spread over [-1, 1])."""
    rng = np.random.default_rng(seed)
    arrays = {"format": np.array(1), "n_layers": np.array(1), "activations": np.array(["tanh"]),
              "W0": rng.normal(0, 3.0, (3, OBS_DIM)).astype(np.float32),
              "b0": rng.normal(0, 0.3, 3).astype(np.float32), "squash": np.array(False),
              "action_low": -np.ones(3, np.float32), "action_high": np.ones(3, np.float32),
              "normalize": np.array(False)}
    return NumpyPolicy(arrays, config)


def test_zero_policy_plays_the_translated_schedule_exactly(translate):
    """The base is Table 3 with ``(e - s) / 0.08 s`` added to phase 0's velocity (e, s: the
    drawn eye's and yarn start's offsets from the scene as written), bit for bit the schedule
    policy's zero action."""
    inner = Recorder(make_env(SCENE, **OPTS))
    env = ResidualWrapper(inner, "table3", 0.2, translate)
    for seed in (0, 7):
        inner.actions.clear()
        res = evaluate(ZeroPolicy(), env, episodes=1, seed=seed, progress=False)
        u = env.unwrapped
        obs0, _ = make_env(SCENE, **OPTS).reset(seed=seed)
        want = translate.agent(np.zeros(12), obs0, u.control_dt, u.v_max)
        assert len(inner.actions) == res.per_episode[0]["steps"]
        for k, a in enumerate(inner.actions):
            assert a.tobytes() == want.action_at(k).astype(np.float64).tobytes(), k
        # the closed form of the translation (module yarn_env.policies.schedule_action)
        e = np.asarray(u.scene.raw["hook"]["position"]) - np.asarray(translate.eye_ref)
        s = np.asarray(u.scene.yarn.start)
        v0 = np.asarray(SCHEDULES["table3"][0][0]) + (e - s) / 0.08
        np.testing.assert_allclose(inner.actions[0], v0 / u.v_max, rtol=1e-6, atol=1e-7)
        assert np.linalg.norm(e - s) > 1e-3  # the draw moved the eye off the yarn's start
        # after phase 0 the base is Table 3's as written
        np.testing.assert_allclose(inner.actions[8], np.asarray(SCHEDULES["table3"][1][0]) / u.v_max,
                                   rtol=1e-6)


def test_policy_agent_sends_what_the_training_wrappers_send(translate):
    """PolicyAgent (the shipped NumPy path) == ResidualWrapper == ResidualVecEnv (training),
    action for action, over several episodes of two envs with autoresets."""
    from agents.vec import piecing_vec_env
    config = {"residual": ResidualBase("table3", 0.2, translate).to_config()}
    policy = _linear_policy(config)
    venv = piecing_vec_env(SCENE, 2, seed=3, residual="table3", residual_scale=0.2,
                           residual_translate=translate, **OPTS)
    singles = [ResidualWrapper(make_env(SCENE, **OPTS), "table3", 0.2, translate) for _ in range(2)]
    agents = [PolicyAgent(policy, 0.01, 5.0) for _ in range(2)]
    obs = venv.reset()
    single_obs = [env.reset(seed=3 + i)[0] for i, env in enumerate(singles)]
    episodes = [1, 1]
    compared = 0
    for _ in range(60):
        actions = np.stack([policy.predict(o)[0] for o in obs])
        obs, _, dones, infos = venv.step(actions)
        for i in range(2):
            sent = agents[i].predict(single_obs[i])[0]
            single_obs[i], _, te, tr, info = singles[i].step(policy.predict(single_obs[i])[0])
            assert infos[i]["env_action"].tobytes() == info["env_action"].tobytes()
            np.testing.assert_allclose(sent, info["env_action"], rtol=0, atol=1e-7)  # float32
            compared += 1
            assert bool(dones[i]) == (te or tr)
            if te or tr:
                single_obs[i] = singles[i].reset()[0]
                agents[i].reset()
                episodes[i] += 1
            np.testing.assert_array_equal(single_obs[i], obs[i])
    assert compared == 120 and min(episodes) >= 2  # the autoreset re-translated the base


def test_tiny_translated_training_records_and_rebuilds_its_base(tmp_path, translate):
    from agents import train as train_cli
    run = tmp_path / "t"
    flags = ["--scene", SCENE, "--steps", "64", "--n-envs", "2", "--n-steps", "32", "--eval-freq", "64",
             "--eval-episodes", "1", "--residual", "table3", "--residual-scale", "0.2",
             "--residual-translate", "--observe-hook", "--observe-time", "--out", str(run)]
    assert train_cli.main(flags) == 0
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["residual"] == {"schedule": "table3", "scale": 0.2, "translate": translate.to_dict()}
    assert cfg["torch_threads"] == 1
    env = make_env(agent=str(run))
    wrapper = find_residual(env)
    assert wrapper.translate == translate and wrapper.config == cfg["residual"]
    load_agent(str(run), env=env)  # the environment matches
    plain = ResidualWrapper(make_env(SCENE, **OPTS), "table3", 0.2)
    with pytest.raises(ValueError, match="trained as a residual.*translate.*make_env"):
        load_agent(str(run), env=plain)


def test_residual_base_errors_name_the_field(translate):
    with pytest.raises(SceneError, match="residual.scale"):
        ResidualBase("table3", 0.0)
    with pytest.raises(SceneError, match="residual.schedule"):
        ResidualBase("tabel3", 0.2)
    with pytest.raises(SceneError, match="residual.translate"):
        ResidualBase("table3_late", 0.2, translate)  # translated about another start
    with pytest.raises(SceneError, match="residual.frobnicate"):
        ResidualBase.from_config({"schedule": "table3", "scale": 0.2, "frobnicate": 1})
    assert ResidualBase.from_config({"schedule": "table3", "scale": 0.3}) == ResidualBase("table3", 0.3)
    assert ResidualBase.from_config(ResidualBase("table3", 0.2, translate).to_config()).translate == translate
