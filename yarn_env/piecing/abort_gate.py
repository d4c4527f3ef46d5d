"""Moved to :mod:`yarn_env.policies.abort_gate` (the policies: everything with ``predict()``);
``yarn_env.piecing.abort_gate`` stays an alias of that module (``sys.modules`` holds one object
under both names, so its functions, constants and monkeypatches are shared)."""
import sys

from ..policies import abort_gate as _moved

sys.modules[__name__] = _moved
