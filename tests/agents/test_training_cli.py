"""``yarn-env train`` / ``yarn-env evaluate`` (:mod:`yarn_env.training`): the same options as
``python -m agents.train`` / ``agents.evaluate``, runs through the CLI entry, the old
``agents.*`` names kept, :class:`~yarn_env.training.config.TrainConfig` validated, and torch
imported only where a run needs it."""
from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from yarn_env.tools.cli import main
from yarn_env.training.config import MODES, TrainConfig

ROOT = Path(__file__).resolve().parents[2]
#: the moved modules: ``agents.X`` is ``yarn_env.training.X``
MOVED = ("bc", "checkpoints", "curve", "demos", "episodes", "evaluate", "hyperparams", "parallel", "planner",
         "residual", "runs", "schedule_demos", "schedule_env", "sil", "train", "vec")
#: a tiny PPO run: one env, 64 steps in rollouts of 32, one evaluation episode
TINY = ["--scene", "paper_piecing", "--algo", "ppo", "--n-envs", "1", "--n-steps", "32", "--steps", "64",
        "--hp", "batch_size=32", "--hp", "n_epochs=1", "--eval-freq", "64", "--eval-episodes", "1",
        "--checkpoint-freq", "0", "--set", "gripper.ramp=0.01"]


def help_options(run_main, argv) -> set[str]:
    """The ``--flags`` a command's ``--help`` lists (``run_main(argv)`` exits 0 after printing)."""
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as exc:
        run_main(argv)
    assert exc.value.code == 0
    return set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", buf.getvalue()))


@pytest.mark.parametrize("command, module, at_least", [("train", "agents.train", 40),
                                                       ("evaluate", "agents.evaluate", 7)])
def test_yarn_env_commands_list_the_options_of_the_agents_modules(command, module, at_least):
    ours = help_options(main, [command, "--help"])
    theirs = help_options(importlib.import_module(module).main, ["--help"])
    assert ours == theirs
    assert len(ours) >= at_least and "--help" in ours


def test_evaluate_through_the_cli_entry(capsys):
    assert main(["evaluate", "--agent", "table3", "--scene", "paper_piecing", "--episodes", "1",
                 "--seed", "3", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["agent"] == "table3" and res["scene"] == "paper_piecing" and res["episodes"] == 1
    assert [e["seed"] for e in res["per_episode"]] == [3]
    assert 0.0 <= res["success_rate"] <= 1.0


def test_bad_evaluate_input_names_the_option_or_the_agent(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--agent", "table3", "--episodes", "0"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "yarn-env evaluate: error: --episodes 0: expected a positive integer" in err
    assert main(["evaluate", "--agent", "no_such_agent", "--episodes", "1"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("yarn-env evaluate: error: ") and "no_such_agent" in lines[0]


def test_bad_train_input_names_the_option_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    for flags, message in ((["--n-envs", "0"], "--n-envs 0: expected a positive integer"),
                           (["--algo", "sac", "--n-steps", "32"], "--n-steps 32: PPO's rollout length"),
                           (["--residual", "nope"], "--residual 'nope': expected a schedule name")):
        with pytest.raises(SystemExit) as exc:
            main(["train", "--out", str(out), *flags])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and "usage: yarn-env train" in err and message in err
    assert not out.exists()


def test_train_without_stable_baselines3_is_one_line_naming_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # as if not installed
    out = tmp_path / "run"
    assert main(["train", *TINY, "--out", str(out)]) == 2
    assert capsys.readouterr().err == ("yarn-env train: error: yarn-env train needs stable-baselines3, which "
                                       "is not installed: pip install 'yarn_env[rl]'\n")
    assert not out.exists()


def test_tiny_train_then_evaluate_through_the_cli_entry(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    assert main(["train", *TINY, "--out", str(out)]) == 0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["complete"] and cfg["total_timesteps"] == 64 and (out / "model.zip").is_file()
    assert Path(cfg["hyperparams"]["file"]) == ROOT / "yarn_env" / "training" / "hyperparams" / "ppo.yml"
    capsys.readouterr()
    assert main(["evaluate", "--agent", str(out), "--episodes", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["episodes"] == 1 and res["scene"] == "paper_piecing"
    assert main(["train", *TINY, "--out", str(out)]) == 2  # a folder that holds a run
    assert "--resume" in capsys.readouterr().err


# --------------------------------------------------------------------------
# the old names
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name", MOVED)
def test_agents_modules_are_the_training_modules(name):
    old = importlib.import_module(f"agents.{name}")
    assert old is importlib.import_module(f"yarn_env.training.{name}")
    assert getattr(importlib.import_module("agents"), name) is old


def test_old_from_imports_still_work():
    from agents.evaluate import evaluate, load_agent, make_env
    from agents.residual import ResidualWrapper, check_residual, find_residual, scene_action  # noqa: F401
    from agents.runs import load_trained
    from agents.sil import _fit_mean  # noqa: F401
    from agents.train import ENV_ID, load_trained as train_load_trained, main, train
    from yarn_env.training import episodes, runs
    from yarn_env.training import train as train_module
    assert (evaluate, load_agent, make_env) == (episodes.evaluate, episodes.load_agent, episodes.make_env)
    assert load_trained is train_load_trained is runs.load_trained
    assert (main, train) == (train_module.main, train_module.train) and ENV_ID == "yarn_env/YarnPiecing-v0"
    for private in ("_vec_env", "_normalized", "_logger", "_sigint_ignored", "_check_resume",
                    "ProgressCallback", "RESIDUAL_LOG_STD_INIT", "INTERRUPTED_STATUS"):
        assert hasattr(train_module, private), private


def test_the_shipped_hyperparameter_files_keep_their_old_paths():
    from agents.hyperparams import default_file
    for algo in ("ppo", "sac"):
        assert default_file(algo) == ROOT / "yarn_env" / "training" / "hyperparams" / f"{algo}.yml"
        assert (ROOT / "agents" / "hyperparams" / f"{algo}.yml").read_text() == default_file(algo).read_text()


@pytest.mark.parametrize("module", ["agents.train", "agents.evaluate"])
def test_python_m_agents_still_runs(module):
    proc = subprocess.run([sys.executable, "-m", module, "--help"], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"usage: python -m {module}")


def test_import_and_the_parser_do_not_import_torch():
    code = ("import sys, yarn_env, yarn_env.training, yarn_env.training.train, yarn_env.training.evaluate\n"
            "from yarn_env.tools.cli import build_parser\n"
            "build_parser()\n"
            "print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["[]"]


# --------------------------------------------------------------------------
# TrainConfig
# --------------------------------------------------------------------------

def test_train_takes_exactly_the_fields_of_train_config():
    from yarn_env.training.train import train
    assert tuple(inspect.signature(train).parameters) == TrainConfig.field_names()


@pytest.mark.parametrize("changes, message", [
    (dict(algo="a2c"), "--algo 'a2c': expected one of ('ppo', 'sac')"),
    (dict(n_envs=0), "--n-envs 0: expected a positive integer"),
    (dict(seed=-1), "--seed -1: expected an integer in [0, 2147483647]"),
    (dict(steps=0), "--steps 0: expected a positive integer (0 only with --demos or --sil-rounds)"),
    (dict(checkpoint_freq=-5), "--checkpoint-freq -5: expected 0 (none) or a number of steps"),
    (dict(torch_threads=True), "--torch-threads True: expected a positive integer"),
    (dict(max_minutes=float("inf")), "--max-minutes inf: expected a number of minutes > 0"),
    (dict(verbose=3), "--verbose 3: expected 0, 1 or 2"),
    (dict(overrides="gripper.ramp=0.01"), "--set 'gripper.ramp=0.01': expected a list"),
    (dict(bc_gate_folds=1), "--bc-gate-folds 1: expected 0 (the planner's outcomes) or an integer >= 2"),
    (dict(schedule="table3", residual="table3"), "--schedule 'table3' and --residual 'table3'"),
    (dict(demos=["d.npz"]), "--demos: behaviour cloning of a new PPO schedule policy"),
    (dict(out=None), "--out: a folder is required"),
])
def test_train_config_names_the_option_the_value_and_what_is_allowed(tmp_path, changes, message):
    with pytest.raises(ValueError) as exc:
        TrainConfig(**{"out": tmp_path, **changes})
    assert message in str(exc.value)


def test_train_config_is_frozen_and_picks_the_mode(tmp_path):
    from yarn_env.training.modes import mode_of
    from yarn_env.training.sil import SelfImitation
    cfg = TrainConfig(out=str(tmp_path), overrides=["gripper.ramp=0.01"])
    assert cfg.out == tmp_path and cfg.overrides == ("gripper.ramp=0.01",)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.seed = 3
    assert cfg.mode == "policy" and cfg.scale is None
    residual = cfg.replace(residual="table3")
    assert residual.scale == pytest.approx(0.3) and residual.mode == "policy"
    assert cfg.replace(schedule="table3").mode == "schedule"
    sil = residual.replace(sil=SelfImitation(rounds=1, episodes=4))
    assert sil.mode == "self_imitation"
    assert {mode_of(c).__name__.rsplit(".", 1)[1] for c in (cfg, cfg.replace(schedule="table3"), sil)} == set(MODES)
    with pytest.raises(ValueError, match="--n-envs 0"):
        cfg.replace(n_envs=0)


def test_evaluate_takes_scene_overrides_and_reports_arm_contact(capsys):
    """``--set SECTION.KEY=VALUE`` like the other commands (after a training folder's own
    overrides), and ``arm_contact_rate`` beside ``success_rate`` in ``--json``."""
    from yarn_env.tools.cli import main
    from yarn_env.training.episodes import make_env
    assert main(["evaluate", "--agent", "table3", "--scene", "paper_piecing", "--episodes", "1",
                 "--set", "model.elements=4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["arm_contact_rate"] == 0.0 and out["episodes"] == 1
    env = make_env("piecing_random", agent="trained", more_overrides=["model.elements=16"])
    assert env.unwrapped.scene.model.elements == 16
    assert env.unwrapped.observation_space.shape == (34,)   # 9 points, hook, time: any mesh
    env.close()
    assert main(["evaluate", "--agent", "table3", "--set", "bogus"]) == 2
    assert "--set" in capsys.readouterr().err
