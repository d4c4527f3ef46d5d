"""Moved to :mod:`yarn_env.runtime.simulate` (the simulation runtime); ``yarn_env.simulate`` stays
an alias of that module (``sys.modules`` holds one object under both names, so its functions,
constants and monkeypatches are shared)."""
import sys

from .runtime import simulate as _moved

sys.modules[__name__] = _moved
