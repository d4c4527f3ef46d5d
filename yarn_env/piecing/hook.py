"""Moved to :mod:`yarn_env.bodies.hook` (bodies sit below physics); this name stays an alias of
that module, so ``import yarn_env.piecing.hook`` and everything in it keep working."""
import sys

from ..bodies import hook as _moved

sys.modules[__name__] = _moved
