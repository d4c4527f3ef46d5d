"""Packaging: bundled scenes by name or path, the package list of pyproject.toml, a
library that needs nothing from ``agents``, the version, and the registered time limit.

(``.ci/check_wheel.py`` builds the wheel and runs it from a fresh venv; these are the
checks that need no build.)
"""
from __future__ import annotations

import ast
import json
import sys
import tomllib
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import yarn_env
from yarn_env.scene.bundled import bundled_scene, bundled_scenes, resolve_scene, scenes_dir
from yarn_env.tools.cli import main
from yarn_env.envs_registration import (DEFAULT_SCENE_NAME, ENV_ID, default_max_episode_steps,
                                        episode_steps, register_envs)
from yarn_env.errors import SceneError
from yarn_env.scene import load_scene

from .test_cli import CHEAP, one_error_line

ROOT = Path(__file__).resolve().parents[2]
NAMES = ("cantilever", "paper_drop", "paper_piecing", "paper_piecing_late", "piecing_random")


# --------------------------------------------------------------------------
# bundled scenes
# --------------------------------------------------------------------------

def test_bundled_scenes_are_the_repository_folder():
    assert scenes_dir() == ROOT / "scenes"   # a source checkout: the repository's folder
    assert bundled_scenes() == tuple(sorted(p.stem for p in (ROOT / "scenes").glob("*.toml")))
    assert set(NAMES) <= set(bundled_scenes())
    assert bundled_scene("paper_drop") == bundled_scene("paper_drop.toml") == ROOT / "scenes" / "paper_drop.toml"


def test_a_name_and_a_path_load_the_same_scene(monkeypatch, tmp_path):
    by_path = load_scene(ROOT / "scenes" / "paper_drop.toml")
    monkeypatch.chdir(tmp_path)  # outside the repository: no scenes/ folder here
    by_name = load_scene("paper_drop")
    assert by_name.raw == by_path.raw and by_name.name == "paper_drop"
    assert Path(by_name.source) == ROOT / "scenes" / "paper_drop.toml"
    assert load_scene("paper_drop.toml").raw == by_path.raw


def test_an_existing_file_wins_over_a_bundled_name(monkeypatch, tmp_path):
    text = (ROOT / "scenes" / "paper_drop.toml").read_text()
    (tmp_path / "paper_drop").write_text(text.replace("elements = 8", "elements = 3"))
    monkeypatch.chdir(tmp_path)
    assert resolve_scene("paper_drop") == Path("paper_drop")
    assert load_scene("paper_drop").model.elements == 3
    assert load_scene("paper_drop.toml").model.elements == 8   # no such file here: the bundled one


@pytest.mark.parametrize("arg, hint", [
    ("no_such_scene", ""),
    ("paper_drp", " (did you mean 'paper_drop'?)"),
    ("elsewhere/paper_drop.toml", " (no such file; the bundled scene of that name is 'paper_drop')"),
])
def test_neither_a_file_nor_a_name_lists_the_bundled_names(capsys, monkeypatch, tmp_path, arg, hint):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", arg]) == 2
    assert one_error_line(capsys) == (
        f"scene = '{arg}': expected an existing TOML scene file or the name of a bundled scene "
        f"({', '.join(bundled_scenes())}){hint}")


def test_a_folder_is_not_a_scene(monkeypatch, tmp_path):
    (tmp_path / "paper_drop").mkdir()
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SceneError, match=r"scene = 'paper_drop': .* \(that is a folder\)"):
        load_scene("paper_drop")


def test_every_command_takes_a_bundled_name(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "paper_drop", "--json"] + CHEAP) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scene"] == "paper_drop" and out["steps"] == 5
    assert main(["static", "cantilever", "--json", "--set", "model.elements=2"]) == 0
    assert json.loads(capsys.readouterr().out)["scene"] == "cantilever"
    assert main(["plot", "paper_drop", "--out", "drop.png"] + CHEAP) == 0
    assert (tmp_path / "drop.png").stat().st_size > 0
    capsys.readouterr()
    assert main(["replay", "paper_piecing", "--agent", "table3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["success"] is True


def test_the_environment_takes_a_bundled_name():
    from yarn_env.piecing.env import DEFAULT_SCENE, YarnPiecingEnv
    assert DEFAULT_SCENE == bundled_scene(DEFAULT_SCENE_NAME)
    env = YarnPiecingEnv(scene="piecing_random")
    assert Path(env.base_scene.source) == ROOT / "scenes" / "piecing_random.toml"
    assert env.ranges  # the [random] table of that scene
    env.close()


# --------------------------------------------------------------------------
# pyproject.toml and the wheel's contents
# --------------------------------------------------------------------------

def test_pyproject_lists_every_package_and_maps_the_scenes():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "yarn_env").rglob("__init__.py")}
    assert set(cfg["packages"]) == found | {"yarn_env.scenes"}, "pyproject.toml [tool.setuptools] packages"
    assert not any(p == "agents" or p.startswith("agents.") for p in cfg["packages"])
    assert cfg["package-dir"] == {"yarn_env.scenes": "scenes"}
    patterns = cfg["package-data"]["yarn_env.scenes"]
    # every data file in scenes/ (scenes, hook meshes) matches a package-data pattern
    for path in (ROOT / "scenes").iterdir():
        if path.is_file() and path.suffix != ".py":
            assert any(path.match(p) for p in patterns), f"{path.name} would not ship"
    assert cfg["dynamic"]["version"] == {"attr": "yarn_env.__version__"}
    # the shipped trained agent's files (yarn_env.policies.policy.shipped_dir), where there are any
    from yarn_env.policies.abort_gate import GATE_FILE
    from yarn_env.policies.policy import CONFIG_FILE, POLICY_FILE, shipped_dir
    shipped = [f"trained/{name}" for name in (POLICY_FILE, CONFIG_FILE, GATE_FILE)]
    assert cfg["package-data"]["yarn_env.policies"] == shipped
    assert shipped_dir() == ROOT / "yarn_env" / "policies" / "trained"
    for path in (ROOT / "yarn_env" / "policies" / "trained").rglob("*"):
        if path.is_file():
            assert path.relative_to(ROOT / "yarn_env" / "policies").as_posix() in shipped, \
                f"{path} would not ship"


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_the_library_imports_nothing_from_agents():
    files = [p for p in (ROOT / "yarn_env").rglob("*.py")] + list((ROOT / "scenes").glob("*.py"))
    assert len(files) > 20
    bad = [str(p.relative_to(ROOT)) for p in files if "agents" in _imports(p)]
    assert not bad, f"these import agents, which the wheel does not ship: {bad}"


def test_replay_agents_work_with_agents_unimportable(monkeypatch):
    monkeypatch.setitem(sys.modules, "agents", None)  # `import agents` raises ImportError
    from yarn_env.tools.replay import make_agent
    env = SimpleNamespace(control_dt=0.01, v_max=5.0,
                          scene=SimpleNamespace(gripper=SimpleNamespace(schedule=[])))
    agent = make_agent("table3", env)
    np.testing.assert_allclose(5.0 * agent.predict(np.zeros(27))[0], [0.0, 1.5, 1.5], rtol=1e-6)


def test_agents_schedules_re_exports_the_library_schedules():
    import agents
    import agents.schedules
    import yarn_env.policies.schedules
    for name in ("SCHEDULES", "ScheduleAgent", "get_agent"):
        assert getattr(agents.schedules, name) is getattr(yarn_env.policies.schedules, name)
        assert getattr(agents, name) is getattr(yarn_env.policies.schedules, name)


# --------------------------------------------------------------------------
# version
# --------------------------------------------------------------------------

def test_version_flag_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"yarn-env {yarn_env.__version__}"
    assert yarn_env.__version__.count(".") == 2


# --------------------------------------------------------------------------
# the registered time limit
# --------------------------------------------------------------------------

def test_episode_steps_is_the_first_step_that_reaches_the_time():
    for dt in (0.01, 0.005, 0.003, 0.02):
        for T in np.linspace(0.001, 0.6, 97):
            k = episode_steps(T, dt)
            assert k * dt >= T - 1e-9 and (k == 1 or (k - 1) * dt < T - 1e-9), (T, dt, k)
    assert episode_steps(0.4, 0.01) == 40 and episode_steps(0.025, 0.01) == 3


def test_registered_max_episode_steps_is_the_default_scenes_limit():
    from yarn_env.piecing.env import EnvSettings
    register_envs()
    settings = EnvSettings.from_table(load_scene(DEFAULT_SCENE_NAME).raw["env"])
    expected = episode_steps(settings.max_episode_time, settings.control_dt)
    assert expected == 40  # 0.4 s / 0.01 s in scenes/paper_piecing.toml
    assert gym.spec(ENV_ID).max_episode_steps == default_max_episode_steps() == expected


def test_an_episode_truncates_at_max_episode_steps_in_both_limits():
    env = gym.make(ENV_ID)
    n = env.spec.max_episode_steps
    assert n == 40 and env.unwrapped.max_episode_steps == n
    env.reset(seed=0)
    still = np.zeros(3, np.float32)  # the gripper holds still; the yarn hangs clear of the hook
    for k in range(1, n):
        _, _, term, trunc, info = env.step(still)
        assert not term and not trunc, (k, info.get("reason"))
    _, _, term, trunc, info = env.step(still)
    assert trunc and not term and info["reason"] == "time_limit"   # the env's own reason: its limit
    assert info["t"] == pytest.approx(0.4)
    env.close()


def test_the_docs_name_every_bundled_scene():
    """The "Bundled:" paragraph of docs/usage.md and its example error list the scenes of
    the scenes folder, all of them and no other."""
    import re
    from yarn_env.scene.bundled import bundled_scenes
    text = (Path(__file__).resolve().parents[2] / "docs" / "usage.md").read_text()
    para = text[text.index("Bundled ("):text.index("They live in `scenes/`")]
    named = set(re.findall(r"`([a-z_0-9]+)`", para)) - {"yarn_env"}
    assert named == set(bundled_scenes())
    assert f"bundled scene ({', '.join(bundled_scenes())})" in text
