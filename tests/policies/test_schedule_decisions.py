"""Two-decision schedule policies: the second action revises the later phases at the end
of phase 0; the same episode replays bit for bit through PolicyAgent (per control step)
and through the schedule env (one step per decision); a clean miss keeps off the hook;
planner demonstrations -> behaviour cloning -> export rebuild the same agent."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import yarn_env  # noqa: E402,F401
from yarn_env.errors import SceneError  # noqa: E402
from yarn_env.policies.schedule_action import ScheduleAction  # noqa: E402
from yarn_env.policies.schedules import SCHEDULES  # noqa: E402
from yarn_env.policies.policy import PolicyAgent  # noqa: E402


class _TwoStage:
    """A schedule policy whose action depends on the observation: the first decision
    from the yarn at rest, a different second one from the lifted yarn (the free end's
    height decides which)."""

    def __init__(self, decider, gate=1.0):
        self.config = {"schedule": decider.to_dict()}
        self.dim, self.gate = decider.dim, gate
        self.calls = []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float64)
        self.calls.append(obs.copy())
        a = np.zeros(self.dim, dtype=np.float32)
        if np.ptp(obs[1:27:3]) < 1e-9:  # the yarn at rest, straight along x: first decision
            a[:4] = [0.0, 0.1, -0.2, 0.0]
            a[5:8] = [0.9, 0.9, 0.9]           # undone by the second decision
        else:
            a[0] = self.gate
            a[5:8] = [0.2, -0.1, 0.5]
            a[9:12] = [-0.3, 0.1, -0.5]
        return a, state


def test_revise_keeps_phase_0_and_replaces_the_rest():
    d = ScheduleAction(decisions=2)
    first = d.phases(np.full(12, 0.5), np.zeros(33), 0.01, 5.0)
    assert d.decision_step(first, 0.01) == 9          # 8 + 2 * 0.5 steps
    assert ScheduleAction().decision_step(first, 0.01) is None
    a = np.zeros(12)
    a[5] = -1.0
    revised = d.revise(first, a, np.zeros(33), 0.01, 5.0)
    assert revised[0] == first[0]
    assert revised[1:] == (((0.0, -4.5, 1.0), 0.05), SCHEDULES["table3"][2])
    gated = ScheduleAction(decisions=2, miss_below=0.0)
    a[0] = -0.1
    assert gated.revise(first, a, np.zeros(33), 0.01, 5.0) == (first[0],)
    a[0] = 0.1
    assert gated.revise(first, a, np.zeros(33), 0.01, 5.0) == revised
    assert ScheduleAction.from_dict(gated.to_dict()) == gated


@pytest.mark.parametrize("kw", [{"decisions": 3}, {"decisions": True}, {"miss_below": 0.0},
                                {"decisions": 2, "miss_below": 1.5}])
def test_bad_decision_settings_name_the_field(kw):
    with pytest.raises(SceneError, match="schedule.(decisions|miss_below)"):
        ScheduleAction(**kw)


def _play(env, agent, seed):
    obs, _ = env.reset(seed=seed)
    agent.reset()
    done, steps = False, 0
    while not done:
        a, _ = agent.predict(obs)
        obs, _, te, tr, info = env.step(a)
        done, steps = te or tr, steps + 1
    return info, steps


@pytest.mark.parametrize("gate", [1.0, -1.0])
def test_two_decisions_replay_bit_for_bit_through_policy_agent_and_schedule_env(gate):
    import gymnasium as gym

    from agents.schedule_env import schedule_vec_env
    env = gym.make("yarn_env/YarnPiecing-v0", scene="piecing_random", observe_hook=True).unwrapped
    d = ScheduleAction.for_env(env, decisions=2, miss_below=0.0)
    policy = _TwoStage(d, gate)
    agent = PolicyAgent(policy, env.control_dt, env.v_max)
    info, steps = _play(env, agent, seed=1003)
    assert len(policy.calls) == 2   # one action at reset, one at the end of phase 0
    k = d.decision_step(agent.phases, env.control_dt)
    assert k == 8 and agent.phases[0][0][1] != 1.5   # translated phase 0, 8 steps
    if gate > 0:
        assert len(agent.phases) == 3 and agent.phases[1] == (pytest.approx((0.0, -3.9, 0.95)), 0.06)
    else:                                             # the clean miss: phase 0 only
        assert agent.phases == agent.phases[:1] and not info["is_success"]
        assert info["contact"] is None and min(info["min_clearance"].values()) > 0.008
    venv = schedule_vec_env("piecing_random", 1, 1003, decider=d, observe_hook=True)
    obs = venv.reset()
    np.testing.assert_array_equal(obs[0], policy.calls[0])
    obs2, r1, done1, _ = venv.step(policy.predict(obs[0])[0][None])
    assert not done1[0] and r1[0] == 0.0
    np.testing.assert_array_equal(obs2[0], policy.calls[1])   # the observation at step 8
    _, r2, done2, infos = venv.step(policy.predict(obs2[0])[0][None])
    assert done2[0]
    assert infos[0]["phases"] == agent.phases and infos[0]["steps"] == steps
    assert infos[0]["min_clearance"] == info["min_clearance"]
    assert bool(infos[0]["is_success"]) == bool(info["is_success"])
    venv.close()


def test_demos_clone_export_and_evaluate(tmp_path):
    """Two planner demonstrations (the search's start only: --iterations 0), cloned into a
    PPO policy with the go / no-go gate; its artefacts load, the exported policy decides
    as the torch one, and the cloned decisions reproduce the demonstrated ones."""
    from agents import schedule_demos, train as train_cli
    from agents.evaluate import evaluate, load_agent, make_env
    from agents.export import export_run
    from agents.runs import load_trained
    demos = tmp_path / "demos.npz"
    assert schedule_demos.main(["--episodes", "2", "--seed", "1000", "--iterations", "0",
                                "--out", str(demos)]) == 0
    data = schedule_demos.load_demos(demos)
    assert data["obs_second"].shape == (2, 33) and (data["evaluations"] == 1).all()
    assert json.loads(str(data["schedule"]))["decisions"] == 2
    np.testing.assert_array_equal(data["action_second"], 0.0)   # the start is the plan
    run = tmp_path / "run"   # the same two demonstrations, planned by agents.train itself
    assert train_cli.main(["--scene", "piecing_random", "--schedule", "table3", "--observe-hook",
                           "--decisions", "2", "--miss-below", "0", "--demo-episodes", "2",
                           "--demo-iterations", "0", "--steps", "0", "--bc-epochs", "300",
                           "--out", str(run)]) == 0
    again = schedule_demos.load_demos(run / "demos.npz")
    for key in ("obs_first", "obs_second", "success", "cand_score"):
        np.testing.assert_array_equal(again[key], data[key])
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["schedule"]["decisions"] == 2 and cfg["bc"]["demos"] == 2 and cfg["bc"]["loss"] < 1e-3
    for name in ("model.zip", "vecnormalize.pkl"):
        assert (run / name).is_file()
    torch_agent = load_trained(run)
    exported = export_run(run, tmp_path / "exp")
    from yarn_env.policies.policy import load_policy
    numpy_policy = load_policy(exported.parent)
    for obs in (data["obs_first"], data["obs_second"]):
        a_torch, _ = torch_agent.predict(obs, deterministic=True)
        np.testing.assert_allclose(numpy_policy.predict(obs)[0], a_torch, atol=1e-5)
    # the fitted decisions: phase 0 as demonstrated (0) at reset; the gate says go (+1) where
    # the plan hooked, the clean miss (-1) where it did not
    np.testing.assert_allclose(numpy_policy.predict(data["obs_first"])[0][:, :4], 0.0, atol=0.05)
    gate = numpy_policy.predict(data["obs_second"])[0][:, 0]
    np.testing.assert_allclose(gate, np.where(data["success"], 1.0, -1.0), atol=0.05)
    env = make_env("piecing_random", agent=str(exported.parent))
    res = evaluate(load_agent(str(exported.parent), env=env), env, episodes=1, seed=1000, progress=False)
    assert res.episodes == 1


def test_retarget_picks_the_hooked_candidate_nearest_to_the_fit():
    from agents.bc import retarget, targets
    nan = np.nan
    demos = {"success": np.array([True, False]), "evaluations": np.array([3, 3]),
             "action_second": np.zeros((2, 12), dtype=np.float32),
             "obs_first": np.zeros((2, 5), dtype=np.float32), "obs_second": np.ones((2, 5), dtype=np.float32),
             "cand_x": np.array([[[0.0] * 6, [0.5] * 6, [-0.5] * 6], [[0.9] * 6, [nan] * 6, [nan] * 6]]),
             "cand_score": np.array([[-3.0, 11.0, 12.0], [12.0, nan, nan]])}
    fitted = np.zeros((2, 12))
    fitted[:, 4:] = -0.3
    out = retarget(demos, fitted)
    cols = [5, 6, 7, 9, 10, 11]
    np.testing.assert_array_equal(out["action_second"][0, cols], -0.5)  # hooked, nearest to -0.3
    np.testing.assert_array_equal(out["action_second"][1], 0.0)          # not hooked: kept
    obs, tgt, w = targets(out, gate=True)
    assert obs.shape == (4, 5) and w[:2, :4].all() and not w[:2, 4:].any()   # reset: a[:4] = 0
    assert tgt[2, 0] == 1.0 and tgt[3, 0] == -1.0 and w[3, 4:].sum() == 0    # gate, no action fit
