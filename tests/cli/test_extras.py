"""Every optional feature works from the extra that pyproject.toml names for it, and
without that extra says which one to install (one line, exit 2, at the point of use)."""
from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from yarn_env.tools.cli import main
from yarn_env.envs_registration import ENV_ID, register_envs
from yarn_env.errors import MissingDependencyError
from yarn_env.extras import require

ROOT = Path(__file__).resolve().parents[2]
#: cheap random-free episodes: a 10 ms gripper ramp, two control steps
SHORT = dict(overrides=("gripper.ramp=0.01",), max_episode_time=0.02)

register_envs()


def extras() -> dict[str, list[str]]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]


@pytest.mark.parametrize("extra, package", [
    ("rl", "stable-baselines3"), ("rl", "torch"), ("rl", "tensorboard"), ("rl", "pyyaml"),
    ("viz", "moviepy"), ("ray", "ray"),
])
def test_each_feature_package_is_in_its_extra(extra, package):
    assert any(req.split("=")[0].split(">")[0].strip() == package for req in extras()[extra])


def test_the_test_extra_installs_rl_and_viz():
    assert "yarn_env[rl,viz]" in extras()["test"]
    assert "yarn_env[ray]" in extras()["test"]      # tests/runtime/test_parallel.py starts a local Ray


def test_require_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "moviepy", None)   # as if not installed
    with pytest.raises(MissingDependencyError) as exc:
        require("moviepy", "viz", "RecordVideo")
    assert str(exc.value) == "RecordVideo needs moviepy, which is not installed: pip install 'yarn_env[viz]'"
    assert isinstance(exc.value, ImportError)
    assert require("numpy", "core", "arrays") is np


def test_gif_needs_no_extra(monkeypatch, tmp_path):
    """GIFs are written with Pillow (a matplotlib dependency): no imageio needed."""
    from yarn_env.piecing.render import write_gif
    monkeypatch.setitem(sys.modules, "imageio", None)
    frames = [np.full((8, 8, 3), c, np.uint8) for c in (0, 255)]
    path = write_gif(frames, tmp_path / "a.gif", fps=10.0)
    assert path.stat().st_size > 0


def test_tensorboard_flag_without_tensorboard_exits_2_naming_rl(capsys, monkeypatch, tmp_path):
    from agents.train import main as train_main
    monkeypatch.setitem(sys.modules, "tensorboard", None)
    out = tmp_path / "run"
    assert train_main(["--scene", "paper_piecing", "--steps", "8", "--out", str(out), "--tensorboard"]) == 2
    assert capsys.readouterr().err == ("train: error: --tensorboard needs tensorboard, which is not "
                                       "installed: pip install 'yarn_env[rl]'\n")
    assert not out.exists()  # refused before anything was written


def test_tensorboard_logs_are_written(tmp_path):
    pytest.importorskip("tensorboard")
    from agents.train import train
    train("paper_piecing", "ppo", 32, tmp_path / "run", n_envs=1, seed=0, eval_freq=32, eval_episodes=1,
          tensorboard=True, subproc=False, overrides=SHORT["overrides"], n_steps=16)
    events = list((tmp_path / "run" / "tb").rglob("events.out.tfevents.*"))
    assert events and all(e.stat().st_size > 0 for e in events)


def test_record_video_writes_an_mp4(tmp_path):
    pytest.importorskip("moviepy")
    folder = tmp_path / "videos"
    env = gym.wrappers.RecordVideo(gym.make(ENV_ID, render_mode="rgb_array", **SHORT), str(folder),
                                   episode_trigger=lambda episode: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(3, np.float32))
        done = terminated or truncated
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
