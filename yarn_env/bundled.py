"""Moved to :mod:`yarn_env.scene.bundled` (the scene package); ``yarn_env.bundled`` stays an alias
of that module (``sys.modules`` holds one object under both names, so its functions, constants
and monkeypatches are shared)."""
import sys

from .scene import bundled as _moved

sys.modules[__name__] = _moved
