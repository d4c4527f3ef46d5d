"""Moved to :mod:`yarn_env.runtime.validity_kernels` (the simulation runtime);
``yarn_env.validity_kernels`` stays an alias of that module (``sys.modules`` holds one object
under both names, so its functions, constants and monkeypatches are shared)."""
import sys

from .runtime import validity_kernels as _moved

sys.modules[__name__] = _moved
