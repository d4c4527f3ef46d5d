"""Moved to :mod:`yarn_env.policies.policy` (the policies: everything with ``predict()``);
``yarn_env.policy`` stays an alias of that module (``sys.modules`` holds one object under both
names, so its functions, constants and monkeypatches are shared)."""
import sys

from .policies import policy as _moved

sys.modules[__name__] = _moved
