"""Schedule policies: the action that decides a schedule, its translation to the drawn
scene (checked against the translation invariance of the physics), the one-episode-per-
step training env, a short training run's artefacts, and the shipped agent."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import gymnasium as gym  # noqa: E402

import yarn_env  # noqa: E402,F401
from yarn_env.errors import SceneError  # noqa: E402
from yarn_env.policies.schedule_action import ScheduleAction  # noqa: E402
from yarn_env.policies.schedules import SCHEDULES, ScheduleAgent  # noqa: E402
from yarn_env.policies.policy import PolicyAgent, shipped_dir  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
EYE = (0.2845, 0.0171, 0.0870)  # scenes/paper_piecing.toml [hook] position


def _play(env, agent, seed=None):
    obs, info = env.reset(seed=seed)
    agent.reset()
    done = False
    while not done:
        a, _ = agent.predict(obs)
        obs, _, te, tr, info = env.step(a)
        done = te or tr
    return info


def test_zero_action_is_the_start_and_the_action_moves_each_phase():
    d = ScheduleAction(sigma_v=0.5, sigma_steps=2.0)
    assert d.dim == 12
    assert d.phases(np.zeros(12), np.zeros(33), 0.01, 5.0) == SCHEDULES["table3"]
    a = np.zeros(12)
    a[[0, 5, 11]] = [1.0, -1.0, 0.5]  # phase 1 v_x, phase 2 v_y, phase 3 steps
    ph = d.phases(a, np.zeros(33), 0.01, 5.0)
    assert ph[0] == ((0.5, 1.5, 1.5), 0.08) and ph[1] == ((0.0, -4.5, 1.0), 0.05)
    assert ph[2] == ((0.0, -2.0, -0.4), 0.06)  # 5 + 2 * 0.5 = 6 steps
    far = d.phases(np.full(12, 7.0), np.zeros(33), 0.01, 5.0)  # clipped to [-1, 1] first
    assert far == d.phases(np.ones(12), np.zeros(33), 0.01, 5.0)
    assert max(abs(c) for v, _ in far for c in v) <= 5.0


def test_translation_adds_the_relative_offset_over_the_first_phase():
    d = ScheduleAction(translate=True, eye_index=27, eye_ref=EYE)
    obs = np.zeros(33)
    obs[:3] = [0.0, 0.002, -0.001]                            # the yarn's free end (node 0)
    obs[27:30] = np.add(EYE, [0.004, -0.003, 0.001])           # the eye centre
    (v, t), *rest = d.phases(np.zeros(12), obs, 0.01, 5.0)
    np.testing.assert_allclose(v, np.add((0.0, 1.5, 1.5), np.array([0.004, -0.005, 0.002]) / 0.08))
    assert t == 0.08 and tuple(rest) == SCHEDULES["table3"][1:]
    with pytest.raises(ValueError, match="eye centre is at 27..29"):
        d.phases(np.zeros(12), np.zeros(27), 0.01, 5.0)


@pytest.mark.parametrize("kw, field", [({"start": "tabel3"}, "schedule.start"),
                                       ({"sigma_v": 0.0}, "schedule.sigma_v"),
                                       ({"eye_ref": (1.0, 2.0)}, "schedule.eye_ref"),
                                       ({"max_phase_steps": 0}, "schedule.max_phase_steps")])
def test_bad_settings_name_the_field(kw, field):
    with pytest.raises(SceneError, match=field):
        ScheduleAction(**kw)
    with pytest.raises(SceneError, match="schedule.bogus"):
        ScheduleAction.from_dict({"bogus": 1})


def test_moving_eye_and_yarn_together_changes_nothing():
    """Translation invariance: the eye and the yarn start moved by the same D, the
    translated schedule is Table 3 and hooks with Table 3's clearance."""
    shift = np.array([0.0, 0.003, -0.002])
    moved = [f"yarn.start=[{shift[0]}, {shift[1]}, {shift[2]}]",
             "hook.position=[{}, {}, {}]".format(*np.add(EYE, shift))]
    ref = gym.make("yarn_env/YarnPiecing-v0", scene="paper_piecing", observe_hook=True).unwrapped
    env = gym.make("yarn_env/YarnPiecing-v0", scene="paper_piecing", observe_hook=True,
                   overrides=tuple(moved)).unwrapped
    d = ScheduleAction.for_env(ref)
    obs, _ = env.reset()
    flat = [c for v, t in d.phases(np.zeros(d.dim), obs, env.control_dt, env.v_max) for c in (*v, t)]
    assert flat == pytest.approx([c for v, t in SCHEDULES["table3"] for c in (*v, t)], abs=1e-5)
    a = _play(ref, ScheduleAgent(SCHEDULES["table3"], ref.control_dt, ref.v_max))
    b = _play(env, PolicyAgent(_Zero(d), env.control_dt, env.v_max))
    assert a["is_success"] and b["is_success"]
    ca, cb = min(a["min_clearance"].values()), min(b["min_clearance"].values())
    assert cb == pytest.approx(ca, abs=2e-5)  # rounding of the shifted coordinates only


class _Zero:
    """A schedule policy whose action is 0: the (translated) start."""

    def __init__(self, decider):
        self.config = {"schedule": decider.to_dict()}
        self.dim = decider.dim

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(self.dim, dtype=np.float32), state


def test_schedule_vec_env_plays_whole_episodes_and_scores_them():
    from agents.schedule_env import episode_score, schedule_vec_env
    venv = schedule_vec_env("paper_piecing", 2, 0, observe_hook=True)
    obs = venv.reset()
    assert obs.shape == (2, 33) and venv.action_space.shape == (12,)
    a = np.zeros((2, 12))
    a[1, 0:3] = [0.0, -1.0, -1.0]  # phase 1 at (0, 1, 1) m/s: the yarn stays low
    obs2, rewards, dones, infos = venv.step(a)
    assert dones.all() and np.array_equal(obs2, obs)  # the same scene, reset
    hooked = infos[0]
    assert hooked["is_success"] and hooked["steps"] == 18  # hooked at the end of Table 3
    flat = [c for v, t in hooked["phases"] for c in (*v, t)]
    assert flat == pytest.approx([c for v, t in SCHEDULES["table3"] for c in (*v, t)], abs=1e-6)
    clear = min(hooked["min_clearance"].values())
    assert rewards[0] == pytest.approx(10.0 + 1000.0 * clear, rel=1e-5)
    other = infos[1]
    assert not other["is_success"]
    assert rewards[1] == pytest.approx(episode_score(False, 0.0, other["closest"], other["contact"] is not None,
                                                     10.0, 10.0), rel=1e-5)
    assert episode_score(False, 0.0, 0.004, True, 10.0, 30.0) == pytest.approx(-30.4)


def test_short_training_writes_every_artefact_and_evaluate_rebuilds_it(tmp_path):
    from agents import train as train_cli
    from agents.evaluate import evaluate, load_agent, make_env
    from agents.export import export_run
    run = tmp_path / "run"
    assert train_cli.main(["--scene", "piecing_random", "--schedule", "table3", "--observe-hook",
                           "--hyperparams", str(ROOT / "agents/hyperparams/ppo_schedule.yml"),
                           "--steps", "8", "--n-envs", "2", "--n-steps", "4", "--hp", "batch_size=8",
                           "--hp", "n_epochs=1", "--eval-freq", "8", "--eval-episodes", "1",
                           "--baseline", "table3=0.04", "--out", str(run)]) == 0
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "curve.png", "curve.csv",
                 "evaluations.npz", "progress.csv"):
        assert (run / name).is_file(), name
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["complete"] and cfg["total_timesteps"] == 8 and cfg["residual"] is None
    assert cfg["schedule"]["translate"] and cfg["schedule"]["eye_index"] == 27
    env = make_env("piecing_random", agent=str(run))
    agent = load_agent(str(run), env=env)
    assert isinstance(agent, PolicyAgent)
    res = evaluate(agent, env, episodes=2, seed=1000, progress=False)
    # the same decisions as the SB3 model's, from the exported NumPy policy
    exported = export_run(run, tmp_path / "exp")
    agent2 = load_agent(str(exported.parent), env=env)
    res2 = evaluate(agent2, env, episodes=2, seed=1000, progress=False)
    assert [r["min_clearance_m"] for r in res.per_episode] == pytest.approx(
        [r["min_clearance_m"] for r in res2.per_episode], abs=1e-6)


@pytest.mark.skipif(not (shipped_dir() / "policy.npz").is_file(), reason="no trained agent shipped")
def test_the_shipped_agent_loads_and_runs_episodes(capsys):
    from agents.evaluate import main as evaluate_main
    assert evaluate_main(["--agent", "trained", "--scene", "piecing_random", "--episodes", "2",
                          "--seed", "1000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 2 and all(r["steps"] >= 1 for r in out["per_episode"])
    cfg = json.loads((shipped_dir() / "config.json").read_text())
    assert cfg["schedule"] is None or cfg["schedule"]["start"] in SCHEDULES
    size = sum(p.stat().st_size for p in shipped_dir().iterdir())
    assert size < 300_000  # small: the package ships it
