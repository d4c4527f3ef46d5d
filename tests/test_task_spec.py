"""The scene's task sections are frozen specs built when the scene is loaded: ``[hook]``,
``[env]``, ``[task]`` and ``[random]`` (issue: bodies and specs below physics)."""
from __future__ import annotations

import dataclasses

import pytest

from yarn_env.bodies.hook_spec import HookSpec
from yarn_env.errors import SceneError
from yarn_env.scene import load_scene
from yarn_env.task_spec import EnvSettings, Range, RewardWeights, TaskSettings


def test_a_scene_holds_its_task_sections_as_frozen_specs():
    scene = load_scene("piecing_random")
    assert isinstance(scene.hook, HookSpec)
    assert scene.hook.position == (0.2845, 0.0171, 0.0870)     # scenes/piecing_random.toml
    assert isinstance(scene.env, EnvSettings) and scene.env.control_dt == 0.01
    assert isinstance(scene.env.reward, RewardWeights)
    assert isinstance(scene.task, TaskSettings) and scene.task.success == "threaded"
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
    ('task.success="rested"', "task.success"),
    ("task.settle_time=99.0", "task.settle_time"),
    ('hook.type="donut"', "hook.type"),
    ("hook.gap=-0.004", "hook.gap"),
    ("random.model={ low = 4, high = 8 }", "random.model"),
])
def test_a_wrong_task_value_is_an_error_when_the_scene_is_loaded(override, field):
    """Whichever command loads the scene: the error names the field."""
    with pytest.raises(SceneError, match=field.replace(".", r"\.")):
        load_scene("piecing_random", [override])


def test_the_task_rule_follows_contact():
    assert load_scene("piecing_contact").task.success == "rested"
    assert load_scene("piecing_random", ['task.success="threaded"']).task.success == "threaded"
