"""agents.train as stable-baselines3 users expect it: hyperparameter files, the
logger's progress.csv, checkpoints, the best model, Ctrl-C and kill safety,
--resume, the curve's baselines."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from agents import train as train_cli
from agents.checkpoints import checkpoints, resume_point
from agents.curve import parse_baseline
from agents.hyperparams import default_file, load_hyperparams, parse_kwargs_text
from agents.train import ENV_ID

FAST = "gripper.ramp=0.01"  # smooth velocity changes: cheap physics
# one environment, 32-step rollouts and mini-batches: every count below is exact
TINY = ["--scene", "scenes/paper_piecing.toml", "--algo", "ppo", "--n-envs", "1", "--n-steps", "32",
        "--hp", "batch_size=32", "--hp", "n_epochs=2", "--eval-episodes", "1", "--set", FAST]
ROOT = Path(__file__).resolve().parents[2]


def _config(folder) -> dict:
    return json.loads((Path(folder) / "config.json").read_text())


# --------------------------------------------------------------------------
# hyperparameter files
# --------------------------------------------------------------------------

def test_shipped_files_give_the_documented_hyperparameters():
    ppo = load_hyperparams("ppo", ENV_ID)
    assert ppo.source == str(default_file("ppo")) and default_file("ppo").parent.name == "hyperparams"
    assert (ppo.n_timesteps, ppo.n_envs, ppo.policy) == (20000, 2, "MlpPolicy")
    assert ppo.normalize == {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0, "gamma": 0.99}
    assert ppo.kwargs == {"n_steps": 256, "batch_size": 64, "gamma": 0.98, "learning_rate": 3e-4,
                          "ent_coef": 0.0}
    assert ppo.policy_kwargs == {"net_arch": [64, 64]}
    sac = load_hyperparams("sac", ENV_ID, overrides={"n_timesteps": 500, "n_envs": None})
    assert sac.n_timesteps == 500 and sac.n_envs == 2  # None: not given on the command line
    assert sac.kwargs["learning_starts"] == 500 and sac.kwargs["buffer_size"] == 100000
    # YAML's 2e4 is a float: integer keywords get ints
    assert load_hyperparams("ppo", ENV_ID, overrides={"n_epochs": 3.0}).kwargs["n_epochs"] == 3
    assert isinstance(load_hyperparams("ppo", ENV_ID, overrides={"n_epochs": 3.0}).kwargs["n_epochs"], int)


def test_a_toml_file_and_policy_kwargs_strings(tmp_path):
    import torch.nn
    path = tmp_path / "hp.toml"
    path.write_text(f'["{ENV_ID}"]\nn_timesteps = 64\npolicy = "MlpPolicy"\nnormalize = false\n'
                    'learning_rate = "lin_1e-3"\n'
                    'policy_kwargs = "dict(net_arch=dict(pi=[16], vf=[8, 8]), activation_fn=nn.Tanh, '
                    'log_std_init=-0.5)"\n')
    hp = load_hyperparams("ppo", ENV_ID, path)
    assert hp.normalize is None and hp.n_envs == 1
    assert hp.policy_kwargs == {"net_arch": {"pi": [16], "vf": [8, 8]}, "activation_fn": torch.nn.Tanh,
                                "log_std_init": -0.5}
    lr = hp.algo_kwargs()["learning_rate"]
    assert lr(1.0) == pytest.approx(1e-3) and lr(0.25) == pytest.approx(2.5e-4)  # rl-zoo3's lin_
    assert hp.record()["kwargs"]["learning_rate"] == "lin_1e-3"
    with pytest.raises(ValueError, match="is not allowed"):
        parse_kwargs_text("__import__('os').system('true')", "policy_kwargs")
    with pytest.raises(ValueError, match="nn.Nope is not a torch.nn module"):
        parse_kwargs_text("dict(activation_fn=nn.Nope)", "policy_kwargs")


@pytest.mark.parametrize("body, message", [
    ("  n_timesteps: 100\n  bach_size: 32\n", "bach_size = 32: not a PPO keyword.*did you mean 'batch_size'"),
    ("  n_timesteps: 0\n", "n_timesteps = 0: expected a positive whole number"),
    ("  n_timesteps: 100\n  policy: CnnPolicyy\n", "policy = 'CnnPolicyy': expected one of"),
    ("  n_timesteps: 100\n  frame_stack: 4\n", "frame_stack: an rl-zoo3 key that agents.train does not read"),
    ("  n_timesteps: 100\n  seed: 3\n", "seed: set by agents.train itself"),
    ("  n_timesteps: 100\n  normalize: \"dict(norm_obz=True)\"\n", "'norm_obz' is not a VecNormalize keyword"),
    ("  n_timesteps: 100\n  learning_rate: fast\n", "learning_rate = 'fast': expected a number or 'lin_"),
    ("  n_timesteps: 100\n  n_epochs: 2.5\n", r"n_epochs = 2.5: expected a whole number \(default 10\)"),
    ("  n_timesteps: 100\n  normalize_advantage: 1\n", "normalize_advantage = 1: expected true or false"),
])
def test_bad_hyperparameter_files_name_the_key(tmp_path, capsys, body, message):
    path = tmp_path / "hp.yml"
    path.write_text(f"{ENV_ID}:\n{body}")
    with pytest.raises(ValueError, match=message):
        load_hyperparams("ppo", ENV_ID, path)
    # the command line: one line on stderr, exit 2, nothing written
    assert train_cli.main(["--out", str(tmp_path / "x"), "--hyperparams", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("train: error: ") and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_missing_entry_and_bad_flags(tmp_path, capsys):
    path = tmp_path / "hp.yml"
    path.write_text("CartPole-v1:\n  n_timesteps: 10\n")
    with pytest.raises(ValueError, match=r"no entry for 'yarn_env/YarnPiecing-v0' \(it has \['CartPole-v1'\]\)"):
        load_hyperparams("ppo", ENV_ID, path)
    for flags, message in ((["--hp", "batch_size"], "--hp 'batch_size': expected KEY=VALUE"),
                           (["--baseline", "table3=7"], "--baseline 'table3=7': expected NAME=RATE"),
                           (["--checkpoint-freq", "-1"], "--checkpoint-freq -1: expected 0"),
                           (["--resume", str(tmp_path)], "expected a folder written by agents.train")):
        with pytest.raises(SystemExit) as exc:
            train_cli.main(["--out", str(tmp_path / "x")] + flags)
        assert exc.value.code == 2 and message in capsys.readouterr().err
    assert parse_baseline("planner=60%") == ("planner", pytest.approx(0.6))


# --------------------------------------------------------------------------
# a run: logger, checkpoints, best model, config, curve
# --------------------------------------------------------------------------

def test_run_writes_sb3_outputs_and_records_hyperparameters(tmp_path):
    from agents.evaluate import evaluate, load_agent, make_env
    run = tmp_path / "run"
    assert train_cli.main(TINY + ["--steps", "96", "--eval-freq", "64", "--checkpoint-freq", "32",
                                  "--baseline", "table3=0.07", "--out", str(run)]) == 0
    cfg = _config(run)
    assert cfg["complete"] and not cfg["interrupted"] and cfg["total_timesteps"] == 96
    hp = cfg["hyperparams"]
    assert hp["file"] == str(default_file("ppo")) and hp["n_timesteps"] == 96 and hp["n_envs"] == 1
    assert hp["kwargs"]["n_steps"] == 32 and hp["kwargs"]["batch_size"] == 32 and hp["kwargs"]["n_epochs"] == 2
    assert hp["kwargs"]["gamma"] == 0.98 and hp["policy_kwargs"] == "dict(net_arch=[64, 64])"
    assert cfg["baselines"] == {"table3": 0.07} and cfg["last_checkpoint"]["timesteps"] == 96
    # stable-baselines3's logger: one row per rollout with the episode return and success rate
    with (run / "progress.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    rollout = [r for r in rows if r["time/iterations"]]
    assert [int(r["time/total_timesteps"]) for r in rollout] == [32, 64, 96]
    assert rollout[-1]["rollout/ep_rew_mean"] != "" and rollout[-1]["rollout/success_rate"] in ("0.0", "1.0")
    assert any(r["eval/success_rate"] for r in rows)
    assert [p.steps for p in checkpoints(run)] == [32, 64, 96]
    assert all(p.vecnormalize is not None for p in checkpoints(run))
    # the best model is an agent folder of its own
    best = _config(run / "best")
    assert best["best"]["timesteps"] == 64 and (run / "best" / "best_model.zip").is_file()
    env = make_env(agent=str(run / "best"))
    res = evaluate(load_agent(str(run / "best"), env=env), env, episodes=1, progress=False)
    assert res.episodes == 1
    assert (run / "curve.png").is_file() and (run / "curve.csv").read_text().startswith("timesteps,")


def test_curve_draws_the_baselines_as_horizontal_lines(tmp_path, capsys):
    from agents.curve import curve_figure, main as curve_main
    fig = curve_figure([100, 200], [1.0, 2.0], [0.0, 0.5], 60.0, {"table3": 0.07, "planner": 0.6})
    succ = fig.axes[1]
    lines = {ln.get_label(): ln for ln in succ.get_lines()}
    assert set(lines) == {"trained agent", "table3 (7%)", "planner (60%)"}
    assert list(lines["planner (60%)"].get_ydata()) == [0.6, 0.6]  # horizontal, at the rate
    assert list(lines["table3 (7%)"].get_xdata()) == [0, 1]  # across the whole axis
    assert [t.get_text() for t in succ.get_legend().get_texts()] == list(lines)
    assert len(fig.axes[0].get_lines()) == 1  # the return panel has none
    # the command redraws a run's curve; without --baseline it uses config.json's
    run = tmp_path / "run"
    run.mkdir()
    np.savez(run / "evaluations.npz", timesteps=np.array([64, 128]), results=np.array([[1.0], [2.0]]),
             ep_lengths=np.array([[40], [40]]), successes=np.array([[False], [True]]))
    (run / "config.json").write_text(json.dumps({"wall_time_s": 6.0, "baselines": {"table3": 0.07}}))
    assert curve_main([str(run)]) == 0 and (run / "curve.png").is_file()
    assert (run / "curve.csv").read_text().splitlines()[1:] == ["64,1.0000,0.000", "128,2.0000,1.000"]
    with pytest.raises(SystemExit) as exc:
        curve_main([str(tmp_path)])
    assert exc.value.code == 2 and "no evaluations.npz" in capsys.readouterr().err


# --------------------------------------------------------------------------
# interruption: Ctrl-C saves, a kill loses at most one checkpoint interval
# --------------------------------------------------------------------------

def _start(out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "agents.train", *TINY, "--steps", "100000", "--checkpoint-freq", "32",
           "--out", str(out), *extra]
    # the child starts with SIGINT at its default, whatever an earlier test left in this process
    # (an ignored signal stays ignored across exec, and Python then installs no Ctrl-C handler)
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for_checkpoint(proc: subprocess.Popen, out: Path, steps: int, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not any(p.steps >= steps for p in checkpoints(out)):
        if proc.poll() is not None:
            raise AssertionError(f"training ended early ({proc.returncode}): {proc.communicate()[1][-2000:]}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError("no checkpoint appeared")
        time.sleep(0.05)


def test_ctrl_c_saves_and_resume_adds_the_steps(tmp_path):
    run = tmp_path / "run"
    proc = _start(run, "--eval-freq", "100000")
    # past the first episode's end (40 steps) and reset, so that the interrupt does not land in
    # a first-use numba compilation of the child, which can take longer than the timeout
    _wait_for_checkpoint(proc, run, 96)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted at" in err and "Traceback" not in err
    cfg = _config(run)
    assert cfg["interrupted"] and not cfg["complete"]
    stopped = cfg["total_timesteps"]
    assert 32 <= stopped < 100000
    for name in ("model.zip", "vecnormalize.pkl", "progress.csv"):
        assert (run / name).is_file(), name
    assert resume_point(run, cfg).model == run / "model.zip"  # newer than the checkpoints
    # continue elsewhere for 64 more steps: the step count goes on from where Ctrl-C stopped
    more = tmp_path / "more"
    assert train_cli.main(TINY + ["--steps", "64", "--eval-freq", "100000", "--resume", str(run),
                                  "--out", str(more), "--hp", "n_epochs=3"]) == 0
    cfg2 = _config(more)
    assert cfg2["hyperparams"]["changed_on_resume"] == {"n_epochs": 3, "batch_size": 32, "n_steps": 32}
    assert cfg2["resumed_at"] == stopped and cfg2["total_timesteps"] == stopped + 64 and cfg2["complete"]
    assert cfg2["resumed_from"] == str((run / "model.zip").resolve())
    from agents.train import load_trained
    model = load_trained(more).model
    assert model.num_timesteps == stopped + 64 and model.n_epochs == 3  # the flag replaced the saved 2
    with (more / "progress.csv").open() as fh:
        steps = [int(r["time/total_timesteps"]) for r in csv.DictReader(fh) if r["time/iterations"]]
    assert steps[-2:] == [stopped + 32, stopped + 64] and steps == sorted(steps) and steps[0] == 32


def test_kill_loses_at_most_one_checkpoint_interval_and_resume_continues_in_place(tmp_path):
    run = tmp_path / "run"
    proc = _start(run, "--eval-freq", "32")
    _wait_for_checkpoint(proc, run, 64)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (run / "model.zip").exists() and not _config(run)["complete"]
    # what a kill in the middle of a save would leave: a cut-off file under the temporary name,
    # and (not written by agents.train, which renames whole files) a zip cut short
    (run / "checkpoints" / "model_99999_steps.tmp.zip").write_bytes(b"PK\x03\x04 cut")
    (run / "checkpoints" / "model_99968_steps.zip").write_bytes(b"PK\x03\x04 cut")
    last = resume_point(run, _config(run))
    assert last.steps >= 64 and last.model.parent.name == "checkpoints" and last.vecnormalize.is_file()
    assert _config(run)["last_checkpoint"]["timesteps"] >= 32
    # continue in place: the run's own folder, 64 more steps
    assert train_cli.main(TINY + ["--steps", "64", "--eval-freq", "32", "--checkpoint-freq", "32",
                                  "--resume", str(run), "--out", str(run)]) == 0
    cfg = _config(run)
    assert cfg["resumed_at"] == last.steps and cfg["total_timesteps"] == last.steps + 64 and cfg["complete"]
    with np.load(run / "evaluations.npz") as data:
        t = list(data["timesteps"])
    # evaluations up to the checkpoint kept, those lost with the kill dropped, then the new ones
    assert t == list(range(32, last.steps + 65, 32))
    assert [p.steps for p in checkpoints(run)][-2:] == [last.steps + 32, last.steps + 64]
    assert not (run / "checkpoints" / "model_99999_steps.tmp.zip").exists()  # cleaned up


def test_resume_refuses_another_runs_folder_with_a_model(tmp_path, capsys):
    """--resume A --out B with a model in B still needs --force; in place is allowed."""
    a, b = tmp_path / "a", tmp_path / "b"
    base = TINY + ["--steps", "32", "--eval-freq", "100000", "--checkpoint-freq", "0"]
    assert train_cli.main(base + ["--out", str(a)]) == 0
    assert train_cli.main(base + ["--out", str(b)]) == 0
    assert not (a / "checkpoints").exists()  # --checkpoint-freq 0
    assert train_cli.main(base + ["--out", str(b), "--resume", str(a)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert train_cli.main(base + ["--out", str(a), "--resume", str(a), "--hp", "policy_kwargs=dict()"]) == 2
    assert "the network of a resumed model cannot change" in capsys.readouterr().err
    assert _config(b)["total_timesteps"] == 32


# ----------------------------------------------------------------------------
# train --seed
# ----------------------------------------------------------------------------

def test_train_negative_seed_is_refused_before_writing(capsys, tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents import train as train_cli
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as info:
        train_cli.main(["--out", str(out), "--steps", "64", "--seed", "-1"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "--seed -1: expected an integer in [0, " in err
    assert not out.exists()
