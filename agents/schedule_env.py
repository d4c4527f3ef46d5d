"""``agents.schedule_env`` is :mod:`yarn_env.training.schedule_env`, which ships with the package.

Importing this name gives that module itself (``sys.modules`` holds one object under both
names, so its functions, constants and monkeypatches are shared).
"""
import sys

from yarn_env.training import schedule_env as _module

sys.modules[__name__] = _module
