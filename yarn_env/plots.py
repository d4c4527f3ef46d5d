"""Moved to :mod:`yarn_env.tools.plots` (the tools: CLI, plots, replay, soak, bench);
``yarn_env.plots`` stays an alias of that module (``sys.modules`` holds one object under both
names, so its functions, constants and monkeypatches are shared)."""
import sys

from .tools import plots as _moved

sys.modules[__name__] = _moved
