"""Moved to :mod:`yarn_env.tools.soak` (the tools: CLI, plots, replay, soak, bench);
``yarn_env.soak`` stays an alias of that module (``sys.modules`` holds one object under both
names, so its functions, constants and monkeypatches are shared)."""
import sys

from .tools import soak as _moved

if __name__ == "__main__":  # pragma: no cover  (python -m yarn_env.soak)
    raise SystemExit(_moved.main())
sys.modules[__name__] = _moved
