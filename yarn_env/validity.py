"""Moved to :mod:`yarn_env.runtime.validity` (the simulation runtime); ``yarn_env.validity`` stays
an alias of that module (``sys.modules`` holds one object under both names, so its functions,
constants and monkeypatches are shared)."""
import sys

from .runtime import validity as _moved

sys.modules[__name__] = _moved
