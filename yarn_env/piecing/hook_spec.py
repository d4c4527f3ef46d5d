"""Moved to :mod:`yarn_env.bodies.hook_spec` (bodies sit below physics); this name stays an alias
of that module, so ``import yarn_env.piecing.hook_spec`` and everything in it keep working."""
import sys

from ..bodies import hook_spec as _moved

sys.modules[__name__] = _moved
