"""yarn_env: a 3D ANCF yarn simulator and a Gymnasium environment for yarn piecing.

``import yarn_env`` registers ``gymnasium.make("yarn_env/YarnPiecing-v0")`` and points
numba's on-disk cache at a folder keyed by the kernel sources (:mod:`yarn_env.kernel_cache`).
"""
__version__ = "0.1.0"

from .kernel_cache import configure as _configure_kernel_cache

# before any compiled kernel is defined: the on-disk cache keyed by the kernel sources
KERNEL_CACHE = _configure_kernel_cache(__version__)

from .envs_registration import register_envs as _register_envs

_register_envs()
