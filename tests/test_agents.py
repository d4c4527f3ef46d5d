"""Agents: a tiny training run end to end, the planner, the evaluation loop."""
import numpy as np
import pytest

from agents.evaluate import evaluate, load_agent, make_env
from agents.planner import PlannerAgent, PlannerSettings, params_to_phases, schedule_params, score_schedule
from yarn_env.randomize import draw_scene, parse_ranges
from yarn_env.scene import load_scene

# smooth velocity changes make the physics cheap; these tests do not need Table 3 fidelity
FAST = ("gripper.ramp=0.01",)


def test_randomized_scene_is_seeded_and_varies():
    env = make_env("scenes/piecing_random.toml")
    env.reset(seed=3)
    a = env.unwrapped.scene
    env.reset(seed=3)
    b = env.unwrapped.scene
    env.reset(seed=4)
    c = env.unwrapped.scene
    assert a.raw["hook"]["position"] == b.raw["hook"]["position"]
    assert a.yarn == b.yarn
    assert a.raw["hook"]["position"] != c.raw["hook"]["position"]
    lo = np.array([0.1549, -0.0609, 0.1146])
    hi = np.array([0.1709, -0.0449, 0.1306])
    assert np.all(lo <= a.raw["hook"]["position"]) and np.all(a.raw["hook"]["position"] <= hi)
    assert 1.8e8 <= a.yarn.E_L <= 3.0e8


def test_random_table_errors_name_the_field():
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError, match="random.model.elements"):
        parse_ranges({"model.elements": {"low": 4, "high": 8}})
    with pytest.raises(SceneError, match="low <= high"):
        parse_ranges({"yarn.E_L": {"low": 3e8, "high": 1e8}})


def test_tiny_training_run_saves_reloads_and_evaluates(tmp_path):
    from agents.train import train
    train("scenes/paper_piecing.toml", "ppo", 64, tmp_path / "run", n_envs=1, seed=0, eval_freq=64,
          eval_episodes=1, subproc=False, overrides=FAST, n_steps=32)
    for name in ("model.zip", "vecnormalize.pkl", "evaluations.npz", "curve.csv", "curve.png"):
        assert (tmp_path / "run" / name).is_file(), name
    env = make_env("scenes/paper_piecing.toml", overrides=FAST)
    agent = load_agent(str(tmp_path / "run"), env=env)
    res = evaluate(agent, env, episodes=1, progress=False)
    assert res.episodes == 1 and 0.0 <= res.success_rate <= 1.0
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)
    assert env.action_space.contains(np.asarray(action, dtype=np.float32))


def test_table3_agent_through_the_shared_loop():
    env = make_env("scenes/paper_piecing.toml")
    res = evaluate(load_agent("table3", env=env), env, episodes=1, progress=False)
    assert res.success_rate == 1.0 and res.contact_rate == 0.0
    assert res.mean_min_clearance_m > 1e-3


def test_planner_improves_on_its_start():
    """Seed 0 of piecing_random: Table 3 touches the eye; the planner finds a better schedule."""
    env = make_env("scenes/piecing_random.toml")
    env.reset(seed=0)
    from yarn_env.env import YarnPiecingEnv
    sim = YarnPiecingEnv(scene=env.unwrapped.scene)
    start = score_schedule(sim, params_to_phases(schedule_params("table3"), 0.01, 5.0))[0]
    planner = PlannerAgent(PlannerSettings(population=6, elites=2, iterations=2, seed=0))
    planner.plan(env)
    assert planner.best_score > start
