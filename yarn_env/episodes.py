"""Moved to :mod:`yarn_env.policies.episodes` (the policies: everything with ``predict()``);
``yarn_env.episodes`` stays an alias of that module (``sys.modules`` holds one object under both
names, so its functions, constants and monkeypatches are shared)."""
import sys

from .policies import episodes as _moved

sys.modules[__name__] = _moved
