"""Moved to :mod:`yarn_env.runtime.compile_clock` (the simulation runtime);
``yarn_env.compile_clock`` stays an alias of that module (``sys.modules`` holds one object under
both names, so its functions, constants and monkeypatches are shared)."""
import sys

from .runtime import compile_clock as _moved

sys.modules[__name__] = _moved
