"""``agents.schedule_demos`` is :mod:`yarn_env.training.schedule_demos`, which ships with the package.

Importing this name gives that module itself (``sys.modules`` holds one object under both
names, so its functions, constants and monkeypatches are shared); ``python -m agents.schedule_demos``
runs its ``main``.
"""
import sys

from yarn_env.training import schedule_demos as _module

if __name__ == "__main__":
    sys.exit(_module.main())
sys.modules[__name__] = _module
