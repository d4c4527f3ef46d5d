"""Moved to :mod:`yarn_env.tools.cli` (the tools: CLI, plots, replay, soak, bench);
``yarn_env.cli`` stays an alias of that module (``sys.modules`` holds one object under both
names, so its functions, constants and monkeypatches are shared)."""
import sys

from .tools import cli as _moved

if __name__ == "__main__":  # pragma: no cover  (python -m yarn_env.cli)
    raise SystemExit(_moved.main())
sys.modules[__name__] = _moved
