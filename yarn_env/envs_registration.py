"""Registration of the Gymnasium environments of yarn_env.

``import yarn_env`` calls :func:`register_envs`, after which::

    import gymnasium
    env = gymnasium.make("yarn_env/YarnPiecing-v0")
"""
from __future__ import annotations

__all__ = ["ENV_ID", "register_envs"]

#: id of the piecing environment
ENV_ID = "yarn_env/YarnPiecing-v0"


def register_envs() -> None:
    """Register ``yarn_env/YarnPiecing-v0`` with Gymnasium (idempotent)."""
    from gymnasium.envs.registration import register, registry

    if ENV_ID in registry:
        return
    register(id=ENV_ID, entry_point="yarn_env.piecing.env:YarnPiecingEnv",
             disable_env_checker=False, order_enforce=True)
