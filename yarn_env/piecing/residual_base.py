"""Moved to :mod:`yarn_env.policies.residual_base` (the policies: everything with ``predict()``);
``yarn_env.piecing.residual_base`` stays an alias of that module (``sys.modules`` holds one
object under both names, so its functions, constants and monkeypatches are shared)."""
import sys

from ..policies import residual_base as _moved

sys.modules[__name__] = _moved
