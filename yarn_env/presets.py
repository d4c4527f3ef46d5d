"""Moved to :mod:`yarn_env.scene.presets` (the scene package); ``yarn_env.presets`` stays an alias
of that module (``sys.modules`` holds one object under both names, so its functions, constants
and monkeypatches are shared)."""
import sys

from .scene import presets as _moved

sys.modules[__name__] = _moved
