"""Every optional feature works from the extra that pyproject.toml names for it, and
without that extra says which one to install (one line, exit 2, at the point of use)."""
from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from yarn_env.cli import main
from yarn_env.envs_registration import ENV_ID, register_envs
from yarn_env.errors import MissingDependencyError
from yarn_env.extras import require

ROOT = Path(__file__).resolve().parents[1]
#: cheap random-free episodes: a 10 ms gripper ramp, two control steps
SHORT = dict(overrides=("gripper.ramp=0.01",), max_episode_time=0.02)

register_envs()


def extras() -> dict[str, list[str]]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]


@pytest.mark.parametrize("extra, package", [
    ("rl", "stable-baselines3"), ("rl", "torch"), ("rl", "tensorboard"),
    ("viz", "imageio"), ("viz", "moviepy"), ("viz", "pygame"),
])
def test_each_feature_package_is_in_its_extra(extra, package):
    assert any(req.split("=")[0].split(">")[0].strip() == package for req in extras()[extra])


def test_the_test_extra_installs_rl_and_viz():
    assert "yarn_env[rl,viz]" in extras()["test"]


def test_require_names_the_extra(monkeypatch):
    for name in ("imageio", "imageio.v3"):   # as if not installed (also when imported before)
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(MissingDependencyError) as exc:
        require("imageio.v3", "viz", "--gif", package="imageio")
    assert str(exc.value) == "--gif needs imageio, which is not installed: pip install 'yarn_env[viz]'"
    assert isinstance(exc.value, ImportError)
    assert require("numpy", "core", "arrays") is np


def test_gif_without_imageio_is_one_line_before_the_episode(capsys, monkeypatch, tmp_path):
    import yarn_env.piecing.env
    monkeypatch.setitem(sys.modules, "imageio", None)
    monkeypatch.setattr(yarn_env.piecing.env.YarnPiecingEnv, "reset",
                        lambda *a, **k: pytest.fail("the episode ran before the check"))
    gif = tmp_path / "r.gif"
    assert main(["replay", "paper_piecing", "--agent", "table3", "--gif", str(gif)]) == 2
    err = capsys.readouterr().err
    assert err == "yarn-env: error: --gif needs imageio, which is not installed: pip install 'yarn_env[viz]'\n"
    assert not gif.exists()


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


def test_human_rendering_opens_a_window_of_the_frame_size(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")   # no display needed
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    pygame = pytest.importorskip("pygame")
    with pytest.warns(UserWarning, match="HumanRendering wrapper is being applied"):
        env = gym.make(ENV_ID, render_mode="human", **SHORT)
    try:
        env.reset(seed=0)
        env.step(np.zeros(3, np.float32))
        frame = env.unwrapped.render()
        surface = pygame.display.get_surface()
        assert surface is not None and surface.get_size() == (frame.shape[1], frame.shape[0])
    finally:
        env.close()


def test_direct_human_mode_points_to_gymnasium_make_and_viz():
    from yarn_env.piecing.env import YarnPiecingEnv
    with pytest.raises(ValueError, match=r"render_mode = 'human'.*gymnasium.make.*pip install 'yarn_env\[viz\]'"):
        YarnPiecingEnv(render_mode="human")
