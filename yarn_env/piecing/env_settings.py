"""The environment's view of a scene: its ``[env]``, ``[task]`` specs (defined with the scene,
:mod:`yarn_env.scene.task_spec`) and its guide hook."""
from __future__ import annotations

from ..bodies.load import hook_of
from ..scene import Scene
from ..scene.task_spec import SETTLE_TIME, SUCCESS_RULES, EnvSettings, TaskSettings  # noqa: F401

__all__ = ["EnvSettings", "TaskSettings", "load_hook"]


def load_hook(scene: Scene):
    """The :class:`~yarn_env.bodies.hook.Hook` of a scene's ``[hook]`` table.

    Raises
    ------
    SceneError
        If the table is missing or invalid (the message names the field).
    """
    return hook_of(scene.hook)
