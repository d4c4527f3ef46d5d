"""Self-imitation and the go / no-go gate (``agents.sil``, ``yarn_env.policies.abort_gate``):
the gate's closed form and its one rule in both playing paths, the fit of the policy to
kept pairs, and a tiny run that writes and rebuilds every artefact."""
from __future__ import annotations

import json

import numpy as np
import pytest

from yarn_env.errors import YarnEnvError
from yarn_env.policies.abort_gate import GATE_FILE, AbortGate, load_gate

SCENE = "scenes/piecing_random.toml"
OPTS = {"observe_hook": True, "observe_time": True}
OBS_DIM = 3 * 9 + 7


def _gate(steps=(1, 3), bias=0.0, threshold=0.5, seed=0, obs_dim=OBS_DIM) -> AbortGate:
    """A one-layer (logistic) gate with random weights."""
    rng = np.random.default_rng(seed)
    width = len(steps) * obs_dim
    return AbortGate(steps, threshold, rng.normal(0, 0.1, width), rng.uniform(0.5, 2.0, width),
                     ((rng.normal(0, 0.3, (1, width)), np.array([bias])),))


def test_gate_probability_is_the_logistic_of_the_normalized_features(tmp_path):
    gate = _gate()
    obs = np.random.default_rng(1).normal(0, 0.1, (2, OBS_DIM))
    (w, b), = gate.layers
    z = (obs.reshape(-1) - gate.mean) / gate.std
    want = 1.0 / (1.0 + np.exp(-(w[0] @ z + b[0])))
    assert gate.probability(obs) == pytest.approx(want, rel=1e-12)
    np.testing.assert_allclose(gate.probabilities(np.stack([obs.reshape(-1)] * 3)), want, rtol=1e-12)
    gate.save(tmp_path)
    again = load_gate(tmp_path, {"gate": {"file": GATE_FILE}})
    assert again.steps == (1, 3) and again.threshold == 0.5
    assert again.probability(obs) == gate.probability(obs)
    assert load_gate(tmp_path, {}) is None and load_gate(tmp_path, {"gate": None}) is None
    with pytest.raises(YarnEnvError, match="missing.npz.*not readable"):
        load_gate(tmp_path, {"gate": {"file": "missing.npz"}})


def test_gate_watch_passes_actions_until_a_no_go_then_sends_zeros():
    obs = np.full(OBS_DIM, 0.05)
    act = np.array([0.2, -0.5, 0.9])
    for bias, stopped in ((30.0, False), (-30.0, True)):
        watch = _gate(bias=bias).watch()
        sent = [watch.apply(k, obs, act) for k in range(6)]
        assert watch.stopped is stopped and watch.probability is not None
        assert all(s is act for s in sent[:3])               # before the decision step 3
        for s in sent[3:]:
            if stopped:
                assert s.tolist() == [0.0, 0.0, 0.0]
            else:
                assert s is act


@pytest.mark.parametrize("kwargs, message", [
    ({"steps": (3, 3)}, "gate steps \\[3, 3\\]: expected increasing"),
    ({"steps": (-1, 2)}, "gate steps \\[-1, 2\\]"),
    ({"threshold": 1.0}, "gate threshold 1.0: expected a probability in \\[0, 1\\)"),
])
def test_bad_gates_name_the_field(kwargs, message):
    gate = _gate()
    args = {"steps": gate.steps, "threshold": gate.threshold, "mean": gate.mean, "std": gate.std,
            "layers": gate.layers, **kwargs}
    with pytest.raises(YarnEnvError, match=message):
        AbortGate(**args)
    with pytest.raises(YarnEnvError, match="one output"):
        AbortGate((1, 3), 0.5, gate.mean, gate.std, ((np.zeros((2, 2 * OBS_DIM)), np.zeros(2)),))
    with pytest.raises(YarnEnvError, match="normalization of shape"):
        AbortGate((1, 3), 0.5, gate.mean[:-1], gate.std[:-1], gate.layers)


@pytest.mark.parametrize("flags, message", [
    (["--sil-rounds", "2"], "--sil-rounds 2: self-imitation of a residual policy; pass --residual NAME"),
    (["--sil-rounds", "-1"], "--sil-rounds -1: expected an integer >= 0"),
    (["--residual", "table3", "--sil-rounds", "2", "--sil-noise", "0"], "--sil-noise 0.0: expected a positive"),
    (["--residual", "table3", "--sil-rounds", "2", "--sil-episodes", "0"], "--sil-episodes 0: expected an"),
    (["--residual", "table3", "--sil-rounds", "2", "--gate-episodes", "10"],
     "--gate-episodes 10: expected 0 (no gate) or at least 50"),
    (["--residual", "table3", "--sil-rounds", "2", "--gate-steps", "6,2"],
     "--gate-steps [6, 2]: expected increasing control steps"),
    (["--residual", "table3", "--sil-rounds", "2", "--gate-steps", "2,x"],
     "--gate-steps '2,x': expected control steps separated by commas"),
    (["--residual", "table3", "--sil-rounds", "2", "--gate-contact", "1.5"],
     "--gate-contact 1.5: expected a contact rate in [0, 1)"),
])
def test_bad_self_imitation_flags_exit_2_with_a_message(tmp_path, capsys, flags, message):
    pytest.importorskip("stable_baselines3")
    from agents.train import main
    with pytest.raises(SystemExit) as exc:
        main(["--out", str(tmp_path / "x")] + flags)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_policy_agent_and_the_wrapper_apply_the_same_gate():
    """The exported path (PolicyAgent) and a training folder's (ResidualWrapper) send the same
    actions, zeros from the decision step on where the gate says no go, over seeds on which it
    says both."""
    pytest.importorskip("stable_baselines3")
    from agents.episodes import make_env
    from agents.residual import ResidualWrapper, scene_action
    from yarn_env.policies.residual_base import ResidualBase
    from yarn_env.policies.policy import NumpyPolicy, PolicyAgent

    from tests.recording import Recorder
    translate = scene_action(SCENE, (), OPTS, "table3")
    rng = np.random.default_rng(0)
    arrays = {"format": np.array(1), "n_layers": np.array(1), "activations": np.array(["tanh"]),
              "W0": rng.normal(0, 0.5, (3, OBS_DIM)).astype(np.float32), "b0": np.zeros(3, np.float32),
              "squash": np.array(False), "action_low": -np.ones(3, np.float32),
              "action_high": np.ones(3, np.float32), "normalize": np.array(False)}
    policy = NumpyPolicy(arrays, {"residual": ResidualBase("table3", 0.1, translate).to_config()})
    # a gate on the eye's drawn x (at step 4): go for about half the draws
    eye_x = [make_env(SCENE, **OPTS).reset(seed=s)[0][27] for s in range(6)]
    mean = np.zeros(OBS_DIM)
    mean[27] = np.median(eye_x)
    gate = AbortGate((4,), 0.5, mean, np.full(OBS_DIM, 0.004), ((np.eye(1, OBS_DIM, 27), np.array([0.0])),))
    policy.gate = gate
    seen = set()
    for seed in range(6):
        inner = Recorder(make_env(SCENE, **OPTS))
        wrapper = ResidualWrapper(inner, "table3", 0.1, translate, gate)
        agent = PolicyAgent(policy, 0.01, 5.0)
        obs, _ = wrapper.reset(seed=seed)
        done, k = False, 0
        while not done:
            sent = agent.predict(obs)[0]
            obs, _, te, tr, info = wrapper.step(policy.predict(obs)[0])
            np.testing.assert_allclose(sent, info["env_action"], rtol=0, atol=1e-7)
            done, k = te or tr, k + 1
        stopped = wrapper.watch.stopped
        assert agent.watch.stopped is stopped
        seen.add(stopped)
        if stopped:
            assert all(not a.any() for a in inner.actions[4:]) and inner.actions[3].any()
            assert info["gate_stopped"] and info["contact"] is None   # a stop at step 4 misses cleanly
    assert seen == {True, False}


def test_fit_mean_reproduces_the_kept_pairs():
    """The regression of ``agents.sil``: the deterministic action at the kept observations
    approaches their actions (here a smooth map of 64 pairs)."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from agents.sil import _fit_mean
    from agents.vec import piecing_vec_env
    venv = piecing_vec_env(SCENE, 1, seed=0, residual="table3", residual_scale=0.1, **OPTS)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, seed=0, device="cpu")
    rng = np.random.default_rng(0)
    x = rng.normal(0, 1, (64, OBS_DIM)).astype(np.float32)
    y = np.tanh(x[:, :3] * 0.5).astype(np.float32)
    before = np.abs(model.predict(x, deterministic=True)[0] - y).max()
    loss = _fit_mean(model, x, y, 1500, 3e-3, 0)
    after = np.abs(model.predict(x, deterministic=True)[0] - y).max()
    assert loss < 1e-3 and after < 0.1 < before
    venv.close()


def test_tiny_self_imitation_run_writes_and_rebuilds_everything(tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents import train as train_cli
    from agents.episodes import evaluate, load_agent, make_env
    from agents.export import export_run
    from agents.residual import find_residual
    from yarn_env.policies.policy import load_policy
    run = tmp_path / "sil"
    flags = ["--scene", SCENE, "--residual", "table3", "--residual-scale", "0.1", "--residual-translate",
             "--observe-hook", "--observe-time", "--n-envs", "4", "--steps", "0", "--sil-rounds", "2",
             "--sil-episodes", "8", "--sil-iterations", "20", "--eval-episodes", "4", "--gate-episodes", "50",
             "--gate-steps", "4,8", "--baseline", "table3=0.04", "--out", str(run)]
    assert train_cli.main(flags) == 0
    cfg = json.loads((run / "config.json").read_text())
    assert [r["round"] for r in cfg["sil"]["rounds"]] == [0, 1]
    assert cfg["sil"]["settings"]["gate_steps"] == [4, 8] and cfg["sil"]["settings"]["episodes"] == 8
    assert cfg["gate"]["file"] == GATE_FILE and cfg["gate"]["steps"] == [4, 8]
    assert 0.0 <= cfg["gate"]["threshold"] < 1.0 and cfg["gate"]["test"]["episodes"] == 10
    ev = np.load(run / "evaluations.npz")
    assert ev["successes"].shape == (2, 4) and list(ev["timesteps"]) == [r["steps"] for r in cfg["sil"]["rounds"]]
    assert (run / "curve.png").is_file() and (run / "model.zip").is_file()
    gate = load_gate(run, cfg)
    env = make_env(agent=str(run))
    assert find_residual(env).gate is not None
    agent = load_agent(str(run), env=env)
    res = evaluate(agent, env, episodes=2, seed=0, progress=False)
    out = tmp_path / "exported"
    export_run(run, out)
    policy = load_policy(out)
    feats = np.random.default_rng(0).normal(0, 0.05, (5, 2 * OBS_DIM))
    np.testing.assert_array_equal(policy.gate.probabilities(feats), gate.probabilities(feats))
    _gate(steps=(4, 8), obs_dim=OBS_DIM - 1).save(out)       # another run's gate: refused
    with pytest.raises(YarnEnvError, match="the gate reads observations of 33 values, the policy 34"):
        load_policy(out)
    gate.save(out)
    env2 = make_env(agent=str(out))
    assert find_residual(env2).gate is not None
    again = evaluate(load_agent(str(out), env=env2), env2, episodes=2, seed=0, progress=False)
    assert [r["success"] for r in again.per_episode] == [r["success"] for r in res.per_episode]
    assert [r["steps"] for r in again.per_episode] == [r["steps"] for r in res.per_episode]


def test_the_shipped_agent_is_the_gated_residual_and_its_record_meets_the_target():
    """The shipped files: a translated residual with its gate, whose held-out record (the
    training run's, ``config.json["gate"]["test"]``) is at most 5 % contact with more hooks than
    the planner's 15 % on seeds 0-99 (docs/agents.md, "The shipped agent")."""
    from yarn_env.policies.policy import load_policy, shipped_dir
    if not (shipped_dir() / "policy.npz").is_file():
        pytest.skip("no trained agent shipped")
    policy = load_policy("trained")
    cfg = policy.config
    assert cfg["residual"]["translate"] and policy.gate is not None
    assert policy.gate.steps == tuple(cfg["gate"]["steps"]) and policy.gate.threshold == cfg["gate"]["threshold"]
    assert policy.gate.obs_dim == policy.obs_dim
    test = cfg["gate"]["test"]
    assert test["episodes"] >= 1000 and test["contact"] <= 0.05 and test["success"] > 0.15


def test_curve_marks_the_gated_rate():
    from agents.curve import marks_for, run_wall
    cfg = {"wall_time_s": 0.0, "sil": {"seconds": 60.0}, "gate": {"seconds": 30.0,
           "test": {"success": 0.3, "contact": 0.048, "episodes": 100}}}
    (label, rate), = marks_for(cfg).items()
    assert rate == 0.3 and "30%" in label and "4.8%" in label
    assert run_wall(cfg) == 90.0 and marks_for({}) == {} and run_wall({}) is None
