"""Moved to :mod:`yarn_env.scene.task_spec` (the scene package); ``yarn_env.task_spec`` stays an
alias of that module (``sys.modules`` holds one object under both names, so its functions,
constants and monkeypatches are shared)."""
import sys

from .scene import task_spec as _moved

sys.modules[__name__] = _moved
