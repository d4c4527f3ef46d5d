"""Agents: a tiny training run end to end, the planner, the evaluation loop."""
import numpy as np
import pytest

from agents.evaluate import evaluate, load_agent, make_env
from agents.residual import ResidualWrapper, check_residual, find_residual
from agents.planner import PlannerAgent, PlannerSettings
from yarn_env.piecing.randomize import draw_scene, parse_ranges
from yarn_env.scene import load_scene
from tests.recording import Recorder, ZeroPolicy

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
    lo = np.array([0.2765, 0.0091, 0.079])      # the scene's [random] hook.position range
    hi = np.array([0.2925, 0.0251, 0.095])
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
    cfg = agent.config
    assert cfg["algo"] == "ppo" and cfg["residual"] is None and cfg["complete"] is True
    assert cfg["env_kwargs"] == {"observe_hook": False, "observe_time": False, "overrides": list(FAST)}
    # an older folder without config.json: a plain policy on the default environment
    (tmp_path / "run" / "config.json").unlink()
    old = load_agent(str(tmp_path / "run"), env=env)
    assert old.config is None
    plain = make_env("scenes/paper_piecing.toml", agent=str(tmp_path / "run"))
    assert plain.observation_space.shape == env.observation_space.shape
    assert find_residual(plain) is None


def test_table3_agent_through_the_shared_loop():
    env = make_env("scenes/paper_piecing.toml")
    res = evaluate(load_agent("table3", env=env), env, episodes=1, progress=False)
    assert res.success_rate == 1.0 and res.contact_rate == 0.0
    assert res.mean_min_clearance_m > 1e-3


def test_planner_improves_on_its_start():
    """Seed 0 of piecing_random: Table 3 misses the eye by 27 mm; the planner comes closer."""
    env = make_env("scenes/piecing_random.toml")
    env.reset(seed=0)
    from yarn_env.policies.schedules import SCHEDULES
    from yarn_env.policies.planning import Scorer
    start = Scorer(env.unwrapped.scene).score(SCHEDULES["table3"])
    planner = PlannerAgent(PlannerSettings(population=6, elites=2, iterations=2, seed=0))
    phases = planner.plan(env)
    assert planner.best_score > start
    # each population played at once in a vector env of 3: the same plan
    batched = PlannerAgent(planner.settings, batch=3)
    assert batched.plan(env) == phases and batched.best_score == planner.best_score


def test_gradient_planner_agent_plans_the_drawn_scene():
    """``--agent planner_gradient``: the gradient search on the drawn scene of seed 0, where
    Table 3 misses; its plan scores above Table 3's, and a wrong method is refused."""
    env = make_env("scenes/piecing_random.toml")
    env.reset(seed=0)
    from yarn_env.policies.schedules import SCHEDULES
    from yarn_env.policies.planning import Scorer
    start = Scorer(env.unwrapped.scene).score(SCHEDULES["table3"])
    planner = load_agent("planner_gradient", env=env)
    assert planner.method == "gradient"
    planner = PlannerAgent(PlannerSettings(gradient_steps=3), method="gradient")
    planner.plan(env)
    assert planner.best_score > start and 2 <= planner.evaluations <= 4
    with pytest.raises(ValueError, match="method"):
        PlannerAgent(method="adam")


# --------------------------------------------------------------------------
# residual RL on a schedule
# --------------------------------------------------------------------------

def test_residual_wrapper_with_a_zero_policy_plays_table3_exactly():
    table3 = Recorder(make_env("scenes/paper_piecing.toml"))
    ref = evaluate(load_agent("table3", env=table3), table3, episodes=1, progress=False)
    inner = Recorder(make_env("scenes/paper_piecing.toml"))
    wrapped = ResidualWrapper(inner, "table3", 0.3)
    assert find_residual(wrapped) is wrapped
    res = evaluate(ZeroPolicy(), wrapped, episodes=1, progress=False)
    assert ref.success_rate == 1.0 and len(table3.actions) == 18
    assert len(inner.actions) == len(table3.actions)
    for a, b in zip(inner.actions, table3.actions):
        assert a.tobytes() == b.tobytes()  # bit for bit
    assert res.per_episode == ref.per_episode
    # a second episode starts the schedule again
    wrapped.reset(seed=1)
    np.testing.assert_array_equal(wrapped.base_action(), load_agent("table3").action_at(0))


def test_residual_wrapper_adds_scales_and_clips():
    env = ResidualWrapper(make_env("scenes/paper_piecing.toml", overrides=FAST), "table3", 0.3)
    env.reset(seed=0)
    base = np.array([0.0, 0.3, 0.3])  # (0, 1.5, 1.5) m/s / 5 m/s
    close = dict(rtol=1e-6, atol=1e-7)  # the schedule's actions are float32
    np.testing.assert_allclose(env.residual_to_env([1.0, 1.0, -1.0]), base + 0.3 * np.array([1, 1, -1]),
                               **close)
    np.testing.assert_allclose(env.residual_to_env([np.inf, -5.0, 0.5]), base + 0.3 * np.array([1, -1, 0.5]),
                               **close)
    _, _, _, _, info = env.step(np.array([0.5, 0.0, 0.0], np.float32))
    np.testing.assert_allclose(info["env_action"], base + [0.15, 0, 0], **close)
    np.testing.assert_allclose(info["base_action"], base, **close)
    assert env.steps == 1
    big = ResidualWrapper(make_env("scenes/paper_piecing.toml", overrides=FAST), "table3", 2.0)
    big.reset(seed=0)
    np.testing.assert_array_equal(big.residual_to_env([1.0, 1.0, 1.0]), [1.0, 1.0, 1.0])  # clipped
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="--residual 'tabel3'.*did you mean 'table3'"):
        check_residual("tabel3", 0.3)
    with pytest.raises(ValueError, match=r"--residual-scale 0: expected a finite number in \(0, 2\]"):
        ResidualWrapper(env.env, "table3", 0)


TINY = ["--scene", "scenes/paper_piecing.toml", "--algo", "ppo", "--steps", "64", "--n-envs", "1",
        "--eval-freq", "64", "--eval-episodes", "1", "--n-steps", "32", "--set", FAST[0]]
RESIDUAL = ["--residual", "table3", "--residual-scale", "0.3", "--observe-hook", "--observe-time"]


def test_tiny_residual_training_records_its_config_and_evaluates(tmp_path, capsys):
    import json

    from agents import evaluate as evaluate_cli
    from agents import train as train_cli
    run = tmp_path / "res"
    assert train_cli.main(TINY + RESIDUAL + ["--out", str(run)]) == 0
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["algo"] == "ppo" and cfg["residual"] == {"schedule": "table3", "scale": 0.3}
    assert cfg["env_kwargs"] == {"observe_hook": True, "observe_time": True, "overrides": list(FAST)}
    assert cfg["scene"] == "scenes/paper_piecing.toml" and cfg["steps"] == 64 and cfg["complete"]
    assert cfg["total_timesteps"] >= 64 and cfg["wall_time_s"] > 0 and cfg["n_steps"] == 32
    assert cfg["policy_kwargs"]["log_std_init"] == -1.0
    # the evaluation rebuilds the training environment: options, overrides and the residual
    env = make_env(agent=str(run))
    wrapper = find_residual(env)
    assert (wrapper.schedule, wrapper.scale) == ("table3", 0.3)
    assert env.observation_space.shape == (3 * 9 + 7,) and env.unwrapped.ramp == 0.01
    agent = load_agent(str(run), env=env)
    log_std = agent.model.policy.log_std.detach().numpy()
    assert np.all(np.abs(log_std + 1.0) < 0.1)  # started near the base: small action noise
    with pytest.raises(ValueError, match="ResidualWrapper.*make_env"):
        load_agent(str(run), env=make_env("scenes/paper_piecing.toml", overrides=FAST, observe_hook=True,
                                          observe_time=True))
    with pytest.raises(ValueError, match=r"observes \(34,\) values but the environment gives \(27,\)"):
        load_agent(str(run), env=make_env("scenes/paper_piecing.toml", residual="table3"))
    capsys.readouterr()
    assert evaluate_cli.main(["--agent", str(run), "--episodes", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["episodes"] == 1 and res["scene"] == "paper_piecing"
    # resuming with other options is refused before anything is trained
    assert train_cli.main(TINY + ["--out", str(tmp_path / "more"), "--resume", str(run)]) == 2
    assert "pass the same --residual" in capsys.readouterr().err
    assert not (tmp_path / "more").exists()


def test_time_budget_stops_training_early_and_saves(tmp_path):
    """--max-minutes: training ends at the first step past the budget; the model is saved
    and config.json records how far it got."""
    import json

    from agents import train as train_cli
    run = tmp_path / "budget"
    flags = [("100000" if f == "64" and TINY[i - 1] == "--steps" else f) for i, f in enumerate(TINY)]
    assert train_cli.main(flags + ["--out", str(run), "--max-minutes", "1e-4"]) == 0
    cfg = json.loads((run / "config.json").read_text())
    assert (run / "model.zip").is_file() and cfg["complete"] and cfg["max_minutes"] == 1e-4
    assert 0 < cfg["total_timesteps"] < 100000


@pytest.mark.parametrize("flags, message", [
    (["--residual", "tabel3"], "--residual 'tabel3': expected a schedule name, one of ['table3', "
                               "'table3_late', 'table3_pullback']; did you mean 'table3'?"),
    (["--residual", "table3", "--residual-scale", "0"],
     "--residual-scale 0.0: expected a finite number in (0, 2]"),
    (["--residual", "table3", "--residual-scale", "nan"], "--residual-scale nan: expected a finite number"),
    (["--residual", "table3", "--residual-scale", "2.5"], "--residual-scale 2.5: expected"),
    (["--residual", "table3", "--residual-scale", "big"],
     "argument --residual-scale: invalid float value: 'big'"),
    (["--residual-scale", "0.3"], "--residual-scale 0.3: needs --residual NAME"),
    (["--set", "gripper.ramp"], "--set 'gripper.ramp': expected SECTION.KEY=VALUE"),
    (["--algo", "sac", "--n-steps", "32"], "--n-steps 32: PPO's rollout length"),
    (["--eval-episodes", "0"], "--eval-episodes 0: expected a positive integer"),
    (["--max-minutes", "0"], "--max-minutes 0.0: expected a number of minutes > 0"),
    (["--torch-threads", "0"], "--torch-threads 0: expected a positive integer"),
    (["--residual-translate", "--observe-hook"], "--residual-translate: needs --residual NAME (the"),
    (["--residual-translate", "--residual", "table3"], "--residual-translate: needs --observe-hook"),
    (["--residual-translate"], "needs --residual NAME and --observe-hook"),
])
def test_bad_train_flags_exit_2_with_a_message(tmp_path, capsys, flags, message):
    from agents.train import main
    with pytest.raises(SystemExit) as exc:
        main(["--out", str(tmp_path / "x")] + flags)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


# ----------------------------------------------------------------------------
# evaluate --seed
# ----------------------------------------------------------------------------

def test_evaluate_negative_seed_is_one_line(capsys):
    from agents import evaluate as evaluate_cli
    with pytest.raises(SystemExit) as info:
        evaluate_cli.main(["--agent", "table3", "--episodes", "1", "--seed", "-1"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "--seed -1: expected an integer in [0, " in err


def test_evaluate_function_refuses_a_negative_seed():
    from agents.evaluate import evaluate
    with pytest.raises(ValueError, match="seed = -1"):
        evaluate(None, None, 1, seed=-1, progress=False)
