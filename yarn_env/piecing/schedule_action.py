"""Moved to :mod:`yarn_env.policies.schedule_action` (the policies: everything with ``predict()``);
``yarn_env.piecing.schedule_action`` stays an alias of that module (``sys.modules`` holds one
object under both names, so its functions, constants and monkeypatches are shared)."""
import sys

from ..policies import schedule_action as _moved

sys.modules[__name__] = _moved
