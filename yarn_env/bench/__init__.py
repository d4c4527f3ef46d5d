"""Moved to :mod:`yarn_env.tools.bench` (the tools: CLI, plots, replay, soak, bench);
``yarn_env.bench`` and its modules (``yarn_env.bench.core``, ``.accuracy``, ``.effects``,
``.speed``) stay aliases of those modules (``sys.modules`` holds one object under both names, so
their functions, constants and monkeypatches are shared)."""
import sys

from ..tools import bench as _moved
from ..tools.bench import accuracy, core, effects, speed  # noqa: F401  (registered below)

for _name in ("accuracy", "core", "effects", "speed"):
    sys.modules[f"{__name__}.{_name}"] = sys.modules[f"{_moved.__name__}.{_name}"]
sys.modules[__name__] = _moved
