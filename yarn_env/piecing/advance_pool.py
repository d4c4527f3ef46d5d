"""Moved to :mod:`yarn_env.runtime.advance_pool` (the simulation runtime);
``yarn_env.piecing.advance_pool`` stays an alias of that module (``sys.modules`` holds one
object under both names, so its functions, constants and monkeypatches are shared)."""
import sys

from ..runtime import advance_pool as _moved

sys.modules[__name__] = _moved
