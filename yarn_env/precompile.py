"""Moved to :mod:`yarn_env.tools.precompile` (the tools: CLI, plots, replay, soak, bench);
``yarn_env.precompile`` stays an alias of that module (``sys.modules`` holds one object under
both names, so its functions, constants and monkeypatches are shared)."""
import sys

from .tools import precompile as _moved

sys.modules[__name__] = _moved
