"""yarn_env: a 3D ANCF yarn simulator and a Gymnasium environment for yarn piecing.

``import yarn_env`` registers ``gymnasium.make("yarn_env/YarnPiecing-v0")``.
"""
__version__ = "0.1.0"

from .envs_registration import register_envs as _register_envs

_register_envs()
