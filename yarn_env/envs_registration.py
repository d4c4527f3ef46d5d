"""Registration of the Gymnasium environments of yarn_env.

``import yarn_env`` calls :func:`register_envs`, after which::

    import gymnasium
    env = gymnasium.make("yarn_env/YarnPiecing-v0")
    envs = gymnasium.make_vec("yarn_env/YarnPiecing-v0", num_envs=8,
                              vectorization_mode="vector_entry_point")

(the second: :class:`~yarn_env.piecing.vector_env.YarnPiecingVectorEnv`, all N
physics advances in one call per control step). Without importing yarn_env
first, name the module in the id (Gymnasium imports it, which registers the
environment)::

    env = gymnasium.make("yarn_env:yarn_env/YarnPiecing-v0")

The registration carries ``max_episode_steps``, the default scene's
``[env] max_episode_time / control_dt`` (40 control steps), so
``gymnasium.make`` wraps the environment in a ``TimeLimit`` of the same
length as the environment's own truncation (:func:`episode_steps`);
``gymnasium.make_vec`` passes it to the vector environment, which truncates the same way.
"""
from __future__ import annotations

import math
import tomllib

__all__ = ["DEFAULT_CONTROL_DT", "DEFAULT_MAX_EPISODE_TIME", "DEFAULT_SCENE_NAME", "ENV_ID",
           "WINDING_ENV_ID",
           "default_max_episode_steps", "episode_steps", "register_envs"]

#: id of the piecing environment
ENV_ID = "yarn_env/YarnPiecing-v0"
#: id of the winding environment (:mod:`yarn_env.winding.env`)
WINDING_ENV_ID = "yarn_env/YarnWinding-v0"
#: the bundled scene an environment made without ``scene=`` plays (Case 2, Table 3)
DEFAULT_SCENE_NAME = "paper_piecing"
#: ``[env] control_dt`` [s] of a scene that does not set it
DEFAULT_CONTROL_DT = 0.01
#: ``[env] max_episode_time`` [s] of a scene that does not set it
DEFAULT_MAX_EPISODE_TIME = 0.4


def episode_steps(max_episode_time: float, control_dt: float) -> int:
    """Control steps of an episode truncated at ``max_episode_time`` [s].

    The episode is truncated at the first control step ``k`` whose end time
    ``k * control_dt`` [s] reaches ``max_episode_time`` (to 1e-9 s), at least
    one step: ``max(1, ceil((max_episode_time - 1e-9) / control_dt))``.
    """
    return max(1, math.ceil((max_episode_time - 1e-9) / control_dt))


def default_max_episode_steps() -> int:
    """:func:`episode_steps` of the default scene's ``[env]`` table (40 for the
    bundled ``paper_piecing``: 0.4 s / 0.01 s), read without building the scene."""
    from .scene.bundled import bundled_scene

    with bundled_scene(DEFAULT_SCENE_NAME).open("rb") as fh:
        table = tomllib.load(fh).get("env", {})
    return episode_steps(float(table.get("max_episode_time", DEFAULT_MAX_EPISODE_TIME)),
                         float(table.get("control_dt", DEFAULT_CONTROL_DT)))


def register_envs() -> None:
    """Register ``yarn_env/YarnPiecing-v0`` and ``yarn_env/YarnWinding-v0`` with Gymnasium
    (idempotent). The winding environment truncates at its scene's ``[env]
    max_episode_time`` itself (1.2 s, 120 control steps for the bundled ``winding``)."""
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="yarn_env.piecing.env:YarnPiecingEnv",
                 vector_entry_point="yarn_env.piecing.vector_env:YarnPiecingVectorEnv",
                 max_episode_steps=default_max_episode_steps(),
                 disable_env_checker=False, order_enforce=True)
    if WINDING_ENV_ID not in registry:
        register(id=WINDING_ENV_ID, entry_point="yarn_env.winding.env:WindingEnv",
                 disable_env_checker=False, order_enforce=True)
