"""The scene's task sections are frozen specs built when the scene is loaded: ``[hook]``,
``[env]``, ``[task]`` and ``[random]`` (issue: bodies and specs below physics)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from yarn_env.bodies.hook_spec import HookSpec
from yarn_env.tools.cli import main
from yarn_env.errors import SceneError
from yarn_env.scene import load_scene
from yarn_env.scene.task_spec import EnvSettings, Range, RewardWeights, TaskSettings

from tests.helpers import CHEAP, PIECING, one_error_line


def test_a_scene_holds_its_task_sections_as_frozen_specs():
    scene = load_scene("piecing_random")
    assert isinstance(scene.hook, HookSpec)
    assert scene.hook.position == (0.2845, 0.0171, 0.0870)     # scenes/piecing_random.toml
    assert isinstance(scene.env, EnvSettings) and scene.env.control_dt == 0.01
    assert isinstance(scene.env.reward, RewardWeights)
    assert isinstance(scene.task, TaskSettings) and scene.task.success == "rested"
    assert [r.path for r in scene.random] == ["hook.position", "yarn.E_L", "yarn.linear_density",
                                              "yarn.diameter", "yarn.start"]
    assert all(isinstance(r, Range) for r in scene.random)
    for spec in (scene.hook, scene.env, scene.task):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(spec, dataclasses.fields(spec)[0].name, None)


def test_a_scene_without_the_sections_gets_the_defaults():
    scene = load_scene("paper_drop")
    assert scene.hook is None and scene.random == ()
    assert scene.env == EnvSettings() and scene.task == TaskSettings()


@pytest.mark.parametrize("override, field", [
    ("env.control_dt=-0.01", "env.control_dt"),
    ("env.reward.success=-1.0", "env.reward.success"),
    ('task.success="glued"', "task.success"),
    ("task.settle_time=99.0", "task.settle_time"),
    ('hook.type="donut"', "hook.type"),
    ("hook.gap=-0.004", "hook.gap"),
    ("random.model={ low = 4, high = 8 }", "random.model"),
])
def test_a_wrong_task_value_is_an_error_when_the_scene_is_loaded(override, field):
    """Whichever command loads the scene: the error names the field."""
    with pytest.raises(SceneError, match=field.replace(".", r"\.")):
        load_scene("piecing_random", [override])


def test_the_paper_rule_needs_contact():
    """``"rested"`` judges a yarn that slides on the hook: without contact it is refused."""
    with pytest.raises(SceneError, match=r"task\.success"):
        load_scene("paper_piecing", ['task.success="rested"'])


def test_the_task_rule_follows_contact():
    assert load_scene("piecing_contact").task.success == "rested"
    assert load_scene("piecing_random", ['task.success="threaded"']).task.success == "threaded"


# ----------------------------------------------------------------------------
# [random] ranges and [env] times checked at load, whichever command reads the scene
# ----------------------------------------------------------------------------

def _scene_with_random(tmp_path, table: str) -> Path:
    path = tmp_path / "random.toml"
    path.write_text(Path(PIECING).read_text() + "\n[random]\n" + table + "\n")
    return path


@pytest.mark.parametrize("table, field", [
    ('"yarn.diameter" = { low = 0.0006, high = 0.05 }', "random.yarn.diameter"),
    ('"yarn.E_L" = { low = 1e2, high = 2e8 }', "random.yarn.E_L"),
    ('"hook.position" = { low = [0.16, -0.05, 0.12], high = [0.16, -0.05, 1e3] }',
     "random.hook.position"),
    ('"hook.gap" = { low = 0.003, high = 0.009 }', "random.hook.gap"),
])
def test_random_range_ends_are_checked_at_load(tmp_path, table, field):
    from yarn_env.piecing.env import YarnPiecingEnv
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError) as info:
        YarnPiecingEnv(scene=_scene_with_random(tmp_path, table))
    assert info.value.field == field


def test_valid_random_ranges_still_load(tmp_path):
    from yarn_env.piecing.env import YarnPiecingEnv
    env = YarnPiecingEnv(scene=_scene_with_random(
        tmp_path, '"yarn.diameter" = { low = 0.0006, high = 0.0007 }\n'
                  '"hook.position" = { low = [0.155, -0.06, 0.12], high = [0.165, -0.05, 0.13] }'))
    env.reset(seed=0)
    assert 0.0006 <= env.scene.yarn.diameter <= 0.0007


@pytest.mark.parametrize("overrides, field", [
    (["env.success_min_time=0.5"], "env.success_min_time"),
    (["env.max_episode_time=true"], "env.max_episode_time"),
])
def test_env_times_are_checked(overrides, field):
    from yarn_env.piecing.env import YarnPiecingEnv
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError) as info:
        YarnPiecingEnv(overrides=overrides)
    assert info.value.field == field


@pytest.mark.parametrize("command", ["simulate", "static"])
@pytest.mark.parametrize("override, field", [('hook.type="donut"', "hook.type"),
                                             ("env.control_dt=-1", "env.control_dt")])
def test_every_section_is_validated_whichever_command_reads_the_scene(capsys, command, override,
                                                                      field):
    assert main([command, PIECING, "--set", override] + CHEAP) == 2
    assert one_error_line(capsys).startswith(field)
